//! The checks of `vibrodem selftest`, each a function that measures and writes rows (see
//! super::Rows). Tolerances are stated where they are set, with their reason.

use anyhow::{bail, Context, Result};

use super::scenes::*;
use super::{probe, Check, Mode, Rows};
use crate::gpu::Gpu;
use crate::observe::{field, Sample};
use crate::reference::Reference;
use crate::scenario::stability::{self, hertz_contact_time, hertz_max_overlap};
use crate::scenario::Scene;
use crate::sim::{fixed, GrainState, Simulation};
use crate::state::State;

const G: f64 = 9.81;
const PAPER_DT: f64 = 2.7e-6;

pub const CHECKS: &[Check] = &[
    Check {
        name: "numerics",
        about: "this adapter's sqrt, sin/cos and NaN tests on the kernels' guarded numerics",
        run: numerics,
    },
    Check {
        name: "grazing",
        about: "a pair at exactly and just inside contact: no NaN, no force at zero overlap",
        run: grazing_pair,
    },
    Check { name: "non-finite", about: "a NaN velocity stops the run, told from its bits", run: non_finite_stop },
    Check {
        name: "hertz",
        about: "elastic Hertz impacts: contact time and largest overlap (closed form)",
        run: hertz_impacts,
    },
    Check { name: "restitution", about: "damped restitution at three gamma_n against the f64 twin", run: restitution },
    Check { name: "rolling", about: "a sliding grain rolls at 5/7 v0 after 2 v0 / (7 mu g)", run: rolling },
    Check {
        name: "two-bodies",
        about: "a grain hitting the lid and the vane bounces as two bodies (closed forms)",
        run: two_bodies,
    },
    Check { name: "vane", about: "vane spin-up T t / I; members where the exact angle puts them", run: vane },
    Check { name: "floor-counter", about: "the floor counter counts an elastic grain's bounces", run: floor_counter },
    Check { name: "cluster", about: "a rattling frictional cluster against the f64 twin", run: cluster },
    Check {
        name: "energy",
        about: "a driven cluster's energy channels and floor hits against the f64 twin",
        run: energy,
    },
    Check {
        name: "hard-cases",
        about: "overdamped, elastic, 0.99 dt_max, take-off and lid drop stay stable",
        run: hard_cases,
    },
    Check {
        name: "determinism",
        about: "the same scene twice, and a replica alone and in a batch: the same bits",
        run: determinism,
    },
];

fn sim_of<'g>(gpu: &'g Gpu, s: &Scene) -> Result<Simulation<'g>> {
    Simulation::new(gpu, std::slice::from_ref(s))
}

// ------------------------------------------------------------------------------- hazards

fn numerics(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    probe::trigonometry(gpu, rows)?;
    probe::grazing(gpu, rows)?;
    probe::non_finite(gpu, rows)
}

