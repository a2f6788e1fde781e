//! The paper's container: cylinder side wall and conical floor (PHYSICS.md §3).

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::reference::Reference;
use vibrodem::scenario::stability::hertz_max_overlap;
use vibrodem::sim::Simulation;

const G: f64 = 9.81;
/// The paper's floor: 19 mm rise over 45 mm, apex up.
const R_CYL: f64 = 0.045;
const RISE: f64 = 0.019;

fn half_angle_deg() -> f64 {
    90.0 - (RISE / R_CYL).atan().to_degrees()
}

fn container(floor_mu: f64, gamma_n: f64) -> String {
    let mut t = run_header(5e-6, 1, [0.0, 0.0, -G], [-0.047, -0.047, -0.002], [0.047, 0.047, 0.06]);
    t += &material("grain", K_N, 1.3e8, gamma_n, 2.3e5, 0.5);
    t += &material("wall", 6e7, 1.3e8, gamma_n, 2.3e5, floor_mu);
    t += &format!(
        "[pairs.\"grain:wall\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = {gamma_n:e}\ngamma_t = 2.3e5\nmu = {floor_mu}\n"
    );
    t += &format!(
        "[[walls]]\nkind = \"cone\"\npoint_m = [0.0, 0.0, {RISE}]\nhalf_angle_deg = {}\nmaterial = \"wall\"\n",
        half_angle_deg()
    );
    t += &format!(
        "[[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = {R_CYL}\nmaterial = \"wall\"\n"
    );
    t
}

/// Height of the cone surface at radius rho (apex up).
fn floor_z(rho: f64) -> f64 {
    RISE - rho * RISE / R_CYL
}

/// Centre of a grain resting on the cone at radius rho (touching, no overlap).
fn on_cone(rho: f64) -> [f64; 3] {
    let beta = (RISE / R_CYL).atan();
    // centre sits R along the surface normal (sin b, cos b) from the foot point
    [rho + GRAIN_R * beta.sin(), 0.0, floor_z(rho) + GRAIN_R * beta.cos()]
}

#[test]
fn frictionless_grain_slides_to_the_corner_and_stays() {
    // mu = 0 everywhere: released at rho = 10 mm, the grain slides down the cone, is stopped at
    // the cone-cylinder corner, and rests there (damping) inside the container.
    let mut t = container(0.0, 2.9e7).replace("mu = 0.5", "mu = 0.0");
    t += &particle(on_cone(0.010), [0.0; 3], [0.0; 3]);
    let s = scene(&t);
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let series = sim.advance(60_000, 1000).unwrap();
    let g = sim.read_state().unwrap()[0][0];
    let rho = (g.x_m[0] * g.x_m[0] + g.x_m[1] * g.x_m[1]).sqrt();
    let beta = (RISE / R_CYL).atan();
    // resting in the corner: touching the cylinder (rho = R_cyl - R) and the cone
    let rho_rest = R_CYL - GRAIN_R;
    // and the cone: its centre R from the surface line, z = floor_z(rho) + R / cos(b) (less its
    // ~1 um static overlap)
    let z_rest = floor_z(rho_rest) + GRAIN_R / beta.cos();
    let k_end = series[0].last().unwrap().get(field::K);
    eprintln!(
        "grain at rho = {rho:.6} m (corner {rho_rest:.6}), z = {:.6} m (corner {z_rest:.6}), K = {k_end:.3e} J, wall contacts {}",
        g.x_m[2],
        series[0].last().unwrap().get(field::WALL_CONTACTS)
    );
    assert!((rho - rho_rest).abs() < 2e-5, "not at the corner");
    assert_eq!(series[0].last().unwrap().get(field::WALL_CONTACTS), 2.0, "touches cone and cylinder");
    assert!((g.x_m[2] - z_rest).abs() < 2e-5, "not at the corner's height");
    assert!(k_end < 1e-9);
}

