//! Friction on the bodies and mixed materials, against closed forms (PHYSICS.md §1, issue 28
//! items 1 and 2). In every scene here the grain:body coefficients differ from grain:grain's and
//! from body:body's, so a pair lookup that takes the wrong row of the table changes the numbers.

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::scenario::stability::{hertz_contact_time, hertz_max_overlap};
use vibrodem::sim::Simulation;

const G: f64 = 9.81;

/// Overlap at which a Hertz contact carries `force` (N): k_n sqrt(R_eff) xi^1.5 = force.
fn static_overlap(force: f64, k_n: f64, r_eff: f64) -> f64 {
    (force / (k_n * r_eff.sqrt())).powf(2.0 / 3.0)
}

fn pair(a: &str, b: &str, k_n: f64, k_t: f64, gamma_n: f64, gamma_t: f64, mu: f64) -> String {
    format!(
        "[pairs.\"{a}:{b}\"]\nk_n = {k_n:e}\nk_t = {k_t:e}\ngamma_n = {gamma_n:e}\ngamma_t = {gamma_t:e}\nmu = {mu}\n"
    )
}

fn grain_at(x: [f64; 3], v: [f64; 3], w: [f64; 3]) -> String {
    particle(x, v, w)
}

// ---------------------------------------------------------------------------------------------
// Item 1: friction on a vane member and on a lid member, and a grain rolling on the lid.
// ---------------------------------------------------------------------------------------------

/// grain:grain and body:body coefficients that no contact of these scenes uses (a lookup that
/// took either row for a grain:body contact would change mu by a factor 5/3 or 3).
fn materials_with(body: &str, mu_gb: f64, gamma_t_gb: f64) -> String {
    let mut t = material("grain", K_N, 1.3e8, 2.9e5, 2.3e3, 0.5);
    t += &material(body, 1.2e8, 1.3e8, 2.9e5, 2.3e3, 0.9);
    t += &pair("grain", body, 4e7, 1.3e8, 2.9e5, gamma_t_gb, mu_gb);
    t
}

const K_GB: f64 = 4e7;
const MU_GB: f64 = 0.3;

/// A grain pressed by gravity (along -x) against the +x side of a body member centred at
/// `member` (radius `rm`), at the static overlap, spinning at `w`.
fn pressed_grain(member: [f64; 3], rm: f64, w: [f64; 3]) -> String {
    let r_eff = GRAIN_R * rm / (GRAIN_R + rm);
    let xi = static_overlap(GRAIN_MASS * G, K_GB, r_eff);
    grain_at([member[0] + rm + GRAIN_R - xi, member[1], member[2]], [0.0; 3], w)
}

