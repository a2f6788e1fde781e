//! Several replicas with several bodies each (issue 28 item 4): the path the report's vane sweep
//! runs (a body's index from its replica and body_of), where every other test has one replica
//! or one body.

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::sim::Simulation;

const DT: f64 = 2.7e-6;
const STEPS: u64 = 3000;

/// A 15 mm cylinder with a flat floor, both shaken at `f` (A = 50 um: Gamma 4.5-72); a vane of
/// three 1.5 mm spheres along x, turning about z under a torque, among 8 grains moving towards it
/// on the floor; a lid of 2 mm spheres 2 um above 4 more grains on the floor (and 0.9 mm above
/// the vane).
fn bed(f: f64) -> String {
    let mut t = run_header(DT, STEPS, [0.0, 0.0, -9.81], [-0.016, -0.016, -0.001], [0.016, 0.016, 0.03]);
    t += "sample_every = 10\nmax_overlap_ratio = 0.2\n";
    t += &material("grain", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    t += &material("wall", 6e7, 1.3e8, 2.9e6, 2.3e4, 0.5);
    t += &material("lid", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    t += &material("vane", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    for p in ["grain:wall", "grain:lid", "grain:vane", "lid:vane"] {
        t += &format!("[pairs.\"{p}\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = 2.9e6\ngamma_t = 2.3e4\nmu = 0.5\n");
    }
    let motion = format!("motion = {{ amplitude_m = 5e-5, frequency_hz = {f} }}\n");
    t += &format!("[[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nmaterial = \"wall\"\n{motion}");
    t += &format!(
        "[[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = 0.015\nmaterial = \"wall\"\n{motion}"
    );
    t += "[[bodies]]\nname = \"vane\"\nkind = \"vane\"\ncenter_m = [0.0, 0.0, 0.0016]\nsphere_radius_m = 0.0015\nrows = 1\n\
          columns = 3\nmass_kg = 1e-3\ndof = \"rot_z\"\ninertia_kg_m2 = 2e-8\ntorque_n_m = 2e-5\nmaterial = \"vane\"\n";
    t += "[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, 0.006002]\nsphere_radius_m = 0.002\n\
          disc_radius_m = 0.014\nmass_kg = 0.005\ndof = \"z\"\nmaterial = \"lid\"\n";
    for (x, y) in [(-8.0, -8.0), (0.0, -8.0), (8.0, -8.0), (-8.0, 0.0), (8.0, 0.0), (-8.0, 8.0), (0.0, 8.0), (8.0, 8.0)]
    {
        let (x, y) = (x * 1e-3, y * 1e-3);
        t += &particle([x, y, GRAIN_R], [-30.0 * x, -30.0 * y, 0.0], [0.0; 3]);
    }
    // on the floor under the four lid members nearest (+-4, +-4) mm: the lid falls 2 um onto them
    let lid = &scene(&t).bodies[1];
    for (x, y) in [(-4e-3, -4e-3), (4e-3, -4e-3), (-4e-3, 4e-3), (4e-3, 4e-3)] {
        let near = lid.members.iter().map(|m| m.0).min_by(|a, b| {
            let d = |p: &[f64; 3]| (p[0] - x).hypot(p[1] - y);
            d(a).total_cmp(&d(b))
        });
        let m = near.unwrap();
        t += &particle([m[0], m[1], GRAIN_R], [0.0; 3], [0.0; 3]);
    }
    t
}

#[test]
fn three_replicas_with_a_lid_and_a_vane_each_are_each_what_they_are_alone() {
    // f = 150, 300, 600 Hz, 3000 steps (8 ms) in one batch, and each replica on its own: the
    // spheres' states (grains and the members of both bodies) and every sampled field (the
    // bodies' z, v_z, omega_z, force and torque included) bitwise equal. The replicas differ
    // from one another (each got its own drive), and the grains strike both bodies (their
    // contact force and torque are non-zero at some sample), so a body of one replica that
    // took another's state, or a replica that took another's wall motion, would show.
    let freqs = [150.0, 300.0, 600.0];
    let scenes: Vec<_> = freqs.iter().map(|&f| scene(&bed(f))).collect();
    assert_eq!(scenes[0].bodies.len(), 2);
    let gpu = gpu();
    let mut batch = Simulation::new(gpu, &scenes).unwrap();
    let series = batch.advance(STEPS, 10).unwrap();
    let st = batch.read_state().unwrap();
    let (vane_t, lid_f, lid_z) = (field::body(2, 0, 4), field::body(2, 1, 3), field::body(2, 1, 0));
    for (r, s) in scenes.iter().enumerate() {
        let mut alone = Simulation::new(gpu, std::slice::from_ref(s)).unwrap();
        let own = alone.advance(STEPS, 10).unwrap().remove(0);
        let own_st = alone.read_state().unwrap().remove(0);
        let hits = |k: usize| series[r].iter().filter(|x| x.get(k) != 0.0).count();
        let (vt, lf) = (hits(vane_t), hits(lid_f));
        let omega = series[r].last().unwrap().get(field::body(2, 0, 2));
        eprintln!(
            "f = {} Hz: vane torqued by grains at {vt} of {} samples, lid pushed at {lf}; vane at {omega:.4} rad/s, lid at z = {:.6} m; \
             {} spheres",
            freqs[r],
            series[r].len(),
            series[r].last().unwrap().get(lid_z),
            own_st.len()
        );
        assert!(vt > 0 && lf > 0, "f = {}: the grains must strike both bodies", freqs[r]);
        let first = st[r].iter().zip(&own_st).position(|(a, b)| a != b);
        assert!(
            first.is_none() && st[r].len() == own_st.len(),
            "f = {}: the batch's replica {r} differs from its run alone, first at sphere {first:?} ({} grains, then the \
             vane's 3 members and the lid's)",
            freqs[r],
            s.particles.len()
        );
        assert!(series[r] == own, "f = {}: the batch's replica {r} differs from its run alone (series)", freqs[r]);
    }
    assert!(st[0] != st[1] && st[1] != st[2] && st[0] != st[2], "the replicas must differ (each its own f)");
}