#[test]
fn frictional_grain_holds_without_rotation_and_rolls_with_it() {
    // mu = 0.5 > tan(22.9 deg) = 0.42, static container. Without rotation static friction holds
    // the grain; with rotation it rolls (no rolling resistance in this model) at a = 5/7 g sin b.
    let x0 = on_cone(0.015);
    let beta = (RISE / R_CYL).atan();
    let gpu = gpu();
    for rotation in [false, true] {
        let mut t = container(0.5, 2.9e7);
        t += &particle(x0, [0.0; 3], [0.0; 3]);
        let s = scene_with(&t, &[if rotation { "effects.rotation=true" } else { "effects.rotation=false" }]);
        let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
        let steps = 10_000; // 0.05 s, before the grain reaches the corner
        sim.advance(steps, steps).unwrap();
        let g = sim.read_state().unwrap()[0][0];
        let moved = ((g.x_m[0] - x0[0]).powi(2) + (g.x_m[2] - x0[2]).powi(2)).sqrt();
        let t_s = steps as f64 * 5e-6;
        if rotation {
            let expect = 0.5 * (5.0 / 7.0) * G * beta.sin() * t_s * t_s;
            eprintln!(
                "rolling: moved {moved:.6e} m in {t_s} s, 5/7 g sin(b) t^2/2 = {expect:.6e} m ({:+.3}%)",
                100.0 * (moved / expect - 1.0)
            );
            assert!((moved / expect - 1.0).abs() < 0.01);
        } else {
            // after settling into its contact (~1e-6 m) it must not slide: frictionless it would
            // move g sin(b) t^2/2 = 4.8 mm in this window; the tangential spring still relaxes
            // (damping time ~0.1 s here), so allow 1e-7 m
            sim.advance(steps, steps).unwrap();
            let g2 = sim.read_state().unwrap()[0][0];
            let creep = ((g2.x_m[0] - g.x_m[0]).powi(2) + (g2.x_m[2] - g.x_m[2]).powi(2)).sqrt();
            eprintln!("no rotation: settled by {moved:.3e} m in {t_s} s, then crept {creep:.3e} m in the next {t_s} s");
            assert!(creep < 1e-7, "the grain crept {creep:e} m");
        }
    }
}

#[test]
fn cone_and_cylinder_match_the_f64_reference() {
    // Grains dropped on the apex region and by the corner, with friction and rotation: GPU vs
    // f64 over 1e4 steps. The force on each wall is sampled at every step (an impact lasts ~70
    // steps) and compared with the twin's step by step: within 5% of the peak (measured 2%: a
    // landing may start a fraction of a step apart while the force rises by 3% of its peak per
    // step), so a spike where the contact passes from the apex to the slope would show; the peak
    // is bounded by 1.2x the elastic Hertz peak of the fastest landing (0.2 m/s: 0.44 N).
    let mut t = container(0.5, 2.9e7);
    t += &particle([0.0005, 0.0, RISE + GRAIN_R + 0.002], [0.01, 0.0, 0.0], [0.0; 3]);
    t += &particle([0.041, 0.0, floor_z(0.041) + 0.004], [0.05, 0.0, 0.0], [0.0; 3]);
    t += &particle([0.0, -0.040, floor_z(0.040) + 0.003], [0.0, -0.05, 0.0], [0.0; 3]);
    t += &particle([-0.020, 0.0, floor_z(0.020) + 0.0035], [0.0, 0.0, 0.0], [0.0; 3]);
    let s = scene(&t);
    let gpu = gpu();
    let steps = 10_000;
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let series = sim.advance(steps, 1).unwrap().remove(0);
    let mut r = Reference::new(&s);
    let (mut peak, mut worst, mut touching) = (0.0f64, 0.0f64, 0u64);
    for smp in &series {
        r.step();
        let twin = r.sample();
        for w in 0..2 {
            let (fg, fr) = (smp.get(field::wall_force(w) + 2), twin.get(field::wall_force(w) + 2));
            peak = peak.max(fg.abs());
            worst = worst.max((fg - fr).abs());
        }
        touching += (smp.get(field::WALL_CONTACTS) > 0.0) as u64;
    }
    let st = sim.read_state().unwrap();
    let mut dx: f64 = 0.0;
    for (k, g) in st[0].iter().enumerate() {
        for a in 0..3 {
            dx = dx.max((g.x_m[a] - r.x[k][a]).abs());
        }
    }
    let v_land = (2.0 * G * 0.002f64).sqrt();
    let xi = hertz_max_overlap(GRAIN_MASS, 6e7, GRAIN_R, v_land);
    let hertz_peak = 6e7 * GRAIN_R.sqrt() * xi.powf(1.5);
    eprintln!(
        "max |x_gpu - x_ref| = {dx:.3e} m; wall force: peak {peak:.4} N (Hertz peak of a {v_land:.3} m/s landing {hertz_peak:.4} N), \
         largest step-by-step difference from the twin {worst:.2e} N; {touching} of {steps} steps with a wall contact"
    );
    assert!(touching > steps / 3, "the grains must land and rest on the walls");
    assert!(dx < 5e-6);
    assert!(worst < 0.05 * peak, "the wall force departs from the twin's");
    assert!(peak < 1.2 * hertz_peak, "a force spike above the landing's Hertz peak");
}