#[test]
fn a_grain_sliding_on_a_vane_member_turns_the_vane_by_its_arm_plus_the_member_radius() {
    // A vane of 1 x 2 spheres (R_m = 2.25 mm at x = +-0.75 R_m), rotating about z, with an
    // inertia of 1 kg m^2 (it turns by < 1e-9 rad here). A grain spinning at 50 rad/s about z
    // is pressed by gravity along -x against the +x member (contact normal +x), so it slides at
    // the Coulomb limit: F_t = mu m g along +y on the grain. On the vane: F = (-m g, -mu m g, 0)
    // at the member, whose own torque is -R_m n x F_t = -R_m mu m g z. The z torque of the body is
    // arm x F + the member's own torque = -(a + R_m) mu m g; without the member's own torque it
    // would be -a mu m g, 57% less. The grain's spin falls at 5/2 mu g / R.
    // Tolerance 1%: the normal force is m g to 1e-4 (the grain starts at its static overlap,
    // f32 positions), the normal turns by < 1e-3 rad as the grain slides 1 um.
    let (rm, a) = (2.25e-3, 0.75 * 2.25e-3);
    let mut t = run_header(2.7e-6, 1, [-G, 0.0, 0.0], [-0.02; 3], [0.02; 3]);
    t += &materials_with("vane", MU_GB, 2.3e3);
    t += "[[bodies]]\nname = \"vane\"\nkind = \"vane\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = 0.00225\nrows = 1\ncolumns = 2\nmass_kg = 0.01\ndof = \"rot_z\"\ninertia_kg_m2 = 1.0\nmaterial = \"vane\"\n";
    let w0 = 50.0;
    t += &pressed_grain([a, 0.0, 0.0], rm, [0.0, 0.0, w0]);
    let s = scene(&t);
    assert_eq!(s.n_members(), 2);
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let steps = 300;
    let series = sim.advance(steps, 1).unwrap().remove(0);
    let st = sim.read_state().unwrap().remove(0);
    let (f, fn_) = (MU_GB * GRAIN_MASS * G, GRAIN_MASS * G);
    let tz_expect = -(a + rm) * f;
    let tz = field::body(0, 0, 4);
    // the spring reaches the Coulomb limit within a step or two: skip 10
    let worst = series[10..].iter().map(|smp| (smp.get(tz) / tz_expect - 1.0).abs()).fold(0.0, f64::max);
    let member = st[2]; // grains, then the members in order: member 1 is at +x
    let w_drop = (w0 - st[0].w_rad_s[2]) / (steps as f64 * 2.7e-6);
    let w_drop_expect = 2.5 * MU_GB * G / GRAIN_R;
    eprintln!(
        "vane torque {:.6e} N m, closed form -(a + R_m) mu m g = {tz_expect:.6e} (worst {:.3}%; without the member's own torque {:.6e}); \
         member force {:?} N (closed form [-{fn_:.4e}, -{f:.4e}, 0]), own torque z {:.4e} N m (-R_m mu m g = {:.4e}); \
         grain spin falls at {w_drop:.2} rad/s^2 (5/2 mu g / R = {w_drop_expect:.2})",
        series.last().unwrap().get(tz),
        100.0 * worst,
        -a * f,
        member.f_n,
        member.tau_n_m[2],
        -rm * f
    );
    assert!(worst < 0.01, "the vane's torque departs from -(a + R_m) mu m g");
    assert!((member.f_n[0] / -fn_ - 1.0).abs() < 0.01 && (member.f_n[1] / -f - 1.0).abs() < 0.01);
    assert!((member.tau_n_m[2] / (-rm * f) - 1.0).abs() < 0.01, "the member's own torque");
    assert!((w_drop / w_drop_expect - 1.0).abs() < 0.01, "the grain's spin-down");
}

/// A lid of 1 mm spheres filling a 5 mm disc (edge member at x = 4 mm), free along z, 1 kg.
const LID_5MM: &str = "[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = 0.001\ndisc_radius_m = 0.005\nmass_kg = 1.0\ndof = \"z\"\nmaterial = \"lid\"\n";