/// Two grains whose separation the kernel computes exactly (both at multiples of the position
/// unit, so the fractional parts are 0 and d = f32(units) * unit), at three distances: exactly
/// rsum in f32 (not touching: dot(d, d) = rsum^2), 1-3 ulps inside (touching, a tiny overlap),
/// and a diagonal where dot(d, d) rounds just under rsum^2 while sqrt of it rounds to rsum: the
/// pair is touching with an overlap of exactly 0. The forces must be finite; at zero overlap,
/// zero.
fn grazing_pair(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let (lo, hi) = ([-0.01; 3], [0.01; 3]);
    let unit = fixed::position_unit(lo, hi);
    let r = GRAIN_R as f32;
    let rsum = r + r;
    let rs2 = rsum * rsum;
    let on_units =
        |x: f32| (x as f64 / unit).fract() == 0.0 && ((x as f64 / unit) as i32) as f32 as f64 * unit == x as f64;
    // the diagonal: d = (a, b, 0) with a, b on the unit grid, every order of the f32 dot product
    // (with or without a fused multiply-add) giving the same dd < rs2 whose sqrt is rsum
    let mut diag = None;
    let step = (unit as f32) * 4.0;
    let a0 = rsum * 0.6;
    'search: for i in 0..20000 {
        let a = ((a0 / step).round() + i as f32) * step;
        let bb = ((rs2 - a * a).max(0.0)).sqrt();
        for dj in -3..=3 {
            let b = ((bb / step).round() + dj as f32) * step;
            let dds = [a * a + b * b, a.mul_add(a, b * b), b.mul_add(b, a * a)];
            if dds.iter().all(|&dd| dd == dds[0] && dd < rs2 && dd.sqrt() == rsum) && on_units(a) && on_units(b) {
                diag = Some((a, b));
                break 'search;
            }
        }
    }
    let Some((da, db)) = diag else { bail!("no grazing diagonal found on the unit grid") };
    let inside = [1u32, 2, 3].map(|k| f32::from_bits(rsum.to_bits() - k));
    let mut cases: Vec<(String, [f32; 3])> = vec![("exactly rsum".into(), [rsum, 0.0, 0.0])];
    cases.extend(inside.iter().enumerate().map(|(k, &x)| (format!("{} ulp inside", k + 1), [x, 0.0, 0.0])));
    cases.push(("diagonal, sqrt(dd) = rsum".into(), [da, db, 0.0]));
    let scenes: Vec<Scene> = cases
        .iter()
        .map(|(_, d)| {
            let mut t = run_header(1e-7, 1, [0.0; 3], lo, hi);
            t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
            t += &particle([0.0; 3], [0.0; 3], [0.0; 3]);
            t += &particle(d.map(|x| x as f64), [0.0; 3], [0.0; 3]);
            scene(&t)
        })
        .collect::<Result<_>>()?;
    if !cases.iter().all(|(_, d)| d.iter().all(|&x| on_units(x))) {
        bail!("a separation is not on the position grid");
    }
    let mut sim = Simulation::new(gpu, &scenes)?;
    let primed = sim.read_state()?;
    let after = sim.advance(10, 10)?;
    let st = sim.read_state()?;
    for (k, (name, _)) in cases.iter().enumerate() {
        let f: Vec<f64> = primed[k].iter().chain(&st[k]).flat_map(|g| g.f_n.into_iter().chain(g.v_m_s)).collect();
        let finite = f.iter().all(|x| x.is_finite());
        let fmax = primed[k].iter().map(|g| g.f_n.iter().map(|c| c.abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
        let contacts = after[k].last().map(|s| s.get(field::CONTACTS)).unwrap_or(-1.0);
        rows.holds(
            "grazing",
            &format!("{name}: forces and velocities finite"),
            finite,
            format!("{fmax:.3e} N"),
            "finite",
        );
        match k {
            0 => rows.holds(
                "grazing",
                "exactly rsum: not in contact, no force",
                contacts == 0.0 && fmax == 0.0,
                format!("{contacts} contacts, {fmax:.1e} N"),
                "0 contacts, 0 N",
            ),
            4 => rows.holds(
                "grazing",
                "diagonal: in contact at zero overlap, no force",
                contacts == 1.0 && fmax == 0.0,
                format!("{contacts} contacts, {fmax:.1e} N"),
                "1 contact, 0 N",
            ),
            _ => {
                // at most 3 ulps of overlap: F <= k_n sqrt(R_eff) xi^1.5
                let xi = rsum as f64 - inside[2] as f64;
                let bound = K_N * (GRAIN_R / 2.0).sqrt() * xi.powf(1.5) * 1.01;
                rows.holds(
                    "grazing",
                    &format!("{name}: in contact, |F| within the Hertz force of 3 ulps"),
                    contacts == 1.0 && fmax <= bound,
                    format!("{contacts} contacts, {fmax:.3e} N"),
                    &format!("1 contact, <= {bound:.3e} N"),
                );
            }
        }
    }
    Ok(())
}

/// A grain given a NaN velocity in its state: the first step makes its position NaN, and the run
/// must stop with the non-finite diagnostic (FLAG_NONFINITE, set from the bits), not run on.
fn non_finite_stop(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let mut t = run_header(1e-6, 1, [0.0, 0.0, -G], [-0.01; 3], [0.01; 3]);
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &particle([0.0; 3], [0.0; 3], [0.0; 3]);
    t += &particle([0.0, 0.0, 0.005], [0.0; 3], [0.0; 3]);
    let s = scene(&t)?;
    let sim = sim_of(gpu, &s)?;
    let mut st = sim.snapshot(&s, 0, "selftest")?;
    st.grains[1].v_m_s[2] = f64::NAN;
    let mut s2 = s.clone();
    st.apply(&mut s2, "<selftest>")?;
    let mut sim = Simulation::with_states(gpu, std::slice::from_ref(&s2), &[&st])?;
    let msg = match sim.advance(100, 100) {
        Ok(_) => String::from("the run went on"),
        Err(e) => format!("{e:#}"),
    };
    let ok = msg.contains("non-finite") && msg.contains("step 1");
    rows.holds(
        "non-finite",
        "a NaN velocity stops the run at its first step, as non-finite",
        ok,
        msg,
        "stopped: non-finite, step 1",
    );
    Ok(())
}

// ------------------------------------------------------------------------------- contacts

const IMPACT_DT: f64 = 1e-7;

/// Contact duration (s) and largest overlap (m) from per-step samples.
fn contact_stats(samples: &[Sample], count_field: usize) -> (f64, f64) {
    let steps = samples.iter().filter(|s| s.get(count_field) > 0.0).count();
    let xi = samples.iter().map(|s| s.get(field::MAX_OVERLAP)).fold(0.0, f64::max);
    (steps as f64 * IMPACT_DT, xi)
}

/// Head-on elastic impacts, grain-grain and grain-wall, at 0.05, 0.5 and 5 m/s, starting just
/// in touch; no damping, no friction, no gravity. Closed forms of F = k_n sqrt(R_eff) xi^1.5
/// (PHYSICS.md §1): contact time and largest overlap within 1% (the time is counted in steps of
/// 1e-7 s, 0.1-1% of it), restitution 1 within 0.1%.
fn hertz_impacts(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let speeds = [0.05, 0.5, 5.0];
    let mut scenes = Vec::new();
    for &v in &speeds {
        let mut t = run_header(IMPACT_DT, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
        t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
        t += &particle([-GRAIN_R, 0.0, 0.0], [v / 2.0, 0.0, 0.0], [0.0; 3]);
        t += &particle([GRAIN_R, 0.0, 0.0], [-v / 2.0, 0.0, 0.0], [0.0; 3]);
        scenes.push(scene_with(&t, &["run.impact_speed_m_s=5.0", "run.max_overlap_ratio=0.3"])?);
    }
    for &v in &speeds {
        let mut t = run_header(IMPACT_DT, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
        t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
        t += &wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "grain");
        t += &particle([0.0, 0.0, GRAIN_R], [0.0, 0.0, -v], [0.0; 3]);
        scenes.push(scene_with(&t, &["run.impact_speed_m_s=5.0", "run.max_overlap_ratio=0.3"])?);
    }
    // grain-grain and grain-wall scenes differ in shape: a batch each
    let t_max = hertz_contact_time(GRAIN_MASS, K_N, GRAIN_R, speeds[0]);
    let (mut series, mut st) = (Vec::new(), Vec::new());
    for batch in scenes.chunks(speeds.len()) {
        let mut sim = Simulation::new(gpu, batch)?;
        series.extend(sim.advance((1.3 * t_max / IMPACT_DT) as u64, 1)?);
        st.extend(sim.read_state()?);
    }
    for (k, &v) in speeds.iter().enumerate() {
        let (tc, xi) = contact_stats(&series[k], field::CONTACTS);
        let (m, r) = (GRAIN_MASS / 2.0, GRAIN_R / 2.0);
        rows.within(
            "hertz",
            &format!("grain-grain {v} m/s: contact time (s)"),
            tc,
            hertz_contact_time(m, K_N, r, v),
            0.01,
        );
        rows.within(
            "hertz",
            &format!("grain-grain {v} m/s: largest overlap (m)"),
            xi,
            hertz_max_overlap(m, K_N, r, v),
            0.01,
        );
        let e = (st[k][1].v_m_s[0] - st[k][0].v_m_s[0]) / v;
        rows.within("hertz", &format!("grain-grain {v} m/s: restitution"), e, 1.0, 1e-3);
        // sphere-wall: R_eff = R, m_eff = m; the wall overlap from the elastic energy's peak
        let w = k + speeds.len();
        let (tc, _) = contact_stats(&series[w], field::WALL_CONTACTS);
        let u_max = series[w].iter().map(|s| s.get(field::U_ELASTIC)).fold(0.0, f64::max);
        let xi = (u_max / (0.4 * K_N * GRAIN_R.sqrt())).powf(0.4);
        rows.within(
            "hertz",
            &format!("grain-wall {v} m/s: contact time (s)"),
            tc,
            hertz_contact_time(GRAIN_MASS, K_N, GRAIN_R, v),
            0.01,
        );
        rows.within(
            "hertz",
            &format!("grain-wall {v} m/s: largest overlap (m)"),
            xi,
            hertz_max_overlap(GRAIN_MASS, K_N, GRAIN_R, v),
            0.01,
        );
        rows.within("hertz", &format!("grain-wall {v} m/s: restitution"), st[w][0].v_m_s[2] / v, 1.0, 1e-3);
    }
    Ok(())
}

/// Grain-wall impacts at three speeds for each gamma_n, one replica each, for 1e5 steps (10 ms:
/// every contact ends, the overdamped ones of 2.9e8 too, which creep out over 6.5-9 ms): 1 - e
/// within 1e-3 of itself of the f64 twin's (so a 1% error in gamma_n shows); e falls with speed;
/// the weakest damping agrees with the small-beta expansion (Schwager & Poeschel 1998) to 2e-4.
/// Quick: 2.9e5, 2.9e6, 2.9e7; full adds the overdamped 2.9e8 (e within 1% of the twin's).
fn restitution(gpu: &Gpu, mode: Mode, rows: &mut Rows) -> Result<()> {
    let mut gammas = vec![2.9e5, 2.9e6, 2.9e7];
    if mode == Mode::Full {
        gammas.push(2.9e8);
    }
    let speeds = [0.05, 0.2, 1.0];
    let mut scenes = Vec::new();
    for &g in &gammas {
        for &v in &speeds {
            let mut t = run_header(IMPACT_DT, 1, [0.0; 3], [-0.01; 3], [0.01, 0.01, 0.02]);
            t += &material("grain", K_N, 0.0, g, 0.0, 0.0);
            t += &wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "grain");
            t += &particle([0.0, 0.0, GRAIN_R], [0.0, 0.0, -v], [0.0; 3]);
            scenes.push(scene_with(&t, &["run.impact_speed_m_s=1.0", "run.max_overlap_ratio=0.3"])?);
        }
    }
    let steps = if mode == Mode::Full { 100_000 } else { 20_000 };
    let mut sim = Simulation::new(gpu, &scenes)?;
    let end = sim.advance(steps, steps)?;
    let st = sim.read_state()?;
    let mut e_gpu = Vec::new();
    for (k, s) in scenes.iter().enumerate() {
        let (g, v) = (gammas[k / 3], speeds[k % 3]);
        let out = end[k][0].get(field::WALL_CONTACTS) == 0.0 && st[k][0].x_m[2] > GRAIN_R;
        rows.holds(
            "restitution",
            &format!("gamma_n {g:.1e}, v {v}: the contact has ended"),
            out,
            format!("z = {:.4e} m", st[k][0].x_m[2]),
            "no wall contact, z > R",
        );
        let mut r = Reference::new(s);
        r.run(steps);
        let (e, e_ref) = (st[k][0].v_m_s[2] / v, r.v[0].z / v);
        rows.below(
            "restitution",
            &format!("gamma_n {g:.1e}, v {v}: (1 - e) against the twin's, relative (e = {e:.6})"),
            ((1.0 - e) - (1.0 - e_ref)) / (1.0 - e_ref),
            1e-3,
        );
        if g == 2.9e8 {
            rows.within(
                "restitution",
                &format!("gamma_n {g:.1e}, v {v}: overdamped e against the twin's"),
                e,
                e_ref,
                0.01,
            );
        }
        e_gpu.push(e);
    }
    for (gi, g) in gammas.iter().enumerate() {
        let e = &e_gpu[3 * gi..3 * gi + 3];
        rows.holds(
            "restitution",
            &format!("gamma_n {g:.1e}: e falls with speed"),
            e[0] > e[1] && e[1] > e[2],
            format!("{:.6} > {:.6} > {:.6}", e[0], e[1], e[2]),
            "decreasing",
        );
    }
    for (k, &v) in speeds.iter().enumerate() {
        let beta = gammas[0] * GRAIN_R.powf(0.2) * (GRAIN_MASS / K_N).powf(0.6) * v.powf(0.2);
        let e_th = 1.0 - 1.1534 * beta + 0.80 * beta * beta;
        rows.below(
            "restitution",
            &format!("gamma_n {:.1e}, v {v}: e - small-beta expansion", gammas[0]),
            e_gpu[k] - e_th,
            2e-4,
        );
    }
    Ok(())
}

/// A grain launched sliding (w = 0) on a floor at its equilibrium overlap: Coulomb sliding
/// decelerates it at mu g and spins it up until v = R w, at t = 2 v0 / (7 mu g) with v = 5/7 v0
/// (a solid sphere). Both within 1% (the slip's zero is fitted from samples every 1e-5 s).
fn rolling(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let (v0, mu, dt) = (0.1, 0.5, 1e-6);
    let xi_eq = (GRAIN_MASS * G / (K_N * GRAIN_R.sqrt())).powf(2.0 / 3.0);
    let mut t = run_header(dt, 1, [0.0, 0.0, -G], [-0.05, -0.01, -0.01], [0.05, 0.01, 0.01]);
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, mu);
    t += &wall([0.0; 3], [0.0, 0.0, 1.0], "grain");
    t += &particle([0.0, 0.0, GRAIN_R - xi_eq], [v0, 0.0, 0.0], [0.0; 3]);
    let s = scene(&t)?;
    let mut sim = sim_of(gpu, &s)?;
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let series = sim.advance((2.0 * t_roll / dt) as u64, 10)?;
    let inertia = 0.4 * GRAIN_MASS * GRAIN_R * GRAIN_R;
    let pts: Vec<(f64, f64, f64)> = series[0]
        .iter()
        .map(|smp| {
            let vx = smp.get(field::PX) / GRAIN_MASS;
            let wy = smp.get(field::SPIN_X + 1) / inertia;
            (smp.t_s, vx - GRAIN_R * wy, vx)
        })
        .collect();
    let fit: Vec<&(f64, f64, f64)> = pts.iter().filter(|p| p.1 > 0.1 * v0 && p.1 < 0.9 * v0).collect();
    let n = fit.len() as f64;
    let (st, ss) = (fit.iter().map(|p| p.0).sum::<f64>() / n, fit.iter().map(|p| p.1).sum::<f64>() / n);
    let slope =
        fit.iter().map(|p| (p.0 - st) * (p.1 - ss)).sum::<f64>() / fit.iter().map(|p| (p.0 - st).powi(2)).sum::<f64>();
    let late: Vec<f64> = pts.iter().filter(|p| p.0 > 1.3 * t_roll).map(|p| p.2).collect();
    rows.within("rolling", "time to roll (s)", st - ss / slope, t_roll, 0.01);
    rows.within("rolling", "rolling speed (m/s)", late.iter().sum::<f64>() / late.len() as f64, 5.0 / 7.0 * v0, 0.01);
    Ok(())
}