#[test]
fn a_shaken_side_wall_and_a_still_floor_match_the_f64_reference() {
    // Each wall moves with its own motion: the cylinder shaken sideways (x, 0.1 mm at 150 Hz,
    // peak speed 0.094 m/s) over a cone at rest, two grains resting on the cone 20 um from the
    // cylinder at +x and -x. GPU vs f64 over 4000 steps (3 periods): both walls' forces step by
    // step within 5% of the peak, positions within 5 um, and the cylinder must strike (its peak
    // force over 10 grain weights), so a pass that gave a wall another wall's motion would fail.
    let mut t = container(0.5, 2.9e7);
    t += "[walls.motion]\namplitude_m = 1e-4\nfrequency_hz = 150.0\naxis = [1.0, 0.0, 0.0]\n";
    // the foot point's radius such that the centre is 20 um from the cylinder
    let rho = R_CYL - GRAIN_R - 2e-5 - GRAIN_R * (RISE / R_CYL).atan().sin();
    let p = on_cone(rho);
    t += &particle(p, [0.0; 3], [0.0; 3]);
    t += &particle([-p[0], 0.0, p[2]], [0.0; 3], [0.0; 3]);
    let s = scene(&t);
    let gpu = gpu();
    let steps = 4000;
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let series = sim.advance(steps, 1).unwrap().remove(0);
    let mut r = Reference::new(&s);
    let (mut peak, mut side_peak, mut worst) = (0.0f64, 0.0f64, 0.0f64);
    for smp in &series {
        r.step();
        let twin = r.sample();
        for w in 0..2 {
            for a in 0..3 {
                let (fg, fr) = (smp.get(field::wall_force(w) + a), twin.get(field::wall_force(w) + a));
                peak = peak.max(fg.abs());
                worst = worst.max((fg - fr).abs());
            }
        }
        side_peak = side_peak.max(smp.get(field::wall_force(1)).abs());
    }
    let st = sim.read_state().unwrap();
    let mut dx: f64 = 0.0;
    for (k, g) in st[0].iter().enumerate() {
        for a in 0..3 {
            dx = dx.max((g.x_m[a] - r.x[k][a]).abs());
        }
    }
    let weight = GRAIN_MASS * G;
    eprintln!(
        "shaken cylinder: peak wall force {peak:.4} N (cylinder, x: {side_peak:.4} N; a grain weighs {weight:.2e} N), \
         largest step-by-step difference from the twin {worst:.2e} N, max |x_gpu - x_ref| = {dx:.3e} m"
    );
    assert!(side_peak > 10.0 * weight, "the shaken cylinder must strike the grains");
    assert!(worst < 0.05 * peak, "a wall force departs from the twin's");
    assert!(dx < 5e-6);
}