#[test]
fn a_grain_sliding_on_a_lid_member_pushes_and_turns_the_lid_by_the_closed_forms() {
    // The lid's edge member (R_m = 1 mm, arm a = 4 mm) with a grain pressed against its +x side
    // by gravity along -x, sliding at the Coulomb limit. Replica 0: the grain spins about z, the
    // friction on the lid is -mu m g along y: z torque -(a + R_m) mu m g (-a mu m g without the
    // member's own torque: 20% less), no z force. Replica 1: it spins about y, the friction on the
    // lid is +mu m g along z: z force mu m g, no z torque. The lid (1 kg) moves by < 1e-9 m.
    // Tolerance 1%, as for the vane; the zero components within 1% of mu m g (a torque or force
    // in the wrong component would be the whole of it).
    let rm = 1e-3;
    let scenes: Vec<_> = [[0.0, 0.0, 50.0], [0.0, 50.0, 0.0]]
        .iter()
        .map(|w| {
            let mut t = run_header(2.7e-6, 1, [-G, 0.0, 0.0], [-0.02; 3], [0.02; 3]);
            t += &materials_with("lid", MU_GB, 2.3e3);
            t += LID_5MM;
            t += &pressed_grain([4e-3, 0.0, 0.0], rm, *w);
            scene(&t)
        })
        .collect();
    assert_eq!(scenes[0].bodies[0].members.iter().map(|m| m.0[0]).fold(0.0, f64::max), 4e-3);
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, &scenes).unwrap();
    let series = sim.advance(300, 1).unwrap();
    let f = MU_GB * GRAIN_MASS * G;
    let (fz, tz) = (field::body(0, 0, 3), field::body(0, 0, 4));
    let worst = |r: usize, k: usize, expect: f64, scale: f64| {
        series[r][10..].iter().map(|smp| (smp.get(k) - expect).abs() / scale).fold(0.0, f64::max)
    };
    let tz_expect = -(4e-3 + rm) * f;
    let (t0, z0) = (worst(0, tz, tz_expect, tz_expect.abs()), worst(0, fz, 0.0, f));
    let (f1, t1) = (worst(1, fz, f, f), worst(1, tz, 0.0, (4e-3 + rm) * f));
    eprintln!(
        "spin about z: lid torque {:.6e} N m (closed form {tz_expect:.6e}, worst {:.3}%; without the own torque {:.6e}), z force within {:.2}% of mu m g of 0; \
         spin about y: lid z force {:.6e} N (mu m g = {f:.6e}, worst {:.3}%), z torque within {:.2}% of 0",
        series[0].last().unwrap().get(tz),
        100.0 * t0,
        -4e-3 * f,
        100.0 * z0,
        series[1].last().unwrap().get(fz),
        100.0 * f1,
        100.0 * t1
    );
    assert!(t0 < 0.01, "the lid's torque departs from -(a + R_m) mu m g");
    assert!(f1 < 0.01, "the lid's z force departs from mu m g");
    assert!(z0 < 0.01 && t1 < 0.01, "a force or torque in the wrong component");
}

