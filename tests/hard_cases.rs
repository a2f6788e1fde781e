//! Hard cases (issue 10): each must stay stable (finite, inside the container, energy bounded by
//! the work put in, overlaps below a stated fraction of the radius, no tunnelling through the
//! lid) or be refused before it starts by the stability check, with a message naming the key and
//! the safe range. Shortened for CI where the case allows; each says by how much.

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::reference::Reference;
use vibrodem::scenario::stability::{self, hertz_contact_time, hertz_max_overlap};
use vibrodem::scenario::Scene;
use vibrodem::selftest::checks::Watch;
use vibrodem::sim::Simulation;
use vibrodem::state::State;

const G: f64 = 9.81;
const PAPER_DT: f64 = 2.7e-6;

/// Runs `steps` in chunks of `chunk`, checking every grain's gap to every (moving) wall and to
/// the lid after each chunk from the host's own geometry (the selftest's watch).
fn watch(sim: &mut Simulation, scene: &Scene, steps: u64, chunk: u64) -> Watch {
    vibrodem::selftest::checks::watch(sim, scene, steps, chunk).unwrap_or_else(|e| panic!("{e:#}"))
}

/// The stability verdict every watched case must pass: `bound_r` is the stated overlap bound.
fn assert_stable(what: &str, w: &Watch, bound_r: f64, lid: bool) {
    eprintln!(
        "{what}: worst wall gap {:+.4} R, largest overlap {:.4} R (bound {bound_r} R), {} grain centre to lid {:.2e} m, \
         change of mechanical energy {:.3e} J for {:.3e} J put in",
        w.worst_gap_r,
        w.max_overlap_r,
        if lid { "closest" } else { "no lid:" },
        w.under_lid_m,
        w.d_mech_j,
        w.e_in_j
    );
    assert!(!w.non_finite, "{what}: a grain's position or velocity is not finite");
    assert!(w.worst_gap_r > -bound_r, "{what}: a grain overlaps a wall by more than {bound_r} R");
    assert!(w.max_overlap_r < bound_r, "{what}: a grain-grain overlap exceeds {bound_r} R");
    if lid {
        assert!(w.under_lid_m > GRAIN_R, "{what}: a grain went through the lid");
    }
    // energy bounded: what the bed gains is at most what was put in (contacts only dissipate)
    let scale = w.e_in_j.abs().max(1e-9);
    assert!(w.d_mech_j <= w.e_in_j + 0.02 * scale, "{what}: energy grew beyond the work put in");
}

// ---------------------------------------------------------------- the small apparatus

// the selftest's small-apparatus scenes (src/selftest/checks.rs), panicking where it returns errors
use vibrodem::selftest::checks;

fn apparatus(n: usize, amp: f64, freq: f64, extra: &[String]) -> Scene {
    checks::apparatus(n, amp, freq, extra).unwrap_or_else(|e| panic!("{e:#}"))
}

/// 60 grains and the 20 g lid settled in the small apparatus, once per test binary.
fn settled() -> State {
    checks::settled(gpu()).unwrap_or_else(|e| panic!("{e:#}"))
}

fn continuing(s: Scene, st: &State) -> (Scene, Simulation<'static>) {
    checks::continuing(gpu(), s, st).unwrap_or_else(|e| panic!("{e:#}"))
}