fn two_body_scene(body: &str, grain_x: [f64; 3], grain_v: [f64; 3]) -> Result<Scene> {
    let mut t = run_header(PAPER_DT, 1, [0.0; 3], [-0.03, -0.03, -0.03], [0.03, 0.03, 0.03]);
    t += "sample_every = 1\nimpact_speed_m_s = 1.0\nmax_overlap_ratio = 0.3\n";
    t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    t += body;
    t += &particle(grain_x, grain_v, [0.0; 3]);
    scene(&t)
}

/// Elastic, frictionless, no gravity. A grain moving up at v hits one sphere of a free lid (mass
/// M, free along z): after the impact the lid moves at 2 m v / (m + M), the grain at
/// (m - M) v / (m + M). A grain moving along y hits the outer sphere of a vane (inertia I) at
/// lever arm rho: the vane's mass there is I / rho^2. Speeds within 1%; the contact lasts the
/// Hertz time of m_eff within 3% (it is counted in steps of 2.7e-6 s, ~1.5% of it).
fn two_bodies(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let (m, v) = (GRAIN_MASS, 0.5);
    let (big_m, r_lid) = (0.02, 1e-3);
    let lid = format!(
        "[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = {r_lid:e}\n\
         disc_radius_m = 0.015\nmass_kg = {big_m:e}\ndof = \"z\"\nmaterial = \"grain\"\n"
    );
    let gap = 1e-5;
    let s = two_body_scene(&lid, [0.0, 0.0, -(GRAIN_R + r_lid + gap)], [0.0, 0.0, v])?;
    if !s.bodies[0].members.iter().any(|(p, _)| p[0] == 0.0 && p[1] == 0.0) {
        bail!("the lid has no sphere on the axis");
    }
    let (m_eff, r_eff) = (m * big_m / (m + big_m), GRAIN_R * r_lid / (GRAIN_R + r_lid));
    let tc = hertz_contact_time(m_eff, K_N, r_eff, v);
    let mut sim = sim_of(gpu, &s)?;
    let ser = sim.advance(((gap / v + 1.5 * tc) / PAPER_DT) as u64, 1)?.remove(0);
    let lid_v = ser.last().context("no samples")?.get(field::body(0, 0, 1));
    let grain_v = sim.read_state()?[0][0].v_m_s[2];
    let touching = ser.iter().filter(|x| x.get(field::MAX_OVERLAP) > 0.0).count() as f64 * PAPER_DT;
    rows.within("two-bodies", "lid's speed after the impact (m/s)", lid_v, 2.0 * m * v / (m + big_m), 0.01);
    rows.within(
        "two-bodies",
        "grain's speed after hitting the lid (m/s)",
        grain_v,
        (m - big_m) * v / (m + big_m),
        0.01,
    );
    rows.within("two-bodies", "grain-lid contact time (s)", touching, tc, 0.03);

    let (inertia, r_v) = (3.53e-7, 2.25e-3);
    let vane = format!(
        "[[bodies]]\nname = \"vane\"\nkind = \"vane\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = {r_v:e}\nrows = 2\ncolumns = 6\n\
         mass_kg = 0.01\ndof = \"rot_z\"\ninertia_kg_m2 = {inertia:e}\ntorque_n_m = 0.0\nmaterial = \"grain\"\n"
    );
    let probe = two_body_scene(&vane, [0.0, 0.02, 0.0], [0.0; 3])?;
    let (outer, _) =
        probe.bodies[0].members.iter().cloned().fold(([0.0; 3], 0.0), |a, b| if b.0[0] > a.0[0] { b } else { a });
    let rho = outer[0];
    let s = two_body_scene(&vane, [rho, -(GRAIN_R + r_v + gap), outer[2]], [0.0, v, 0.0])?;
    let m_star = inertia / (rho * rho);
    let (m_eff, r_eff) = (m * m_star / (m + m_star), GRAIN_R * r_v / (GRAIN_R + r_v));
    let tc = hertz_contact_time(m_eff, K_N, r_eff, v);
    let mut sim = sim_of(gpu, &s)?;
    let ser = sim.advance(((gap / v + 1.5 * tc) / PAPER_DT) as u64, 1)?.remove(0);
    let omega = ser.last().context("no samples")?.get(field::body(0, 0, 2));
    let grain_v = sim.read_state()?[0][0].v_m_s[1];
    let touching = ser.iter().filter(|x| x.get(field::MAX_OVERLAP) > 0.0).count() as f64 * PAPER_DT;
    rows.within("two-bodies", "vane's spin after the impact (rad/s)", omega, 2.0 * m * v / ((m + m_star) * rho), 0.01);
    rows.within(
        "two-bodies",
        "grain's speed after hitting the vane (m/s)",
        grain_v,
        (m - m_star) * v / (m + m_star),
        0.01,
    );
    rows.within("two-bodies", "grain-vane contact time (s)", touching, tc, 0.03);
    Ok(())
}