#[test]
fn a_grain_sliding_then_rolling_on_the_lid_pushes_it_by_mu_m_g_then_by_nothing() {
    // A lid of one sphere (R_m = 10 mm: the grain's path curves by < 1.5e-3 rad), free along z,
    // 1 kg; gravity along -x presses a grain against its +x side; the grain starts at v0 = 0.01 m/s
    // along +z without spin. It slides, friction mu m g (grain:lid mu) pushing the lid along +z
    // and spinning the grain up, omega_y = -5/2 (mu g / R) t, until it rolls at
    // t* = 2 v0 / (7 mu g) (0.97 ms); then v = 5/7 v0 and omega_y = -5 v0 / (7 R), and the
    // lid feels no z force. Tolerance 1% for the slopes and the end values (the normal force is
    // m g to 1e-3: f32 resolves the 1.3 um overlap of centres 12 mm apart to 1e-9 m; on the
    // curved path gravity's share along it and the centripetal term are under 1e-3 g); the
    // z force from t* + 0.5 ms (5 decay times of the spring's transient, ~1e-4 s) below 2% of
    // mu m g (the static friction that keeps it rolling on the curve: 2/7 m g theta, under
    // 1e-3 m g).
    let (rm, v0) = (0.01, 0.01);
    let mut t = run_header(2.7e-6, 1, [-G, 0.0, 0.0], [-0.02; 3], [0.02; 3]);
    t += "sample_every = 10\n";
    // gamma_t near the critical damping of the tangential spring (k_t p = 6.5e3 N/m against
    // 2/7 m: 9.2e3 rad/s; 3.5 p gamma_t = 1.75e4 1/s), else the spring rings at mu m g for ~25 ms
    // once the grain sticks. Its damper alone then holds the slip once the slip speed is under
    // mu m g / (p m gamma_t) = 6e-4 m/s (from 0.94 t*): the sliding window ends at 0.75 t*.
    t += &materials_with("lid", MU_GB, 1e8);
    t += "[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = 0.01\ndisc_radius_m = 0.0101\nmass_kg = 1.0\ndof = \"z\"\nmaterial = \"lid\"\n";
    let r_eff = GRAIN_R * rm / (GRAIN_R + rm);
    let xi = static_overlap(GRAIN_MASS * G, K_GB, r_eff);
    t += &grain_at([rm + GRAIN_R - xi, 0.0, 0.0], [0.0, 0.0, v0], [0.0; 3]);
    let s = scene(&t);
    assert_eq!(s.n_members(), 1);
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let t_star = 2.0 * v0 / (7.0 * MU_GB * G);
    let steps = ((t_star + 8e-4) / 2.7e-6) as u64;
    let series = sim.advance(steps, 10).unwrap().remove(0);
    let st = sim.read_state().unwrap().remove(0);
    let inertia = 0.4 * GRAIN_MASS * GRAIN_R * GRAIN_R;
    let f = MU_GB * GRAIN_MASS * G;
    let fz = field::body(0, 0, 3);
    let slope = -2.5 * MU_GB * G / GRAIN_R;
    let (mut worst_f, mut after) = (0.0f64, 0.0f64);
    let sliding: Vec<_> = series.iter().filter(|x| x.t_s > 0.1 * t_star && x.t_s < 0.75 * t_star).collect();
    let (first, last) = (sliding[0], sliding[sliding.len() - 1]);
    let w_of = |x: &vibrodem::observe::Sample| x.get(field::SPIN_X + 1) / inertia;
    let w_slope = (w_of(last) - w_of(first)) / (last.t_s - first.t_s);
    let worst_w = (w_slope / slope - 1.0).abs();
    for smp in &series {
        if smp.t_s > 5e-5 && smp.t_s < 0.75 * t_star {
            worst_f = worst_f.max((smp.get(fz) / f - 1.0).abs());
        }
        if smp.t_s > t_star + 5e-4 {
            after = after.max(smp.get(fz).abs() / f);
        }
    }
    let (w_end, v_end) = (st[0].w_rad_s[1], st[0].v_m_s[2]);
    let (w_roll, v_roll) = (-5.0 * v0 / (7.0 * GRAIN_R), 5.0 * v0 / 7.0);
    eprintln!(
        "sliding: lid z force within {:.3}% of mu m g = {f:.4e} N, spin-up {w_slope:.2} rad/s^2 ({:+.3}% of -5/2 mu g / R); \
         rolling after t* = {t_star:.3e} s: lid z force at most {:.3}% of mu m g; omega_y = {w_end:.5} rad/s (-5 v0 / 7 R = {w_roll:.5}), \
         v_z = {v_end:.6} m/s (5/7 v0 = {v_roll:.6})",
        100.0 * worst_f,
        100.0 * (w_slope / slope - 1.0),
        100.0 * after
    );
    assert!(worst_f < 0.01, "the lid's z force while the grain slides is not mu m g");
    assert!(worst_w < 0.01, "the grain's spin-up while it slides");
    assert!(after < 0.02, "the lid is still pushed once the grain rolls");
    assert!((w_end / w_roll - 1.0).abs() < 0.01 && (v_end / v_roll - 1.0).abs() < 0.01, "not rolling at 5/7 v0");
}

// ---------------------------------------------------------------------------------------------
// Item 2: two materials, each pair with its own k_n, gamma_n and mu.
// ---------------------------------------------------------------------------------------------

const DT: f64 = 5e-7;
const V: f64 = 0.2;
/// grain:grain, grain:lid and lid:lid (never in contact here: a lookup that took it would show)
const KN: [f64; 3] = [6.1e7, 2.5e7, 1.5e8];
const MU: [f64; 3] = [0.5, 0.2, 0.9];
const GAMMA: [f64; 3] = [1.2e6, 4e5, 3e6];
const R_LID: f64 = 3e-3;
const M_LID: f64 = 0.01;
const LID_Z: f64 = -0.006;

