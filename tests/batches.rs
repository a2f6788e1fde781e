//! Several replicas with several bodies each (issue 28 item 4): the path the report's vane sweep
//! runs (a body's index from its replica and body_of), where every other test has one replica
//! or one body.

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::sim::Simulation;

const DT: f64 = 2.7e-6;
const STEPS: u64 = 3000;

/// The lid and vane bed (common::lid_vane_bed), shaken at `f`.
fn bed(f: f64) -> String {
    lid_vane_bed(DT, STEPS, 10, f)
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