#[test]
fn a_bed_at_rest_stays_at_rest_for_2e5_steps() {
    // The settled bed in a still container for 200,000 steps (0.54 s: what CI's time allows;
    // 1e6 steps would take 4 minutes of lavapipe). No creep: over the second half every grain stays within 1 um of
    // where it was, less than it moved in the first (what is left of the settling decays), and
    // the kinetic energy stays at its floor (below the settled threshold, 1e-7 J).
    let (s, mut sim) = continuing(apparatus(60, 0.0, 0.0, &[]), &settled());
    let at = |sim: &Simulation| sim.read_state().unwrap().remove(0);
    let moved = |a: &[vibrodem::sim::GrainState], b: &[vibrodem::sim::GrainState]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (0..3).map(|k| (p.x_m[k] - q.x_m[k]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    };
    let x0 = at(&sim);
    let w1 = watch(&mut sim, &s, 100_000, 20_000);
    let x1 = at(&sim);
    let w2 = watch(&mut sim, &s, 100_000, 20_000);
    let x2 = at(&sim);
    let n = sim.n_grains;
    let (first, second) = (moved(&x0[..n], &x1[..n]), moved(&x1[..n], &x2[..n]));
    let k_max = w1.samples.iter().chain(&w2.samples).map(|x| x.get(field::K)).fold(0.0, f64::max);
    eprintln!("largest displacement: {first:.3e} m in the first 1e5 steps, {second:.3e} m in the second; K at most {k_max:.2e} J");
    assert_stable("bed at rest, first half", &w1, 0.1, true);
    assert_stable("bed at rest, second half", &w2, 0.1, true);
    assert!(second < 1e-6 && second <= first, "the bed creeps");
    assert!(k_max < 1e-7, "the bed at rest gained kinetic energy");
}

// ---------------------------------------------------------------- single grains and bodies

fn funnel_or_cone(apex_up: bool, grains: &str, amp: f64) -> String {
    let mut t = run_header(PAPER_DT, 1, [0.0, 0.0, -G], [-0.016, -0.016, -0.008], [0.016, 0.016, 0.03]);
    t += "sample_every = 100\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &material("wall", 6e7, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += "[pairs.\"grain:wall\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = 2.9e7\ngamma_t = 2.3e5\nmu = 0.5\n";
    t += &format!(
        "[[walls]]\nkind = \"cone\"\npoint_m = [0.0, 0.0, 0.0]\nhalf_angle_deg = 67.11\napex_up = {apex_up}\nmaterial = \"wall\"\n\
         motion = {{ amplitude_m = {amp:e}, frequency_hz = 200.0 }}\n\
         [[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = 0.015\nmaterial = \"wall\"\n\
         motion = {{ amplitude_m = {amp:e}, frequency_hz = 200.0 }}\n"
    );
    t + grains
}

#[test]
fn a_single_grain_follows_the_f64_reference() {
    // One grain (a batch of one sphere: every reduction and dispatch at its smallest), dropped
    // from rest 5 mm above the apex-up cone, off its axis: it follows the f64 reference of the
    // same force law for 5000 steps (13.5 ms, in which it falls 0.89 mm, still in flight), to
    // 1e-6 m. Landing on the cone and rolling down it at 5/7 g sin(beta): tests/curved_walls.rs.
    let t = funnel_or_cone(true, &particle([0.004, 0.001, 0.006], [0.0; 3], [0.0; 3]), 0.0);
    let s = scene(&t);
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let mut twin = Reference::new(&s);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        sim.advance(100, 100).unwrap();
        twin.run(100);
        let g = sim.read_state().unwrap()[0][0];
        worst = worst.max((0..3).map(|k| (g.x_m[k] - twin.x[0][k]).powi(2)).sum::<f64>().sqrt());
    }
    let g = sim.read_state().unwrap()[0][0];
    eprintln!("single grain: at {:?} m after 5000 steps, largest distance to the f64 twin {worst:.2e} m", g.x_m);
    assert!(g.x_m[2] < 0.006 - 1e-4, "the grain did not fall");
    assert!(worst < 1e-6, "the single grain leaves the f64 reference");
}

#[test]
fn grains_jammed_at_the_funnel_apex_and_in_the_floor_wall_corner_stay_put_under_drive() {
    // One grain resting in the apex of a funnel (cone apex down: it touches the cone on a
    // circle, where the surface normal is singular) and one in the corner of the apex-up cone and
    // the cylinder; both containers shake at 200 Hz, A = 0.053 mm (Gamma 8.5) for 37,000 steps.
    let beta = (90.0f64 - 67.11).to_radians();
    let apex_h = GRAIN_R / beta.cos() + 2e-5;
    let rho = 0.015 - GRAIN_R - 2e-5;
    let corner_z = -rho * beta.tan() + GRAIN_R / beta.cos() + 2e-5;
    for (what, apex_up, x) in
        [("funnel apex", false, [0.0, 0.0, apex_h]), ("floor-wall corner", true, [rho, 0.0, corner_z])]
    {
        let s = scene(&funnel_or_cone(apex_up, &particle(x, [0.0; 3], [0.0; 3]), 5.3e-5));
        let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
        let w = watch(&mut sim, &s, 37_000, 1000);
        assert_stable(what, &w, 0.1, false);
        let g = sim.read_state().unwrap()[0][0];
        let moved = (0..3).map(|k| (g.x_m[k] - x[k]).powi(2)).sum::<f64>().sqrt();
        eprintln!("{what}: ends {moved:.2e} m from where it started");
        assert!(moved < 2e-3, "{what}: the grain left its place");
    }
}

#[test]
fn head_on_impacts_at_5_m_s_at_the_paper_dt_match_the_f64_reference() {
    // Grain on grain and grain on wall at 5 m/s with the paper's contact set (a) and dt: the
    // stability check accepts them (the contact spans ~75 steps); the restitution matches the
    // f64 reference to 0.5%, the overlap stays below the stated 0.25 R (closed form 0.17 R), and
    // the grains come apart (no tunnelling).
    let v = 5.0;
    let mut t = run_header(PAPER_DT, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
    t += "impact_speed_m_s = 5.0\nmax_overlap_ratio = 0.25\nsample_every = 1\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &wall([0.0, 0.0, -0.008], [0.0, 0.0, 1.0], "grain");
    t += &particle([-GRAIN_R - 1e-6, 0.0, 0.0], [v / 2.0, 0.0, 0.0], [0.0; 3]);
    t += &particle([GRAIN_R + 1e-6, 0.0, 0.0], [-v / 2.0, 0.0, 0.0], [0.0; 3]);
    t += &particle([0.006, 0.0, -0.008 + GRAIN_R + 1e-6], [0.0, 0.0, -v], [0.0; 3]);
    let s = scene(&t);
    assert!(stability::check(&s, None).ok);
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let mut twin = Reference::new(&s);
    // the wall contact (m_eff = m, R_eff = R) lasts 15% longer than the pair's
    let steps = (2.0 * hertz_contact_time(GRAIN_MASS / 2.0, K_N, GRAIN_R / 2.0, v) / PAPER_DT) as u64;
    let ser = sim.advance(steps, 1).unwrap().remove(0);
    twin.run(steps);
    let g = sim.read_state().unwrap().remove(0);
    let xi = ser.iter().map(|x| x.get(field::MAX_OVERLAP)).fold(0.0, f64::max);
    let e_pair = (g[1].v_m_s[0] - g[0].v_m_s[0]) / v;
    let e_pair_ref = (twin.v[1][0] - twin.v[0][0]) / v;
    let e_wall = g[2].v_m_s[2] / v;
    let e_wall_ref = twin.v[2][2] / v;
    eprintln!(
        "5 m/s: grain-grain e = {e_pair:.5} (f64 {e_pair_ref:.5}), grain-wall e = {e_wall:.5} (f64 {e_wall_ref:.5}), \
         largest overlap {:.4} R (closed form, undamped {:.4} R)",
        xi / GRAIN_R,
        hertz_max_overlap(GRAIN_MASS / 2.0, K_N, GRAIN_R / 2.0, v) / GRAIN_R
    );
    assert!(e_pair > 0.0 && e_pair < 1.0 && e_wall > 0.0 && e_wall < 1.0, "restitution outside (0, 1)");
    assert!((e_pair / e_pair_ref - 1.0).abs() < 5e-3 && (e_wall / e_wall_ref - 1.0).abs() < 5e-3);
    assert!(xi < 0.25 * GRAIN_R);
    assert!(g[1].x_m[0] - g[0].x_m[0] > 2.0 * GRAIN_R, "the grains did not come apart");
    assert!(g[2].x_m[2] > -0.008 + GRAIN_R, "the grain did not leave the wall");
}