/// A run of four replicas of one shape (grains A, B, C and a lid of one 3 mm sphere free along
/// z): 0 and 1 elastic, 2 and 3 damped (normal damping only); in 0 and 2 A and B meet head-on
/// along x at relative speed V, in 1 and 3 C falls on the lid at V; the pair not in play is
/// parked apart. In the elastic runs the striking grain spins at 1000 rad/s, so its contact
/// slides throughout (R w = 2 m/s > 7 mu V, what the friction can take out of it).
fn mixed(replica: usize) -> vibrodem::scenario::Scene {
    let damped = replica >= 2;
    let g = |k: usize| if damped { GAMMA[k] } else { 0.0 };
    let mut t = run_header(DT, 1, [0.0; 3], [-0.015; 3], [0.015; 3]);
    t += "impact_speed_m_s = 1.0\nmax_overlap_ratio = 0.3\n";
    t += &material("grain", KN[0], 1.3e8, g(0), 0.0, MU[0]);
    t += &material("lid", KN[2], 1.3e8, g(2), 0.0, MU[2]);
    t += &pair("grain", "lid", KN[1], 1.3e8, g(1), 0.0, MU[1]);
    t += &format!("[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, {LID_Z}]\nsphere_radius_m = {R_LID}\ndisc_radius_m = 0.00301\nmass_kg = {M_LID}\ndof = \"z\"\nmaterial = \"lid\"\n");
    let spin = if damped { 0.0 } else { 1000.0 };
    if replica.is_multiple_of(2) {
        t += &grain_at([-GRAIN_R, 0.006, 0.006], [V / 2.0, 0.0, 0.0], [0.0, 0.0, spin]);
        t += &grain_at([GRAIN_R, 0.006, 0.006], [-V / 2.0, 0.0, 0.0], [0.0; 3]);
        t += &grain_at([0.0, -0.008, 0.008], [0.0; 3], [0.0; 3]);
    } else {
        t += &grain_at([-0.008, 0.008, 0.008], [0.0; 3], [0.0; 3]);
        t += &grain_at([0.008, 0.008, 0.008], [0.0; 3], [0.0; 3]);
        t += &grain_at([0.0, 0.0, LID_Z + R_LID + GRAIN_R], [0.0, 0.0, -V], [spin, 0.0, 0.0]);
    }
    scene(&t)
}

