//! Binary impacts against closed forms (elastic Hertz) and the f64 reference (damped).

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::reference::Reference;
use vibrodem::scenario::stability::{hertz_contact_time, hertz_max_overlap};
use vibrodem::sim::Simulation;

const SPEEDS: [f64; 3] = [0.05, 0.5, 5.0];
const DT: f64 = 1e-7;

/// Contact duration (s) and largest overlap (m) from per-step samples.
fn contact_stats(samples: &[vibrodem::observe::Sample], count_field: usize) -> (f64, f64) {
    let steps = samples.iter().filter(|s| s.get(count_field) > 0.0).count();
    let xi = samples.iter().map(|s| s.get(field::MAX_OVERLAP)).fold(0.0, f64::max);
    (steps as f64 * DT, xi)
}

#[test]
fn elastic_hertz_impact_sphere_sphere_matches_closed_form() {
    // Two grains approaching head-on at relative speed v, starting just in touch; no damping,
    // no friction, no gravity. Closed forms for F = k_n sqrt(R_eff) xi^1.5 (PHYSICS.md §1).
    let scenes: Vec<_> = SPEEDS
        .iter()
        .map(|&v| {
            let mut t = run_header(DT, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
            t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
            t += &particle([-GRAIN_R, 0.0, 0.0], [v / 2.0, 0.0, 0.0], [0.0; 3]);
            t += &particle([GRAIN_R, 0.0, 0.0], [-v / 2.0, 0.0, 0.0], [0.0; 3]);
            scene_with(&t, &["run.impact_speed_m_s=5.0", "run.max_overlap_ratio=0.3"])
        })
        .collect();
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, &scenes).unwrap();
    let m_eff = GRAIN_MASS / 2.0;
    let r_eff = GRAIN_R / 2.0;
    let t_max = hertz_contact_time(m_eff, K_N, r_eff, SPEEDS[0]);
    let series = sim.advance((1.3 * t_max / DT) as u64, 1).unwrap();
    let st = sim.read_state().unwrap();
    for (k, &v) in SPEEDS.iter().enumerate() {
        let (tc, xi) = contact_stats(&series[k], field::CONTACTS);
        let tc0 = hertz_contact_time(m_eff, K_N, r_eff, v);
        let xi0 = hertz_max_overlap(m_eff, K_N, r_eff, v);
        eprintln!("sphere-sphere v = {v} m/s: t_c = {tc:.6e} s (closed form {tc0:.6e}, {:+.4}%), xi_max = {xi:.6e} m ({xi0:.6e}, {:+.4}%)",
            100.0 * (tc / tc0 - 1.0), 100.0 * (xi / xi0 - 1.0));
        assert!((tc / tc0 - 1.0).abs() < 0.01, "contact time off by more than 1%");
        assert!((xi / xi0 - 1.0).abs() < 0.01, "max overlap off by more than 1%");
        // elastic: the grains leave with the speed they came with (0.1%)
        let v_out = st[k][1].v_m_s[0] - st[k][0].v_m_s[0];
        assert!((v_out / v - 1.0).abs() < 1e-3, "restitution {} != 1", v_out / v);
    }
}

#[test]
fn elastic_hertz_impact_sphere_wall_matches_closed_form() {
    let scenes: Vec<_> = SPEEDS
        .iter()
        .map(|&v| {
            let mut t = run_header(DT, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
            t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
            t += &wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "grain");
            t += &particle([0.0, 0.0, GRAIN_R], [0.0, 0.0, -v], [0.0; 3]);
            scene_with(&t, &["run.impact_speed_m_s=5.0", "run.max_overlap_ratio=0.3"])
        })
        .collect();
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, &scenes).unwrap();
    let t_max = hertz_contact_time(GRAIN_MASS, K_N, GRAIN_R, SPEEDS[0]);
    let series = sim.advance((1.3 * t_max / DT) as u64, 1).unwrap();
    let st = sim.read_state().unwrap();
    for (k, &v) in SPEEDS.iter().enumerate() {
        // sphere-wall: R_eff = R, m_eff = m
        let (tc, xi) = contact_stats(&series[k], field::WALL_CONTACTS);
        let xi = xi.max(series[k].iter().map(|_| 0.0).fold(0.0, f64::max));
        let tc0 = hertz_contact_time(GRAIN_MASS, K_N, GRAIN_R, v);
        let xi0 = hertz_max_overlap(GRAIN_MASS, K_N, GRAIN_R, v);
        // the wall overlap is not in max_overlap (grain-grain only): take it from the energy peak
        let u_max = series[k].iter().map(|s| s.get(field::U_ELASTIC)).fold(0.0, f64::max);
        let xi_u = (u_max / (0.4 * K_N * GRAIN_R.sqrt())).powf(0.4);
        let _ = xi;
        eprintln!("sphere-wall v = {v} m/s: t_c = {tc:.6e} s (closed form {tc0:.6e}, {:+.4}%), xi_max = {xi_u:.6e} m ({xi0:.6e}, {:+.4}%)",
            100.0 * (tc / tc0 - 1.0), 100.0 * (xi_u / xi0 - 1.0));
        assert!((tc / tc0 - 1.0).abs() < 0.01, "contact time off by more than 1%");
        assert!((xi_u / xi0 - 1.0).abs() < 0.01, "max overlap off by more than 1%");
        let e = st[k][0].v_m_s[2] / v;
        assert!((e - 1.0).abs() < 1e-3, "restitution {e} != 1");
    }
}

