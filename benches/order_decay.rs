//! How fast a driven bed loses the cell order it was laid out in (src/sim/order.rs): the median
//! distance in memory between touching grains, and the share within 64 places (one workgroup),
//! for the input order, for the cell order of the start, and for a fresh sort of the present
//! positions, every STEPS steps. `cargo bench --bench order_decay`; environment: SCENE (default
//! scenarios/paper/lid.toml), STATE (default out/report/standard/bed.state, `vibrodem prepare`
//! makes it), STEPS (default 37000, 0.1 s at the paper's dt), CHUNKS (default 4).
use std::path::Path;

use vibrodem::sim::{neighbor, order, Simulation};

fn env_or(key: &str, default: &str) -> String {
    std::env::var(key).unwrap_or_else(|_| default.to_string())
}

/// Place in memory of each grain (input index) under `order` (layout position -> input index).
fn places(order: &[u32]) -> Vec<usize> {
    let mut p = vec![0; order.len()];
    for (l, &i) in order.iter().enumerate() {
        p[i as usize] = l;
    }
    p
}

/// Median distance in memory between touching grains, and the percentage within 64 places.
fn gaps(x: &[[f64; 3]], r: &[f64], place: &[usize]) -> (usize, usize) {
    let mut d = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let s = (0..3).map(|k| (x[i][k] - x[j][k]).powi(2)).sum::<f64>().sqrt();
            if s < r[i] + r[j] {
                d.push(place[i].abs_diff(place[j]));
            }
        }
    }
    d.sort_unstable();
    let near = d.iter().filter(|&&g| g < 64).count() * 100 / d.len().max(1);
    (d.get(d.len() / 2).copied().unwrap_or(0), near)
}

fn main() {
    let scene_path = env_or("SCENE", "scenarios/paper/lid.toml");
    let state_path = env_or("STATE", "out/report/standard/bed.state");
    let steps: u64 = env_or("STEPS", "37000").parse().expect("STEPS: a number of steps");
    let chunks: u64 = env_or("CHUNKS", "4").parse().expect("CHUNKS: a number");
    let gpu = vibrodem::gpu::Gpu::new(None).unwrap();
    let mut scene = vibrodem::scenario::load_file(Path::new(&scene_path), &["run.grain_order=cells".into()])
        .unwrap_or_else(|e| panic!("{e:#}"));
    let st = vibrodem::state::State::load(Path::new(&state_path)).unwrap_or_else(|e| panic!("{e:#}"));
    st.apply(&mut scene, &state_path).unwrap();
    let grid = neighbor::plan_grid(&scene);
    let start = places(&order::cell_order(&scene, &grid));
    let r: Vec<f64> = scene.particles.iter().map(|p| p.radius_m).collect();
    let x0: Vec<[f64; 3]> = scene.particles.iter().map(|p| p.x_m).collect();
    let listed: Vec<usize> = (0..x0.len()).collect();
    println!("{}: {} grains; (median distance in memory of touching grains, % within 64)", scene.name, x0.len());
    println!("start: as listed {:?}, in cell order {:?}", gaps(&x0, &r, &listed), gaps(&x0, &r, &start));
    let mut sim = Simulation::with_states(&gpu, std::slice::from_ref(&scene), &[&st]).unwrap();
    for c in 1..=chunks {
        sim.advance(steps, steps).unwrap_or_else(|e| panic!("{e:#}"));
        let g = sim.read_state().unwrap().remove(0);
        let mut now = scene.clone();
        for (p, s) in now.particles.iter_mut().zip(&g) {
            p.x_m = s.x_m;
        }
        let x: Vec<[f64; 3]> = now.particles.iter().map(|p| p.x_m).collect();
        let fresh = places(&order::cell_order(&now, &grid));
        println!(
            "after {} steps ({:.2} s): the start's cell order {:?}, a fresh sort {:?}",
            c * steps,
            (c * steps) as f64 * scene.dt_s,
            gaps(&x, &r, &start),
            gaps(&x, &r, &fresh)
        );
    }
}