#[test]
fn each_pair_of_materials_collides_and_slides_with_its_own_coefficients() {
    // Per pair (grain:grain, grain:lid), in one run of four replicas sharing one pair table
    // shape, against the closed forms of that pair's coefficients (PHYSICS.md §1):
    //  - elastic: contact time and largest overlap of Hertz with that pair's k_n, R_eff, m_eff
    //    (grain:lid: R_eff = 2 * 3 / 5 mm, m_eff = m M / (m + M)), to 1% (as tests/impacts.rs:
    //    720-1400 steps per contact); the sliding friction turns the line of centres by ~1e-2
    //    rad, so e along x is not 1 here (0.9957 measured) and is not asserted;
    //  - the sliding spinner: its spin changes by 5/2 mu J_n / (m R), J_n = m |dv_n| (from its
    //    own velocity change), with that pair's mu, to 1% (the contact normal turns by < 5e-3 rad
    //    as the centres pass each other: a second-order error);
    //  - damped: e against the small-beta expansion 1 - 1.1534 beta + 0.80 beta^2 of that
    //    pair's beta (0.022 and 0.019; the next term, ~0.5 beta^3, is under 1e-5) within 3e-4,
    //    about 1% of 1 - e (the first-order dt error of the damping force, ~1/700 of 1 - e, and
    //    the series' truncation well inside it).
    // The three rows of the table differ in k_n by 2.4-6x and in mu by 2.5-4.5x: a pair that took
    // its coefficients from either sphere's own type, or from row 0, moves every number by far
    // more than these tolerances.
    let scenes: Vec<_> = (0..4).map(mixed).collect();
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, &scenes).unwrap();
    let m = GRAIN_MASS;
    let m_eff = [m / 2.0, m * M_LID / (m + M_LID)];
    let r_eff = [GRAIN_R / 2.0, GRAIN_R * R_LID / (GRAIN_R + R_LID)];
    let tc0: Vec<f64> = (0..2).map(|p| hertz_contact_time(m_eff[p], KN[p], r_eff[p], V)).collect();
    let steps = (1.3 * tc0.iter().cloned().fold(0.0, f64::max) / DT) as u64;
    let x0 = sim.read_state().unwrap();
    let series = sim.advance(steps, 1).unwrap();
    let st = sim.read_state().unwrap();
    for p in 0..2 {
        let name = ["grain:grain", "grain:lid"][p];
        // elastic replica p
        let s = &series[p];
        let tc = s.iter().filter(|x| x.get(field::CONTACTS) > 0.0).count() as f64 * DT;
        let xi = s.iter().map(|x| x.get(field::MAX_OVERLAP)).fold(0.0, f64::max);
        let xi0 = hertz_max_overlap(m_eff[p], KN[p], r_eff[p], V);
        assert_eq!(s.last().unwrap().get(field::CONTACTS), 0.0, "{name}: still in contact");
        // (striker, target): A and B, or C and the lid's sphere
        let (a, b, axis) = if p == 0 { (0, 1, 0) } else { (2, 3, 2) };
        let rel = |x: &[vibrodem::sim::GrainState]| x[a].v_m_s[axis] - x[b].v_m_s[axis];
        let e_x = -rel(&st[p]) / rel(&x0[p]);
        let spin_axis = if p == 0 { 2 } else { 0 };
        let dw = (st[p][a].w_rad_s[spin_axis] - 1000.0).abs();
        let jn = m * (st[p][a].v_m_s[axis] - x0[p][a].v_m_s[axis]).abs();
        let dw0 = 2.5 * MU[p] * jn / (m * GRAIN_R);
        eprintln!(
            "{name} elastic: t_c = {tc:.6e} s (closed form {:.6e}, {:+.3}%), xi_max = {xi:.6e} m ({xi0:.6e}, {:+.3}%), e along x {e_x:.6}; \
             the spinner's spin fell by {dw:.3} rad/s (5/2 mu J_n / (m R) = {dw0:.3}, {:+.3}%)",
            tc0[p],
            100.0 * (tc / tc0[p] - 1.0),
            100.0 * (xi / xi0 - 1.0),
            100.0 * (dw / dw0 - 1.0)
        );
        assert!((tc / tc0[p] - 1.0).abs() < 0.01, "{name}: contact time");
        assert!((xi / xi0 - 1.0).abs() < 0.01, "{name}: largest overlap");
        assert!((dw / dw0 - 1.0).abs() < 0.01, "{name}: sliding friction is not this pair's mu");
        // damped replica 2 + p
        let q = 2 + p;
        assert_eq!(series[q].last().unwrap().get(field::CONTACTS), 0.0, "{name}: damped contact still on");
        let e = -rel(&st[q]) / rel(&x0[q]);
        let beta = GAMMA[p] * r_eff[p].powf(0.2) * (m_eff[p] / KN[p]).powf(0.6) * V.powf(0.2);
        let e0 = 1.0 - 1.1534 * beta + 0.80 * beta * beta;
        eprintln!("{name} damped: e = {e:.6}, small-beta expansion {e0:.6} (beta = {beta:.4}), off by {:+.2e}", e - e0);
        assert!((e - e0).abs() < 3e-4, "{name}: restitution is not that of this pair's gamma_n");
    }
}