#[test]
fn damped_restitution_matches_reference_and_falls_with_speed() {
    // Sphere-wall impacts, one replica per (gamma_n, v): every point of this grid runs in the
    // same dispatches, for 1e5 steps (10 ms): long enough for every contact to end, the
    // overdamped ones at gamma_n = 2.9e8 included (they creep out over 6.5-9 ms). GPU vs the f64
    // reference: 1 - e within 1e-3 of its value (so a 1% error in gamma_n shows), and e itself
    // within 1% where it is tiny (2.9e8: e of 1e-5 .. 3e-4).
    let gammas = [2.9e5, 2.9e6, 2.9e7, 2.9e8];
    let speeds = [0.05, 0.2, 1.0];
    let mut scenes = Vec::new();
    for &g in &gammas {
        for &v in &speeds {
            let mut t = run_header(DT, 1, [0.0; 3], [-0.01; 3], [0.01, 0.01, 0.02]);
            t += &material("grain", K_N, 0.0, g, 0.0, 0.0);
            t += &wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "grain");
            t += &particle([0.0, 0.0, GRAIN_R], [0.0, 0.0, -v], [0.0; 3]);
            scenes.push(scene_with(&t, &["run.impact_speed_m_s=1.0", "run.max_overlap_ratio=0.3"]));
        }
    }
    let steps = 100_000;
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, &scenes).unwrap();
    let end = sim.advance(steps, steps).unwrap();
    let st = sim.read_state().unwrap();
    let mut e_gpu = Vec::new();
    for (k, s) in scenes.iter().enumerate() {
        let v = -s.particles[0].v_m_s[2];
        let (g, z) = (gammas[k / 3], st[k][0].x_m[2]);
        assert!(
            end[k][0].get(field::WALL_CONTACTS) == 0.0 && z > GRAIN_R,
            "gamma_n = {g:e}, v = {v}: still in contact (z = {z:e} m)"
        );
        let mut r = Reference::new(s);
        r.run(steps);
        let e_ref = r.v[0].z / v;
        let e = st[k][0].v_m_s[2] / v;
        let rel_loss = ((1.0 - e) - (1.0 - e_ref)) / (1.0 - e_ref);
        let rel_e = (e - e_ref) / e_ref;
        eprintln!("gamma_n = {g:.1e}, v = {v}: e_gpu = {e:.7e}, e_ref = {e_ref:.7e}: 1 - e off by {rel_loss:+.2e} of itself, e by {rel_e:+.2e}");
        assert!(rel_loss.abs() < 1e-3, "1 - e differs from the reference by more than 1e-3 of itself");
        if g == 2.9e8 {
            assert!(rel_e.abs() < 0.01, "the overdamped restitution differs from the reference by more than 1%");
        }
        e_gpu.push(e);
    }
    // faster impacts are more dissipative (viscoelastic Hertz): e falls with v at every gamma_n
    for (gi, g) in gammas.iter().enumerate() {
        let e = &e_gpu[3 * gi..3 * gi + 3];
        assert!(e[0] > e[1] && e[1] > e[2], "gamma_n = {g}: e does not fall with speed: {e:?}");
    }
    // the weakest damping agrees with the small-beta expansion (Schwager & Poeschel 1998)
    for (k, &v) in speeds.iter().enumerate() {
        let beta = gammas[0] * GRAIN_R.powf(0.2) * (GRAIN_MASS / K_N).powf(0.6) * v.powf(0.2);
        let e_th = 1.0 - 1.1534 * beta + 0.80 * beta * beta;
        eprintln!("small beta: v = {v}, beta = {beta:.4}, e = {:.6}, expansion {e_th:.6}", e_gpu[k]);
        assert!((e_gpu[k] - e_th).abs() < 2e-4, "e departs from the small-beta expansion");
    }
    // a replica run alone gives bitwise the same answer as in the batch
    let mut alone = Simulation::new(gpu, &scenes[7..8]).unwrap();
    alone.advance(steps, 1000).unwrap();
    assert_eq!(alone.read_state().unwrap()[0][0], st[7][0], "batched and single-replica runs differ");
}
