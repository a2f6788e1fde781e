//! Rigid bodies of glued spheres: the vane and the lid (PHYSICS.md §3).

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::sim::Simulation;

const G: f64 = 9.81;

/// A small cylinder with a flat floor, `n` grains, and a lid of 1 mm spheres resting on them.
fn lidded_bed(n: usize) -> String {
    let rc = 0.015;
    let mut t = run_header(5e-6, 1, [0.0, 0.0, -G], [-0.016, -0.016, -0.001], [0.016, 0.016, 0.06]);
    t += "sample_every = 500\nseed = 4\nmax_overlap_ratio = 0.15\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &material("wall", 6e7, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &material("lid", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += "[pairs.\"grain:wall\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = 2.9e7\ngamma_t = 2.3e5\nmu = 0.5\n";
    t += "[pairs.\"grain:lid\"]\nk_n = 6.1e7\nk_t = 1.3e8\ngamma_n = 2.9e7\ngamma_t = 2.3e5\nmu = 0.5\n";
    t += &wall([0.0; 3], [0.0, 0.0, 1.0], "wall");
    t += &format!("[[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = {rc}\nmaterial = \"wall\"\n");
    t += &format!("[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, 0.024]\nsphere_radius_m = 0.001\ndisc_radius_m = {rc}\nmass_kg = 0.02\ndof = \"z\"\nmaterial = \"lid\"\n");
    t += &format!("[particles.random]\ncount = {n}\nmaterial = \"grain\"\nradius_m = 2e-3\nmass_kg = 2.7e-4\nbox_lo_m = [-0.0105, -0.0105, 0.0]\nbox_hi_m = [0.0105, 0.0105, 0.022]\nmin_gap_m = 1e-4\n");
    t
}

#[test]
fn lid_and_bed_weigh_on_floor_and_wall() {
    // Statics: once settled, floor + cylinder vertical forces carry grains + lid within 0.5%.
    let n = 60;
    let s = scene(&lidded_bed(n));
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    sim.advance(60_000, 5000).unwrap();
    let window = sim.advance(10_000, 100).unwrap();
    let w = &window[0];
    let mean = |f: usize| w.iter().map(|s| s.get(f)).sum::<f64>() / w.len() as f64;
    let floor = -mean(field::wall_force(0) + 2);
    let side = -mean(field::wall_force(1) + 2);
    let weight = (n as f64 * GRAIN_MASS + 0.02) * G;
    let lid_z = mean(field::body(2, 0, 0));
    let top = s.particles.len();
    let st = sim.read_state().unwrap();
    let highest = st[0][..top].iter().map(|g| g.x_m[2]).fold(0.0, f64::max);
    eprintln!("floor {floor:.6} N + wall {side:.6} N = {:.6} N; weight of grains + lid {weight:.6} N ({:+.3}%); lid at z = {lid_z:.5} m, highest grain centre {highest:.5} m; {} lid members",
        floor + side, 100.0 * ((floor + side) / weight - 1.0), s.n_members());
    assert!(((floor + side) / weight - 1.0).abs() < 0.005);
    assert!(lid_z > highest, "the lid must rest on top of the grains");
}

#[test]
fn mirror_textures_hold_what_their_buffers_hold() {
    // The walls' and pairs' tables are textures copied from their buffers (abi::MIRRORS): after
    // steps with fused and split kicks (grains, lid members, two replicas) and after a
    // checkpoint is put back, each holds its buffer's bytes exactly. The state (positions,
    // velocities, spins, forces, the lists) lives in textures only: a checkpoint put back gives
    // every buffer and texture it saved, byte for byte. The properties stay what set-up put
    // there.
    let gpu = gpu();
    let a = scene(&lidded_bed(40));
    let b = scene_with(&lidded_bed(40), &["run.seed=5"]);
    let mut sim = Simulation::new(gpu, &[a, b]).unwrap();
    let check = |sim: &Simulation, when: &str| {
        let got = sim.mirror_contents().unwrap();
        assert_eq!(got.len(), 2, "textures with a buffer: walls, pairs");
        for (name, tex, buf) in got {
            assert!(!tex.is_empty(), "{name}");
            assert!(tex == buf, "{when}: texture `{name}` differs from its buffer");
        }
    };
    check(&sim, "after set-up");
    let props = sim.sphere_props().unwrap();
    assert!(props.iter().flatten().all(|p| p.0 > 0.0 && p.1 > 0.0), "radii and masses are positive");
    sim.advance(3000, 700).unwrap();
    check(&sim, "after 3000 steps");
    let (step, saved) = (sim.step, sim.gpu_state().unwrap());
    sim.advance(500, 1000).unwrap();
    assert!(sim.gpu_state().unwrap() != saved, "500 more steps change the state");
    sim.set_gpu_state(step, &saved).unwrap();
    check(&sim, "after a checkpoint was put back");
    assert!(sim.gpu_state().unwrap() == saved, "the checkpoint put back is what was saved");
    assert_eq!(sim.sphere_props().unwrap(), props, "the properties' texture changed");
}