/// A vane alone (40 spheres), under a constant torque, no grains: Omega(t) = T t / I within
/// 0.1%, and at every sample each member at the position its body's exact fixed-point angle
/// gives it (computed here in f64), within 4e-9 m: a few f32 ulps of a 3 cm lever arm (an
/// error of the sine of 2^-11, as WGSL allows a driver's, would be 15 um). Quick: 2e4 steps;
/// full: 1e6 (the angle turns through many turns; the bound does not grow, since the members
/// are placed from the exact angle each step).
fn vane(gpu: &Gpu, mode: Mode, rows: &mut Rows) -> Result<()> {
    let steps: u64 = if mode == Mode::Full { 1_000_000 } else { 20_000 };
    // the torque that spins the vane up to 100 rad/s by the end (1.5 m/s at the outer members'
    // arm): the angle sweeps every quarter of the reduction (0.4 turns quick, 21 turns full)
    let inertia = 3.53e-7;
    let torque = 100.0 / (steps as f64 * 2.7e-6) * inertia;
    let mut t = run_header(2.7e-6, 1, [0.0, 0.0, -G], [-0.03, -0.03, -0.03], [0.03, 0.03, 0.03]);
    t += "sample_every = 1000\n";
    t += &material("vane", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &format!("[[bodies]]\nname = \"vane\"\nkind = \"vane\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = 0.00225\nmass_kg = 0.01\ndof = \"rot_z\"\ninertia_kg_m2 = {inertia:e}\ntorque_n_m = {torque:e}\nmaterial = \"vane\"\n");
    t += "[particles]\nlist = []\n";
    let s = scene(&t)?;
    let mut sim = sim_of(gpu, &s)?;
    let chunks = 10;
    let (mut worst_w, mut worst_x, mut arm) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..chunks {
        let series = sim.advance(steps / chunks, steps / chunks)?.remove(0);
        for smp in &series {
            let expect = torque * smp.t_s / inertia;
            worst_w = worst_w.max((smp.get(field::body(0, 0, 2)) / expect - 1.0).abs());
        }
        let st = sim.snapshot(&s, 0, "selftest")?;
        let b = &st.bodies[0];
        let angle_turns = b.angle_turns as f64 / 4_294_967_296.0 + b.angle_frac_turns;
        let (sn, cs) = (std::f64::consts::TAU * angle_turns).sin_cos();
        let grains: Vec<GrainState> = sim.read_state()?.remove(0);
        for (k, (off, _)) in s.bodies[0].members.iter().enumerate() {
            let o = off.map(|x| x as f32 as f64);
            let exact =
                [b.center_m[0] + cs * o[0] - sn * o[1], b.center_m[1] + sn * o[0] + cs * o[1], b.center_m[2] + o[2]];
            let x = grains[sim.n_grains + k].x_m;
            let d = (0..3).map(|a| (x[a] - exact[a]).powi(2)).sum::<f64>().sqrt();
            worst_x = worst_x.max(d);
            arm = arm.max((o[0] * o[0] + o[1] * o[1]).sqrt());
        }
    }
    rows.below("vane", "Omega against T t / I, largest relative error", worst_w, 1e-3);
    let t_end = steps as f64 * 2.7e-6;
    let turns = 0.5 * torque / inertia * t_end * t_end / std::f64::consts::TAU;
    rows.below("vane", &format!("members against the exact angle's positions over {steps} steps ({turns:.0} turns, arm {arm:.3} m), largest distance (m)"), worst_x, 4e-9);
    Ok(())
}

/// An elastic grain bouncing on the floor under gravity: period 2 v0 / g + t_c. Over 0.6 s the
/// counter records exactly the predicted number of impacts.
fn floor_counter(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let (v0, dt) = (0.3, 1e-5);
    let mut t = run_header(dt, 1, [0.0, 0.0, -G], [-0.01, -0.01, -0.001], [0.01, 0.01, 0.02]);
    t += "impact_speed_m_s = 0.3\n";
    t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    t += &wall([0.0; 3], [0.0, 0.0, 1.0], "grain");
    t += &particle([0.0, 0.0, GRAIN_R], [0.0, 0.0, -v0], [0.0; 3]);
    let s = scene(&t)?;
    let mut sim = sim_of(gpu, &s)?;
    let w = sim.advance(60_000, 1000)?.remove(0);
    let count: f64 = w.iter().map(|s| s.get(field::FLOOR_COLLISIONS)).sum();
    let period = 2.0 * v0 / G + hertz_contact_time(GRAIN_MASS, K_N, GRAIN_R, v0);
    // impacts at t = k period (k = 0 is the start, already touching: counted at the first step)
    let expect = (0.6 / period).floor() + 1.0;
    rows.holds(
        "floor-counter",
        "impacts counted in 0.6 s",
        count == expect,
        format!("{count}"),
        &format!("= {expect}"),
    );
    floor_counter_in_the_apparatus(gpu, rows)
}

/// The counter in the settled small apparatus shaken at 1 kHz, Gamma 20, where grains touch the conical
/// floor (wall 0), the cylinder (wall 1) and the lid: it counts the floor's new contacts only,
/// which the host counts too from the grains' positions read back after every step (a contact
/// begins where a grain's gap to the moved floor falls below its radius).
fn floor_counter_in_the_apparatus(gpu: &Gpu, rows: &mut Rows) -> Result<()> {
    let st = settled(gpu)?;
    let (s, mut sim) = continuing(gpu, apparatus(60, 5e-6, 1000.0, &[])?, &st)?;
    let n = sim.n_grains;
    let touching = |x: &[GrainState], t_s: f64, w: usize| -> Vec<bool> {
        x[..n].iter().map(|g| wall_gap_at(&s.walls[w], g.x_m, t_s) < GRAIN_R).collect()
    };
    let steps = 3000;
    let mut t_s = 0.0;
    let mut before = touching(&sim.read_state()?[0], t_s, 0);
    let (mut host, mut gpu_count, mut side, mut lid_fz) = (0usize, 0.0, 0usize, 0.0f64);
    for _ in 0..steps {
        let smp = sim.advance(1, 1)?.remove(0).remove(0);
        t_s = smp.t_s;
        gpu_count += smp.get(field::FLOOR_COLLISIONS);
        lid_fz = lid_fz.max(smp.get(field::body(s.walls.len(), 0, 3)).abs());
        let x = sim.read_state()?.remove(0);
        let now = touching(&x, t_s, 0);
        host += now.iter().zip(&before).filter(|(a, b)| **a && !**b).count();
        side += touching(&x, t_s, 1).iter().filter(|t| **t).count();
        before = now;
    }
    rows.holds(
        "floor-counter",
        "shaken apparatus: grains touch the side wall (grain-steps) and the lid (largest contact force, N)",
        side > 0 && lid_fz > 0.0,
        format!("{side} grain-steps, {lid_fz:.3e} N"),
        "> 0, > 0",
    );
    // the host's f64 gaps and the GPU's f32 ones may disagree on a grazing contact or two
    let tol = 2.0f64.max(0.02 * host as f64);
    rows.holds(
        "floor-counter",
        &format!("shaken apparatus: new floor contacts in {steps} steps, GPU counter against the host's count"),
        host >= 20 && (gpu_count - host as f64).abs() <= tol,
        format!("{gpu_count} (host {host})"),
        &format!("host +- {tol:.0}, host >= 20"),
    );
    Ok(())
}

// ------------------------------------------------------------------------------- the f64 twin

/// A pyramid of 29 grains (4 x 4 + 3 x 3 + 2 x 2, 0.05% overlaps) resting on the floor of a box
/// placed far from the origin (coordinates ~0.05 m, where a step moves a grain by a few f32
/// ulps), rattling at 1 cm/s in random directions, with friction, rotation and damping.
pub fn cluster_scene(positions: &str, floor_motion: Option<(f64, f64)>) -> Result<Scene> {
    let lo = [0.04, 0.04, 0.04];
    let hi = [0.06, 0.06, 0.08];
    let mut t = run_header(2.7e-6, 1, [0.0, 0.0, -G], [0.035, 0.035, 0.035], [0.065, 0.065, 0.085]);
    t += &format!("seed = 5\npositions = \"{positions}\"\n");
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &box_walls(lo, hi, "grain", "grain");
    if let Some((a, f)) = floor_motion {
        let floor = "material = \"grain\"\n";
        t = t.replacen(floor, &format!("{floor}motion = {{ amplitude_m = {a:e}, frequency_hz = {f} }}\n"), 1);
    }
    let d = 2.0 * GRAIN_R * 0.9995;
    let mut rng = crate::scenario::insert::Rng::new(3);
    for (layer, n) in [4, 3, 2].into_iter().enumerate() {
        let (off, z) = (0.5 * d * layer as f64, lo[2] + 0.9995 * GRAIN_R + layer as f64 * d / 2f64.sqrt());
        for i in 0..n {
            for j in 0..n {
                let x = [0.05 - 1.5 * d + off + i as f64 * d, 0.05 - 1.5 * d + off + j as f64 * d, z];
                t += &particle(x, rng.direction().map(|c| 0.01 * c), [0.0; 3]);
            }
        }
    }
    scene(&t)
}

fn max_dev(gpu_state: &[GrainState], r: &Reference) -> f64 {
    let mut dx: f64 = 0.0;
    for (k, g) in gpu_state.iter().enumerate() {
        for a in 0..3 {
            dx = dx.max((g.x_m[a] - r.x[k][a]).abs());
        }
    }
    dx
}

/// The pyramid against the f64 twin over 1e4 steps, for both position representations:
/// fixed-point positions within 5e-6 m (0.25% of a radius) of the f64 trajectories; plain f32
/// positions further off. What remains is f32 velocity rounding amplified by collisions.
fn cluster(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let steps = 10_000;
    let mut devs = Vec::new();
    let mut min_contacts = f64::INFINITY;
    for mode in ["compensated", "plain"] {
        let s = cluster_scene(mode, None)?;
        let mut sim = sim_of(gpu, &s)?;
        let series = sim.advance(steps, 1000)?;
        let mut r = Reference::new(&s);
        r.run(steps);
        devs.push(max_dev(&sim.read_state()?[0], &r));
        min_contacts = min_contacts.min(series[0].iter().map(|x| x.get(field::CONTACTS)).fold(f64::INFINITY, f64::min));
    }
    rows.below("cluster", "fixed-point positions against the twin after 1e4 steps (m)", devs[0], 5e-6);
    rows.holds(
        "cluster",
        "plain f32 positions further off (m)",
        devs[1] > devs[0],
        format!("{:.3e}", devs[1]),
        "> the fixed-point's",
    );
    rows.holds(
        "cluster",
        "grain-grain contacts at every sample",
        min_contacts >= 15.0,
        format!("{min_contacts}"),
        ">= 15",
    );
    Ok(())
}

/// The pyramid on a floor vibrated at A = 0.026 mm, 200 Hz (Gamma = 4.2): over 1e4 steps the
/// energy the floor puts in and what normal damping, tangential forces and Coulomb sliding take
/// out, each summed over the run, as the GPU samples them and as the twin accumulates them,
/// within 1% (a channel lost or counted twice shows); the floor hits within 2%.
fn energy(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let s = cluster_scene("compensated", Some((2.6e-5, 200.0)))?;
    let steps = 10_000;
    let mut sim = sim_of(gpu, &s)?;
    let series = sim.advance(steps, 100)?.remove(0);
    let mut r = Reference::new(&s);
    r.run(steps);
    let sum = |f: usize| series.iter().map(|x| x.get(f)).sum::<f64>();
    let gpu_j = [sum(field::E_IN), sum(field::E_DAMP_N), sum(field::E_TANGENTIAL), sum(field::E_SLIDING)];
    for (k, name) in ["injected by the floor", "normal damping", "tangential", "of which sliding"].iter().enumerate() {
        rows.holds(
            "energy",
            &format!("{name}: the twin's channel is exercised (J)"),
            r.work_j[k] > 0.0,
            format!("{:.3e}", r.work_j[k]),
            "> 0",
        );
        rows.within("energy", &format!("{name} (J)"), gpu_j[k], r.work_j[k], 0.01);
    }
    let hits = sum(field::FLOOR_COLLISIONS);
    rows.holds(
        "energy",
        "grain-floor collisions begun",
        hits >= 20.0 && (hits - r.floor_collisions as f64).abs() <= 0.02 * r.floor_collisions as f64,
        format!("{hits}"),
        &format!("{} +- 2%, >= 20", r.floor_collisions),
    );
    Ok(())
}

// ------------------------------------------------------------------------------- hard cases

/// What a watched run saw (tests/hard_cases.rs watches its own cases with it too).
#[derive(Debug, Default)]
pub struct Watch {
    /// smallest wall gap over all samples, in radii (negative: overlap)
    pub worst_gap_r: f64,
    /// smallest height of the lid's plane above a grain centre (m): a grain nested in the hollow
    /// of three lid spheres sits 2.77 mm below it; one that went through would be above it (+inf
    /// without a lid: a body that moves along z)
    pub under_lid_m: f64,
    /// largest grain-grain overlap, in radii
    pub max_overlap_r: f64,
    pub non_finite: bool,
    /// mechanical energy at the end minus at the start (J), and the work put in meanwhile (J)
    pub d_mech_j: f64,
    pub e_in_j: f64,
    pub samples: Vec<Sample>,
}

/// A grain's gap (m, centre to surface) to `wall` where its drive puts it at `t_s`, from the
/// host's own geometry (f64).
pub fn wall_gap_at(wall: &crate::scenario::Wall, x: [f64; 3], t_s: f64) -> f64 {
    let (disp, axis) = match &wall.motion {
        Some(m) => {
            let ph = 2.0 * std::f64::consts::PI * m.frequency_hz * t_s + m.phase_rad;
            (m.amplitude_m * ph.sin(), m.axis)
        }
        None => (0.0, [0.0; 3]),
    };
    wall.gap([0, 1, 2].map(|k| x[k] - wall.point_m[k] - disp * axis[k]), GRAIN_R).0
}

/// Mechanical energy of a sample: grains' kinetic + potential + elastic, and each z-body's.
pub fn mechanical(s: &Sample, scene: &Scene) -> f64 {
    let mut e = s.energy();
    let nw = scene.walls.len();
    for (b, body) in scene.bodies.iter().enumerate() {
        let (z, vz) = (s.get(field::body(nw, b, 0)), s.get(field::body(nw, b, 1)));
        e += 0.5 * body.mass_kg * vz * vz + body.mass_kg * G * z;
    }
    e
}

/// Runs `steps` in chunks of `chunk` (sampled every 5 steps: a contact lasts ~100, so its peak
/// overlap is seen to ~1%), checking every grain's gap to every moving wall and to the lid (the
/// first body that moves along z, if any) from the host's own geometry after each chunk.
pub fn watch(sim: &mut Simulation, scene: &Scene, steps: u64, chunk: u64) -> Result<Watch> {
    let mut w = Watch { worst_gap_r: f64::INFINITY, under_lid_m: f64::INFINITY, ..Default::default() };
    let lid = scene.bodies.iter().position(|b| b.dof == crate::scenario::Dof::TranslateZ);
    let first = sim.sample_now()?.remove(0);
    let mut done = 0;
    while done < steps {
        let n = chunk.min(steps - done);
        let got = sim.advance(n, 5.min(n))?.remove(0);
        done += n;
        let last = got.last().context("no samples")?.clone();
        let state = sim.read_state()?.remove(0);
        for g in &state[..sim.n_grains] {
            w.non_finite |= g.x_m.iter().chain(&g.v_m_s).any(|x| !x.is_finite());
            for wall in &scene.walls {
                w.worst_gap_r = w.worst_gap_r.min((wall_gap_at(wall, g.x_m, last.t_s) - GRAIN_R) / GRAIN_R);
            }
            if let Some(b) = lid {
                w.under_lid_m = w.under_lid_m.min(last.get(field::body(scene.walls.len(), b, 0)) - g.x_m[2]);
            }
        }
        w.e_in_j += got.iter().map(|s| s.get(field::E_IN)).sum::<f64>();
        w.max_overlap_r = got.iter().map(|s| s.get(field::MAX_OVERLAP) / GRAIN_R).fold(w.max_overlap_r, f64::max);
        w.samples.extend(got);
    }
    w.d_mech_j = mechanical(w.samples.last().context("no samples")?, scene) - mechanical(&first, scene);
    Ok(w)
}

/// The verdict every watched case must pass: `bound_r` is its stated overlap bound (radii).
fn stable(rows: &mut Rows, what: &str, w: &Watch, bound_r: f64) {
    rows.holds(
        "hard-cases",
        &format!("{what}: positions and velocities finite"),
        !w.non_finite,
        format!("{}", !w.non_finite),
        "true",
    );
    rows.holds(
        "hard-cases",
        &format!("{what}: worst wall gap (R)"),
        w.worst_gap_r > -bound_r,
        format!("{:+.4}", w.worst_gap_r),
        &format!("> -{bound_r:.4}"),
    );
    rows.holds(
        "hard-cases",
        &format!("{what}: largest grain-grain overlap (R)"),
        w.max_overlap_r < bound_r,
        format!("{:.4}", w.max_overlap_r),
        &format!("< {bound_r:.4}"),
    );
    rows.holds(
        "hard-cases",
        &format!("{what}: closest grain centre below the lid (m)"),
        w.under_lid_m > GRAIN_R,
        format!("{:.3e}", w.under_lid_m),
        &format!("> {GRAIN_R:e}"),
    );
    // what the bed gains is at most what was put in (contacts only dissipate)
    let scale = w.e_in_j.abs().max(1e-9);
    rows.holds(
        "hard-cases",
        &format!("{what}: gain of mechanical energy (J)"),
        w.d_mech_j <= w.e_in_j + 0.02 * scale,
        format!("{:.3e}", w.d_mech_j),
        &format!("<= {:.3e} put in", w.e_in_j),
    );
}

const SMALL_APPARATUS: &str = include_str!("../../scenarios/selftest/small_apparatus.toml");

/// scenarios/selftest/small_apparatus.toml with `n` grains, the container driven at (amp, freq);
/// the run's own overlap stop far out (each case judges its stated bound itself).
pub fn apparatus(n: usize, amp: f64, freq: f64, extra: &[String]) -> Result<Scene> {
    let mut set = vec![format!("particles.random.count={n}"), "run.max_overlap_ratio=0.9".into()];
    for w in 0..2 {
        set.push(format!("walls.{w}.motion.amplitude_m={amp:e}"));
        set.push(format!("walls.{w}.motion.frequency_hz={freq:e}"));
    }
    set.extend(extra.iter().cloned());
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    scene_with(SMALL_APPARATUS, &set)
}

/// 60 grains and the 20 g lid settled in the small apparatus (prepare), once per process.
pub fn settled(gpu: &Gpu) -> Result<State> {
    use std::sync::Mutex;
    static ST: Mutex<Option<State>> = Mutex::new(None);
    let mut g = ST.lock().unwrap_or_else(|e| e.into_inner());
    if g.is_none() {
        let s = apparatus(60, 0.0, 0.0, &[])?;
        let path = std::env::temp_dir().join(format!("vibrodem-selftest-{}.state", std::process::id()));
        crate::prepare::prepare(gpu, &s, &path, false)?;
        let st = State::load(&path)?;
        std::fs::remove_file(&path).ok();
        *g = Some(st);
    }
    Ok(g.clone().expect("set above"))
}

/// A simulation of `s` continuing the state `st`.
pub fn continuing<'g>(gpu: &'g Gpu, mut s: Scene, st: &State) -> Result<(Scene, Simulation<'g>)> {
    st.apply(&mut s, "<settled>")?;
    let sim = Simulation::with_states(gpu, std::slice::from_ref(&s), &[st])?;
    Ok((s, sim))
}

