//! Curved walls against closed forms (PHYSICS.md §1, walls; issue 28 item 3): the inside of a
//! cylinder with R_eff from R_c = -2 R_w, a grain that lands on the cone and rolls down it, and
//! a grain off the funnel's axis rolling to it.

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::scenario::stability::{hertz_contact_time, hertz_max_overlap};
use vibrodem::sim::Simulation;

const G: f64 = 9.81;
const PAPER_DT: f64 = 2.7e-6;
/// The cone of tests/hard_cases.rs: half angle 67.11 deg, a slope of 22.89 deg.
const HALF_ANGLE_DEG: f64 = 67.11;

fn slope() -> f64 {
    (90.0 - HALF_ANGLE_DEG).to_radians()
}

/// The scene of tests/hard_cases.rs's `funnel_or_cone` (there private): a cone with its apex at
/// the origin inside a 15 mm cylinder, paper coefficients, at rest.
fn cone_in_cylinder(apex_up: bool, grains: &str) -> String {
    let mut t = run_header(PAPER_DT, 1, [0.0, 0.0, -G], [-0.016, -0.016, -0.008], [0.016, 0.016, 0.03]);
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &material("wall", 6e7, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += "[pairs.\"grain:wall\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = 2.9e7\ngamma_t = 2.3e5\nmu = 0.5\n";
    t += &format!(
        "[[walls]]\nkind = \"cone\"\npoint_m = [0.0, 0.0, 0.0]\nhalf_angle_deg = {HALF_ANGLE_DEG}\napex_up = {apex_up}\nmaterial = \"wall\"\n\
         [[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = 0.015\nmaterial = \"wall\"\n"
    );
    t + grains
}

#[test]
fn a_grain_striking_the_inside_of_a_cylinder_has_the_hertz_contact_of_r_c_minus_2_r_w() {
    // Elastic, frictionless, no gravity: a grain moving radially at v = 0.2 m/s strikes the
    // inside of a cylinder of R_w = 10 mm, starting just in touch. PHYSICS.md: R_eff =
    // R R_c / (R_c + R) with R_c = -2 R_w, 2.222 mm here, 11% above the flat wall's R; the
    // contact time and the largest overlap scale as R_eff^(-1/5): the flat R_eff would make
    // both 2.1% longer and deeper, a convex R_c = +2 R_w 1.9% shorter. Both within 0.5% of the
    // closed forms (the sphere-wall impacts of tests/impacts.rs agree to 0.05%; the time is
    // counted in steps of dt, 1/2100 of t_c here). The overlap is read from the grain's own
    // path (a tracer: x as hi + lo, 1e-9 m resolution on 3e-5 m), not from the force law.
    let (r_w, v, dt) = (0.01, 0.2, 2e-7);
    let mut t = run_header(dt, 1, [0.0; 3], [-0.012; 3], [0.012; 3]);
    t += "impact_speed_m_s = 1.0\nmax_overlap_ratio = 0.3\n";
    t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    t +=
        &format!("[[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = {r_w}\nmaterial = \"grain\"\n");
    t += &particle([r_w - GRAIN_R, 0.0, 0.0], [v, 0.0, 0.0], [0.0; 3]);
    let mut s = scene(&t);
    s.tracers = vec![0];
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let r_c = -2.0 * r_w;
    let r_eff = GRAIN_R * r_c / (r_c + GRAIN_R);
    let tc0 = hertz_contact_time(GRAIN_MASS, K_N, r_eff, v);
    let xi0 = hertz_max_overlap(GRAIN_MASS, K_N, r_eff, v);
    let tc_flat = hertz_contact_time(GRAIN_MASS, K_N, GRAIN_R, v);
    let series = sim.advance((1.3 * tc0 / dt) as u64, 1).unwrap().remove(0);
    let st = sim.read_state().unwrap().remove(0);
    let tx = field::tracer(1, 0, 0);
    let tc = series.iter().filter(|x| x.get(field::WALL_CONTACTS) > 0.0).count() as f64 * dt;
    let x_max = series.iter().map(|x| x.get(tx) + x.get(tx + 1)).fold(f64::MIN, f64::max);
    let xi = x_max + GRAIN_R - r_w;
    eprintln!(
        "cylinder R_w = {r_w} m: t_c = {tc:.6e} s (closed form with R_c = -2 R_w {tc0:.6e}, {:+.3}%; flat R_eff {tc_flat:.6e}, {:+.3}%), \
         xi_max = {xi:.6e} m ({xi0:.6e}, {:+.3}%), leaves at {:.6} m/s",
        100.0 * (tc / tc0 - 1.0),
        100.0 * (tc / tc_flat - 1.0),
        100.0 * (xi / xi0 - 1.0),
        st[0].v_m_s[0]
    );
    assert_eq!(series.last().unwrap().get(field::WALL_CONTACTS), 0.0, "still in contact");
    assert!((st[0].v_m_s[0] / -v - 1.0).abs() < 1e-3, "elastic: leaves at the speed it came");
    assert!((tc / tc0 - 1.0).abs() < 0.005, "contact time is not Hertz's with R_c = -2 R_w");
    assert!((xi / xi0 - 1.0).abs() < 0.005, "largest overlap is not Hertz's with R_c = -2 R_w");
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// The grain's speed along the cone's surface line (outwards positive), its speed along the
/// surface normal, and the slip speed of its contact point, for a cone with apex at the origin
/// (`o` = 1 apex up, -1 apex down).
fn on_cone(g: &vibrodem::sim::GrainState, o: f64) -> (f64, f64, f64) {
    let (sb, cb) = slope().sin_cos();
    let rho = g.x_m[0].hypot(g.x_m[1]);
    let rh = [g.x_m[0] / rho, g.x_m[1] / rho];
    let vr = g.v_m_s[0] * rh[0] + g.v_m_s[1] * rh[1];
    let n = [o * sb * rh[0], o * sb * rh[1], cb];
    let wr = cross(g.w_rad_s, n.map(|x| -GRAIN_R * x));
    let slip = (0..3).map(|i| (g.v_m_s[i] + wr[i]).powi(2)).sum::<f64>().sqrt();
    (vr * cb - o * g.v_m_s[2] * sb, o * vr * sb + g.v_m_s[2] * cb, slip)
}

#[test]
fn the_single_grain_lands_on_the_cone_and_rolls_down_at_five_sevenths_g_sin_beta() {
    // The single grain of tests/hard_cases.rs (at x = 4 mm, y = 1 mm above the apex-up cone,
    // friction 0.5, rotation), dropped from 2 mm instead of 6 mm: from 6 mm it lands after 34 ms
    // and its first bounce carries it almost to the cylinder. Its centre touches the cone at
    // z = (R - rho sin b) / cos b = 0.43 mm: it falls 1.57 mm in sqrt(2 h / g) = 17.9 ms (first
    // contact within 1% of that), bounces, slides, and from about 45 ms rolls. From 45 to
    // 75 ms (in contact at every sample, its contact point slipping at under 1% of its speed)
    // its speed along the surface line grows at 5/7 g sin b (2.7255 m/s^2), to 1%: the
    // tangential spring rings (the acceleration between reads 4 ms apart swings by 5%, with
    // a period of ~8 ms), so the least-squares slope of the speed read every 500 steps over
    // the 30 ms window is taken (the ringing's share of it, 1.8e-4 m/s over 30 ms, is under
    // 0.5%). A grain that slid without rolling would accelerate at g (sin b - mu cos b) < 0, one
    // with I = 1/2 m R^2 at 2/3 g sin b (7% less).
    let b = slope();
    let x0 = [0.004, 0.001, 0.002];
    let mut s = scene(&cone_in_cylinder(true, &particle(x0, [0.0; 3], [0.0; 3])));
    s.tracers = vec![0];
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let rho0 = x0[0].hypot(x0[1]);
    let z_touch = (GRAIN_R - rho0 * b.sin()) / b.cos();
    let t_fall = (2.0 * (x0[2] - z_touch) / G).sqrt();
    let landing = sim.advance(8000, 10).unwrap().remove(0);
    let t_land = landing.iter().find(|x| x.get(field::WALL_CONTACTS) > 0.0).expect("never lands").t_s;
    eprintln!(
        "falls {:.3} mm onto the cone: first contact at {t_land:.5} s (free fall to z = {z_touch:.3e} m: {t_fall:.5} s, {:+.3}%)",
        1e3 * (x0[2] - z_touch),
        100.0 * (t_land / t_fall - 1.0)
    );
    assert!((t_land / t_fall - 1.0).abs() < 0.01, "the grain does not land where the cone is");
    let (t1, t2) = (0.045, 0.075);
    let chunk = 500u64;
    let first = (t1 / PAPER_DT) as u64;
    sim.advance(first - 8000, first - 8000).unwrap();
    let start = sim.read_state().unwrap()[0][0];
    let t_start = first as f64 * PAPER_DT;
    let (v_start, _, _) = on_cone(&start, 1.0);
    let (mut worst_slip, mut worst_normal, mut off) = (0.0f64, 0.0f64, 0usize);
    let n_chunks = ((t2 - t1) / PAPER_DT) as u64 / chunk;
    let mut end = start;
    let mut tv = vec![(t_start, v_start)];
    for c in 1..=n_chunks {
        let ser = sim.advance(chunk, 10).unwrap().remove(0);
        off += ser.iter().filter(|x| x.get(field::WALL_CONTACTS) != 1.0).count();
        end = sim.read_state().unwrap()[0][0];
        let (v, vn, slip) = on_cone(&end, 1.0);
        worst_slip = worst_slip.max(slip / v);
        worst_normal = worst_normal.max(vn.abs() / v);
        tv.push((t_start + (c * chunk) as f64 * PAPER_DT, v));
    }
    let (t_end, v_end) = tv[tv.len() - 1];
    // least-squares slope of v(t) over the reads (every 500 steps)
    let n = tv.len() as f64;
    let (tm, vm) = (tv.iter().map(|p| p.0).sum::<f64>() / n, tv.iter().map(|p| p.1).sum::<f64>() / n);
    let a =
        tv.iter().map(|p| (p.0 - tm) * (p.1 - vm)).sum::<f64>() / tv.iter().map(|p| (p.0 - tm).powi(2)).sum::<f64>();
    let a0 = 5.0 / 7.0 * G * b.sin();
    eprintln!(
        "rolls from rho = {:.2} mm at {v_start:.5} m/s to rho = {:.2} mm at {v_end:.5} m/s in {:.4} s: {a:.5} m/s^2 along the surface \
         (5/7 g sin b = {a0:.5}, {:+.3}%); slip at most {:.2e} of the speed, normal speed at most {:.2e}; {off} samples off the cone alone",
        1e3 * start.x_m[0].hypot(start.x_m[1]),
        1e3 * end.x_m[0].hypot(end.x_m[1]),
        t_end - t_start,
        100.0 * (a / a0 - 1.0),
        worst_slip,
        worst_normal
    );
    assert_eq!(off, 0, "not in contact with the cone alone throughout the window");
    assert!(worst_slip < 0.01, "not rolling");
    assert!((a / a0 - 1.0).abs() < 0.01, "rolling acceleration is not 5/7 g sin b");
}

#[test]
fn a_grain_a_third_of_a_radius_off_the_funnel_axis_rolls_to_it_in_the_closed_form_time() {
    // The funnel (cone apex down) of tests/hard_cases.rs, whose apex grain sits on the axis,
    // where the cone's normal degenerates to the floor's (rho_hat = 0). Here the grain starts at
    // rest, touching the cone, 0.3 R off the axis: its contact is on the near side only (the far
    // side is 0.47 mm away), with a normal tilted by b towards the axis. It rolls down the
    // surface line at 5/7 g sin b and crosses the axis after sqrt(2 (x0 / cos b) /
    // (5/7 g sin b)) = 21.9 ms, to 1% (the tangential spring's ringing, 5% of the acceleration
    // with a period of ~8 ms, averages over the run to under 0.5%; the settling into the
    // static overlap of 1 um takes < 0.1 ms). It then climbs the other side: being damped, it
    // cannot climb further off the axis than it started; it stays within x0 for 35 ms. The
    // crossing is read from a tracer every 10 steps (27 us, 0.12% of the time).
    let (sb, cb) = slope().sin_cos();
    let x0 = 0.3 * GRAIN_R;
    let mut s = scene(&cone_in_cylinder(false, &particle([x0, 0.0, (GRAIN_R + x0 * sb) / cb], [0.0; 3], [0.0; 3])));
    s.tracers = vec![0];
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let ser = sim.advance((0.035 / PAPER_DT) as u64, 10).unwrap().remove(0);
    let tx = field::tracer(2, 0, 0);
    let x = |smp: &vibrodem::observe::Sample| smp.get(tx) + smp.get(tx + 1);
    let k = ser.iter().position(|smp| x(smp) < 0.0).expect("never reaches the axis");
    let t_cross = ser[k].t_s;
    let t0 = (2.0 * (x0 / cb) / (5.0 / 7.0 * G * sb)).sqrt();
    let lost = ser[..k].iter().filter(|smp| smp.get(field::WALL_CONTACTS) != 1.0).count();
    let far = ser[k..].iter().map(|smp| x(smp).abs()).fold(0.0, f64::max);
    let g = sim.read_state().unwrap()[0][0];
    eprintln!(
        "off-axis funnel grain: crosses the axis at {t_cross:.5} s (closed form {t0:.5} s, {:+.3}%), {lost} samples out of contact \
         before it; then at most {far:.3e} m from the axis (started {x0:.1e}); at {:?} m after 35 ms",
        100.0 * (t_cross / t0 - 1.0),
        g.x_m
    );
    assert_eq!(lost, 0, "the grain left the cone before reaching the axis");
    assert!((t_cross / t0 - 1.0).abs() < 0.01, "the time to reach the axis is not that of rolling at 5/7 g sin b");
    assert!(far < x0, "the grain climbs further off the axis than it started");
}
