//! Every composed kernel variant compiles, and a scene turns on only the effects it calls for.

mod common;
use common::*;

use vibrodem::gpu::pipeline::{self, Specialisation};
use vibrodem::sim::{self, Simulation};

#[test]
fn every_effect_combination_compiles() {
    let gpu = gpu();
    let mut n = 0;
    for bits in 0..64u32 {
        let spec = Specialisation {
            rotation: bits & 1 != 0,
            friction: bits & 2 != 0,
            gravity: bits & 4 != 0,
            compensated: bits & 8 != 0,
            n_per_replica: 7,
            n_replicas: 3,
            n_types: 2,
            n_walls: if bits & 16 != 0 { 4 } else { 0 },
            n_bodies: if bits & 32 != 0 { 2 } else { 0 },
            n_tracers: if bits & 16 != 0 { 3 } else { 0 },
            max_nbr: 24,
            cell_cap: 8,
        };
        for def in sim::all_kernels() {
            pipeline::build(gpu, def, &spec).unwrap_or_else(|e| panic!("{e:#}"));
            n += 1;
        }
    }
    eprintln!("{n} pipelines compiled");
    assert_eq!(n, 64 * sim::all_kernels().len());
}

#[test]
fn scenes_turn_on_only_the_effects_they_use() {
    let gpu = gpu();
    // frictionless, no gravity, no walls: no tangential history, no rotation, no gravity, no walls
    let mut t = run_header(1e-6, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
    t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    t += &particle([0.0; 3], [0.0; 3], [0.0; 3]);
    let s = scene(&t);
    let sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    assert!(!sim.spec.friction && !sim.spec.rotation && !sim.spec.gravity);
    assert_eq!(sim.spec.n_walls, 0, "the wall loop is compiled out (N_WALLS = 0)");
    // friction turns on history and rotation; walls and gravity as given
    let mut t = run_header(1e-6, 1, [0.0, 0.0, -9.81], [-0.01; 3], [0.01; 3]);
    t += &material("grain", K_N, 1.3e8, 0.0, 0.0, 0.5);
    t += &wall([0.0, 0.0, -0.005], [0.0, 0.0, 1.0], "grain");
    t += &particle([0.0; 3], [0.0; 3], [0.0; 3]);
    let s = scene(&t);
    let sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    assert!(sim.spec.friction && sim.spec.rotation && sim.spec.gravity);
    assert_eq!(sim.spec.n_walls, 1);
    // rotation can be switched off explicitly while friction stays on
    let s = scene_with(&t, &["effects.rotation=false"]);
    let sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    assert!(sim.spec.friction && !sim.spec.rotation);
    // a step without bodies is two passes (contacts, integration), whatever else the scene has
    assert_eq!(sim.step_plan(), ["contact.pair_forces", "integrate.step"]);
}