/// The lid's mass hitting one grain backed rigidly, at relative speed v: the largest overlap of
/// any contact in a bed under the lid (radii); a chain of grains behind it is softer.
fn lid_impact_bound_r(v: f64) -> f64 {
    let (lid_kg, r_lid) = (0.02, 1e-3);
    hertz_max_overlap(lid_kg, K_N, GRAIN_R * r_lid / (GRAIN_R + r_lid), v) / GRAIN_R
}

/// `set` on the materials and pairs the grains touch.
fn on_all_contacts(key: &str, value: f64) -> Vec<String> {
    ["grain", "wall", "lid"]
        .iter()
        .map(|m| format!("materials.{m}.{key}={value:e}"))
        .chain(["grain:wall", "grain:lid"].iter().map(|p| format!("pairs.{p}.{key}={value:e}")))
        .collect()
}

/// From the settled bed under its lid: gamma_n = 2.9e8 (overdamped) and 0 (elastic) with the
/// container at 200 Hz, A = 0.053 mm (Gamma 8.5); k_n = 1.2e8 at 0.99 of the stability check's
/// dt_max (and refused at 1.02, naming the file, the key and the range); 20 Hz, A = 2 mm (Gamma
/// 3.2: the bed and the lid take off); the lid dropped from 5 mm. Overlap bound 0.1 R, or the
/// lid's impact bound where the lid moves fast. Quick: each a quarter as long (full: 37,000
/// steps, 0.1 s, for the driven cases).
fn hard_cases(gpu: &Gpu, mode: Mode, rows: &mut Rows) -> Result<()> {
    let long: u64 = if mode == Mode::Full { 37_000 } else { 9_250 };
    let st = settled(gpu)?;
    let (amp0, f0) = (5.3e-5, 200.0);
    for gamma in [2.9e8, 0.0] {
        let (s, mut sim) = continuing(gpu, apparatus(60, amp0, f0, &on_all_contacts("gamma_n", gamma))?, &st)?;
        let w = watch(&mut sim, &s, long, 1850)?;
        stable(rows, &format!("gamma_n {gamma:.1e}"), &w, 0.1);
        rows.holds(
            "hard-cases",
            &format!("gamma_n {gamma:.1e}: the container put energy in (J)"),
            w.e_in_j > 0.0,
            format!("{:.3e}", w.e_in_j),
            "> 0",
        );
        if gamma > 0.0 {
            // overdamped: beta (PHYSICS.md §1) of a grain meeting the floor at its peak speed
            // A w is far past the small-beta range (e ~ 1 - 1.15 beta), where e falls below 1e-3
            // (the restitution check measures e = 3e-4 .. 1.5e-5 at beta 7 .. 10 against the twin)
            let v = amp0 * 2.0 * std::f64::consts::PI * f0;
            let beta = gamma * GRAIN_R.powf(0.2) * (GRAIN_MASS / K_N).powf(0.6) * v.powf(0.2);
            rows.holds(
                "hard-cases",
                &format!("gamma_n {gamma:.1e}: overdamped, beta of a grain-floor impact at A w = {v:.3} m/s"),
                beta > 2.0,
                format!("{beta:.2}"),
                "> 2",
            );
        }
    }

    // the stiff case at the edge of its dt, shaken hard enough (20 Hz, Gamma 3.2) that its
    // impacts are fast: at twice the floor's peak speed (a grain thrown up meeting the floor
    // coming back) a grain-grain contact spans at most 25 steps, where the loader's dt_max puts
    // 20 steps in a contact at its impact-speed estimate
    let (amp1, f1) = (2e-3, 20.0);
    let v_bed = 2.0 * amp1 * 2.0 * std::f64::consts::PI * f1;
    let set = on_all_contacts("k_n", 1.2e8);
    let probe = apparatus(60, amp1, f1, &[set.clone(), vec!["run.dt_s=1e-8".into()]].concat())?;
    let dt_max = stability::check(&probe, None).dt_max_s;
    let above = [set.clone(), vec![format!("run.dt_s={:e}", 1.02 * dt_max)]].concat();
    let msg = match apparatus(60, amp1, f1, &above) {
        Ok(_) => "accepted".to_string(),
        Err(e) => format!("{e:#}"),
    };
    let ok = msg.contains("run.dt_s") && msg.contains(&format!("{dt_max:.3e}"));
    rows.holds("hard-cases", "k_n 1.2e8 at 1.02 dt_max: refused, naming the key and the range", ok, msg, "refused");
    let at = [set, vec![format!("run.dt_s={:e}", 0.99 * dt_max)]].concat();
    let r_eff = GRAIN_R / 2.0;
    let t_c = hertz_contact_time(GRAIN_MASS / 2.0, 1.2e8, r_eff, v_bed);
    rows.holds(
        "hard-cases",
        &format!("k_n 1.2e8 at 0.99 dt_max, 20 Hz: steps per grain-grain contact at {v_bed:.3} m/s"),
        t_c / (0.99 * dt_max) <= 25.0,
        format!("{:.1}", t_c / (0.99 * dt_max)),
        "<= 25",
    );
    let (s, mut sim) = continuing(gpu, apparatus(60, amp1, f1, &at)?, &st)?;
    let w = watch(&mut sim, &s, long * 20 / 37, 2000)?;
    stable(rows, "k_n 1.2e8 at 0.99 dt_max, 20 Hz", &w, lid_impact_bound_r(v_bed));

    let (amp, freq) = (2e-3, 20.0);
    let (s, mut sim) = continuing(gpu, apparatus(60, amp, freq, &[])?, &st)?;
    let w = watch(&mut sim, &s, long, 925)?;
    stable(rows, "20 Hz, Gamma 3.2", &w, lid_impact_bound_r(2.0 * amp * 2.0 * std::f64::consts::PI * freq));
    let lid: Vec<f64> = w.samples.iter().map(|x| x.get(field::body(2, 0, 0))).collect();
    let rise = lid.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - lid[0];
    rows.holds(
        "hard-cases",
        "20 Hz: the lid rises above its rest by more than A (m)",
        rise > amp,
        format!("{rise:.3e}"),
        &format!("> {amp:e}"),
    );

    let mut dropped = st.clone();
    let z0 = dropped.bodies[0].center_m[2];
    dropped.bodies[0].center_m[2] += 5e-3;
    let (s, mut sim) = continuing(gpu, apparatus(60, 0.0, 0.0, &[])?, &dropped)?;
    let w = watch(&mut sim, &s, 74_000, 740)?;
    stable(rows, "lid dropped from 5 mm", &w, lid_impact_bound_r((2.0 * G * 5e-3).sqrt()));
    let end = w.samples.last().context("no samples")?;
    let (z, vz) = (end.get(field::body(2, 0, 0)), end.get(field::body(2, 0, 1)));
    // 0.2 s later: within 5% of its static height above the floor's rim (z = 0), and with less
    // kinetic energy than a fall of that 5% would give it (M v^2 / 2 < M g 0.05 z_rest)
    rows.below(
        "hard-cases",
        &format!("lid dropped: back at its static height {z0:.4} m, |z - z_rest| / z_rest"),
        (z - z0) / z0,
        0.05,
    );
    rows.below("hard-cases", "lid dropped: at rest, |v_z| (m/s)", vz, (2.0 * G * 0.05 * z0).sqrt());
    Ok(())
}

// ------------------------------------------------------------------------------- determinism

/// The bundled default scene (400 grains, vibrated box) twice for 2000 steps: the same series
/// and grains, bit for bit; and three copies of it at 60, 100 and 140 Hz as one batch, each
/// bitwise the same replica run alone.
fn determinism(gpu: &Gpu, _: Mode, rows: &mut Rows) -> Result<()> {
    let base =
        crate::scenario::load_str(crate::scenario::DEFAULT_SCENARIO, "<default>", std::path::Path::new("."), &[])?;
    type Outcome = (Vec<Vec<Sample>>, Vec<Vec<GrainState>>);
    let run = |scenes: &[Scene]| -> Result<Outcome> {
        let mut sim = Simulation::new(gpu, scenes)?;
        let ser = sim.advance(2000, 100)?;
        Ok((ser, sim.read_state()?))
    };
    let bits = |s: &[Sample], g: &[GrainState]| {
        let mut v: Vec<u64> = s.iter().flat_map(|x| x.values.iter().map(|y| y.to_bits())).collect();
        v.extend(g.iter().flat_map(|x| x.x_m.iter().chain(&x.v_m_s).chain(&x.w_rad_s).map(|y| y.to_bits())));
        v
    };
    let (a, ga) = run(std::slice::from_ref(&base))?;
    let (b, gb) = run(std::slice::from_ref(&base))?;
    rows.holds(
        "determinism",
        "the default scene run twice: the same series and grains",
        bits(&a[0], &ga[0]) == bits(&b[0], &gb[0]),
        format!("{} values", bits(&a[0], &ga[0]).len()),
        "bitwise equal",
    );
    let freqs = [60.0, 100.0, 140.0];
    let scenes: Vec<Scene> = freqs
        .iter()
        .map(|f| {
            let set = format!("walls.0.motion.frequency_hz={f}");
            crate::scenario::load_str(crate::scenario::DEFAULT_SCENARIO, "<default>", std::path::Path::new("."), &[set])
        })
        .collect::<Result<_>>()?;
    let (batch, gbatch) = run(&scenes)?;
    let (alone, galone) = run(&scenes[2..3])?;
    rows.holds(
        "determinism",
        "a replica (140 Hz) alone and third in a batch of three: the same bits",
        bits(&alone[0], &galone[0]) == bits(&batch[2], &gbatch[2]),
        format!("{} values", bits(&alone[0], &galone[0]).len()),
        "bitwise equal",
    );
    rows.holds(
        "determinism",
        "the batch's replicas differ (their drives do)",
        bits(&batch[0], &gbatch[0]) != bits(&batch[2], &gbatch[2]),
        "60 Hz vs 140 Hz".into(),
        "different",
    );
    Ok(())
}
