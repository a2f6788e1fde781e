//! `vibrodem accuracy`: what accuracy costs in time. Sweeps the knobs that trade one for the
//! other (time step, position representation, neighbour skin, rebuilding every step) and, for
//! each setting, measures
//! (a) the error on analytic cases: the Hertz contact time, the restitution against the f64 twin
//!     at a 300 times finer step, the 5/7 rolling velocity of a sliding sphere;
//! (b) the distance to the f64 twin (same step) of a 50-grain rattling frictional pyramid;
//! (c) K, K_rot and the floor collision rate of a vibrated bed (scenarios/accuracy/bed.toml),
//!     compared in their statistics with the finest setting (block-averaged standard errors);
//! (d) the wall time per simulated second of that bed.
//! It writes a markdown report with the table, a Pareto figure and the recommended settings.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;

use crate::gpu::Gpu;
use crate::observe::analysis::{block_mean, Mean};
use crate::observe::{field, Sample};
use crate::reference::Reference;
use crate::scenario::stability::{self, hertz_contact_time};
use crate::scenario::{self, Scene};
use crate::sim::Simulation;
use crate::state::State;

/// The paper's time step (s).
pub const PAPER_DT_S: f64 = 2.7e-6;
const BED: &str = include_str!("../scenarios/accuracy/bed.toml");
const R: f64 = 2e-3;
const M: f64 = 2.7e-4;
const K_N: f64 = 6.1e7;
const G: f64 = 9.81;

/// One point of the sweep: what it changes from the paper's defaults.
#[derive(Debug, Clone)]
pub struct Setting {
    pub name: String,
    /// knob family, for the figure: "dt", "positions", "skin", "rebuild"
    pub family: &'static str,
    pub dt_s: f64,
    pub plain_positions: bool,
    /// neighbour skin in grain diameters (None: the default, 0.1 d)
    pub skin_d: Option<f64>,
    pub rebuild_every_step: bool,
}

impl Setting {
    fn set(&self) -> Vec<String> {
        let mut v = vec![format!("run.dt_s={:e}", self.dt_s)];
        if self.plain_positions {
            v.push("run.positions=\"plain\"".into());
        }
        if let Some(s) = self.skin_d {
            v.push(format!("run.skin_m={:e}", s * 2.0 * R));
        }
        if self.rebuild_every_step {
            v.push("run.rebuild_every_step=true".into());
        }
        v
    }
}

pub struct Options {
    pub quick: bool,
    pub out: PathBuf,
    pub work: PathBuf,
}

/// What one setting measured.
#[derive(Debug, Clone)]
pub struct Row {
    pub setting: Setting,
    /// relative errors of the analytic cases
    pub contact_time: f64,
    pub restitution: f64,
    pub rolling: f64,
    /// largest distance of a cluster grain to its f64 twin (m)
    pub cluster_m: f64,
    pub k: Mean,
    pub k_rot: Mean,
    /// new grain-floor contacts per second
    pub floor_rate: Mean,
    /// wall seconds per simulated second of the bed
    pub cost: f64,
}

impl Row {
    fn worst_analytic(&self) -> f64 {
        self.contact_time.abs().max(self.restitution.abs()).max(self.rolling.abs())
    }
}

fn load(text: &str, origin: &str, set: &[String]) -> Result<Scene> {
    scenario::load_str(text, origin, Path::new("."), set)
}

fn header(dt: f64, gravity: f64, extra: &str) -> String {
    format!(
        "[domain]\nlo_m = [-0.05, -0.05, -0.05]\nhi_m = [0.1, 0.1, 0.1]\n[run]\ndt_s = {dt:e}\nsteps = 1\n\
         gravity_m_s2 = [0.0, 0.0, {gravity:e}]\nimpact_speed_m_s = 1.0\nmax_overlap_ratio = 0.3\n{extra}"
    )
}

fn material(name: &str, k_t: f64, gamma_n: f64, gamma_t: f64, mu: f64) -> String {
    format!(
        "[materials.{name}]\nk_n = {K_N:e}\nk_t = {k_t:e}\ngamma_n = {gamma_n:e}\ngamma_t = {gamma_t:e}\nmu = {mu}\n"
    )
}

fn particle(x: [f64; 3], v: [f64; 3]) -> String {
    format!("[[particles.list]]\nmaterial = \"grain\"\nx_m = {x:?}\nv_m_s = {v:?}\nradius_m = {R:e}\nmass_kg = {M:e}\n")
}

fn plane(point: [f64; 3], normal: [f64; 3]) -> String {
    format!("[[walls]]\nkind = \"plane\"\npoint_m = {point:?}\nnormal = {normal:?}\nmaterial = \"grain\"\n")
}

/// Two grains head-on at `v`: elastic (contact time against the closed form) or with the
/// paper's damping (restitution against the f64 twin at `fine_dt`).
fn head_on(s: &Setting, damped: bool) -> String {
    let v = 0.5;
    let mut t = header(s.dt_s, 0.0, "sample_every = 1\n");
    t += &if damped { material("grain", 0.0, 2.9e7, 0.0, 0.0) } else { material("grain", 0.0, 0.0, 0.0, 0.0) };
    t += &particle([-R - 1e-7, 0.0, 0.0], [v / 2.0, 0.0, 0.0]);
    t += &particle([R + 1e-7, 0.0, 0.0], [-v / 2.0, 0.0, 0.0]);
    t
}

/// (a) contact time and restitution errors.
fn impacts(gpu: &Gpu, s: &Setting) -> Result<(f64, f64)> {
    let v = 0.5;
    let tc = hertz_contact_time(M / 2.0, K_N, R / 2.0, v);
    // elastic: the contact time from the overlap series, its ends found by linear extrapolation
    // of the overlap (a step quantises the count of touching steps by dt)
    let scene = load(&head_on(s, false), "<accuracy: elastic impact>", &s.set())?;
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&scene))?;
    let steps = ((1e-7 / v + 1.3 * tc) / s.dt_s) as u64 + 2;
    let ser = sim.advance(steps, 1)?.remove(0);
    let xi: Vec<(f64, f64)> = ser.iter().map(|x| (x.t_s, x.get(field::MAX_OVERLAP))).collect();
    let first = xi.iter().position(|p| p.1 > 0.0).unwrap_or(0);
    let last = xi.iter().rposition(|p| p.1 > 0.0).unwrap_or(0);
    let ends = |a: usize, b: usize| -> f64 {
        // the overlap is ~linear in t at the ends of a contact: where the line through a, b is 0
        let (p, q) = (xi[a], xi[b]);
        p.0 - p.1 * (q.0 - p.0) / (q.1 - p.1)
    };
    let measured = if last > first + 2 { ends(last, last - 1) - ends(first, first + 1) } else { 0.0 };
    let contact_time = measured / tc - 1.0;
    // damped: e against the twin at a fine step (the twin's step error is then negligible)
    let scene = load(&head_on(s, true), "<accuracy: damped impact>", &s.set())?;
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&scene))?;
    let steps = ((1e-7 / v + 1.5 * tc) / s.dt_s) as u64;
    sim.advance(steps, steps)?;
    let g = sim.read_state()?.remove(0);
    let e = (g[1].v_m_s[0] - g[0].v_m_s[0]) / v;
    let fine = load(&head_on(s, true), "<accuracy: damped impact, f64>", &["run.dt_s=1e-8".to_string()])?;
    let mut twin = Reference::new(&fine);
    twin.run(((1e-7 / v + 1.5 * tc) / 1e-8) as u64);
    let e_ref = (twin.v[1][0] - twin.v[0][0]) / v;
    Ok((contact_time, e / e_ref - 1.0))
}

/// (a) a grain launched sliding on a floor rolls at 5/7 of its speed.
fn rolling(gpu: &Gpu, s: &Setting) -> Result<f64> {
    let (v0, mu) = (0.1, 0.5);
    let xi_eq = (M * G / (K_N * R.sqrt())).powf(2.0 / 3.0);
    let mut t = header(s.dt_s, -G, "sample_every = 10\n");
    t += &material("grain", 1.3e8, 2.9e7, 2.3e5, mu);
    t += &plane([0.0; 3], [0.0, 0.0, 1.0]);
    t += &particle([0.0, 0.0, R - xi_eq], [v0, 0.0, 0.0]);
    let scene = load(&t, "<accuracy: rolling>", &s.set())?;
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&scene))?;
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let ser = sim.advance((2.0 * t_roll / s.dt_s) as u64, 10)?.remove(0);
    let late: Vec<f64> = ser.iter().filter(|x| x.t_s > 1.3 * t_roll).map(|x| x.get(field::PX) / M).collect();
    let v_roll = late.iter().sum::<f64>() / late.len().max(1) as f64;
    Ok(v_roll / (5.0 / 7.0 * v0) - 1.0)
}

/// (b) a pyramid of 50 grains (5 x 5, 4 x 4, 3 x 3), nested at 0.05% overlaps, rattling at
/// 1 cm/s in a box far from the origin, with friction, rotation and damping; GPU vs f64 twin.
fn cluster(gpu: &Gpu, s: &Setting, steps_at_paper_dt: u64) -> Result<f64> {
    let lo = [0.04, 0.04, 0.04];
    let hi = [0.06, 0.06, 0.08];
    let mut t = format!(
        "[domain]\nlo_m = [0.035, 0.035, 0.035]\nhi_m = [0.065, 0.065, 0.085]\n[run]\ndt_s = {:e}\nsteps = 1\n\
         gravity_m_s2 = [0.0, 0.0, -9.81]\nseed = 5\n",
        s.dt_s
    );
    t += &material("grain", 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &plane([0.0, 0.0, lo[2]], [0.0, 0.0, 1.0]);
    for (a, n) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)] {
        let mut p = [0.0; 3];
        p[a] = if n > 0.0 { lo[a] } else { hi[a] };
        let mut nv = [0.0; 3];
        nv[a] = n;
        t += &plane(p, nv);
    }
    let d = 2.0 * R * 0.9995;
    let mut rng = scenario::insert::Rng::new(3);
    for (layer, n) in [5, 4, 3].into_iter().enumerate() {
        let (off, z) = (0.5 * d * layer as f64, lo[2] + 0.9995 * R + layer as f64 * d / 2f64.sqrt());
        for i in 0..n {
            for j in 0..n {
                let x = [0.05 - 2.0 * d + off + i as f64 * d, 0.05 - 2.0 * d + off + j as f64 * d, z];
                t += &particle(x, rng.direction().map(|c| 0.01 * c));
            }
        }
    }
    let scene = load(&t, "<accuracy: cluster>", &s.set())?;
    let steps = (steps_at_paper_dt as f64 * PAPER_DT_S / s.dt_s).round() as u64;
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&scene))?;
    sim.advance(steps, steps)?;
    let mut twin = Reference::new(&scene);
    twin.run(steps);
    let g = sim.read_state()?.remove(0);
    Ok(g.iter()
        .zip(&twin.x)
        .map(|(a, b)| (0..3).map(|k| (a.x_m[k] - b[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max))
}

/// (c, d) the vibrated bed from its settled state: K, K_rot, floor rate over the window, and
/// the wall time per simulated second.
fn bed(gpu: &Gpu, s: &Setting, st: &State, transient_s: f64, window_s: f64) -> Result<(Mean, Mean, Mean, f64)> {
    let every = (1e-3 / s.dt_s).round().max(1.0) as u64;
    let mut set = s.set();
    set.push(format!("run.sample_every={every}"));
    let mut scene = load(BED, "scenarios/accuracy/bed.toml", &set)?;
    st.apply(&mut scene, "<accuracy bed>")?;
    let mut sim = Simulation::with_states(gpu, std::slice::from_ref(&scene), &[st])?;
    let transient = (transient_s / s.dt_s).round() as u64;
    let window = ((window_s / s.dt_s).round() as u64).div_ceil(every) * every;
    sim.advance(transient, transient.max(1))?;
    let t0 = Instant::now();
    let w: Vec<Sample> = sim.advance(window, every)?.remove(0);
    let cost = t0.elapsed().as_secs_f64() / (window as f64 * s.dt_s);
    let pick = |f: usize| block_mean(&w.iter().map(|x| x.get(f)).collect::<Vec<_>>());
    let interval = every as f64 * s.dt_s;
    let rate = block_mean(&w.iter().map(|x| x.get(field::FLOOR_COLLISIONS) / interval).collect::<Vec<_>>());
    Ok((pick(field::K), pick(field::K_ROT), rate, cost))
}

/// The settings swept: dt from 0.25x to 2x the paper's and up to 0.9 of what the stability
/// check accepts; plain positions; skins from 0.05 to 0.5 d; rebuilding every step.
pub fn settings(quick: bool, dt_max: f64) -> Vec<Setting> {
    let base = |name: String, family, dt_s| Setting {
        name,
        family,
        dt_s,
        plain_positions: false,
        skin_d: None,
        rebuild_every_step: false,
    };
    let mut v = Vec::new();
    let factors: &[f64] = if quick { &[0.25, 0.5, 1.0, 2.0] } else { &[0.25, 0.5, 1.0, 1.5, 2.0] };
    for &f in factors {
        let tag = if f == 1.0 { " (paper)" } else { "" };
        v.push(base(format!("dt {f}x{tag}"), "dt", f * PAPER_DT_S));
    }
    if 0.9 * dt_max > 2.0 * PAPER_DT_S {
        v.push(base(format!("dt {:.1}x (0.9 dt_max)", 0.9 * dt_max / PAPER_DT_S), "dt", 0.9 * dt_max));
    }
    v.push(Setting { plain_positions: true, ..base("plain f32 positions".into(), "positions", PAPER_DT_S) });
    let skins: &[f64] = if quick { &[0.05, 0.5] } else { &[0.05, 0.25, 0.5] };
    for &d in skins {
        v.push(Setting { skin_d: Some(d), ..base(format!("skin {d} d"), "skin", PAPER_DT_S) });
    }
    v.push(Setting { rebuild_every_step: true, ..base("rebuild every step".into(), "rebuild", PAPER_DT_S) });
    v
}

pub struct Report {
    pub rows: Vec<Row>,
    pub dt_max_s: f64,
    pub effects: String,
    pub seconds: f64,
}

/// Runs the sweep (the bed settled once into `work`).
pub fn run(gpu: &Gpu, opt: &Options) -> Result<Report> {
    let t0 = Instant::now();
    let probe = load(BED, "scenarios/accuracy/bed.toml", &[])?;
    let dt_max = stability::check(&probe, None).dt_max_s;
    std::fs::create_dir_all(&opt.work)?;
    let state_path = opt.work.join("accuracy_bed.state");
    if !state_path.exists() {
        eprintln!("settling the accuracy bed into {}", state_path.display());
        crate::prepare::prepare(gpu, &probe, &state_path, true)?;
    }
    let st = State::load(&state_path)?;
    let (transient, window, cluster_steps) = if opt.quick { (0.01, 0.05, 3000) } else { (0.05, 0.5, 10_000) };
    let mut rows = Vec::new();
    for s in settings(opt.quick, dt_max) {
        let t = Instant::now();
        let (contact_time, restitution) = impacts(gpu, &s)?;
        let roll = rolling(gpu, &s)?;
        let cluster_m = cluster(gpu, &s, cluster_steps)?;
        let (k, k_rot, floor_rate, cost) = bed(gpu, &s, &st, transient, window)?;
        eprintln!(
            "{}: contact time {contact_time:+.2e}, e {restitution:+.2e}, 5/7 {roll:+.2e}, cluster {cluster_m:.2e} m, \
             K {:.3e} +- {:.1e} J, {cost:.1} s per simulated s ({:.0} s)",
            s.name,
            k.mean,
            k.se,
            t.elapsed().as_secs_f64()
        );
        rows.push(Row { setting: s, contact_time, restitution, rolling: roll, cluster_m, k, k_rot, floor_rate, cost });
    }
    // the cost of each effect, on the paper bed when its state is at hand (bench --effects),
    // else on the accuracy bed
    let paper_state = Path::new("out/bench/lid_vane.state");
    let (mut scene, est) = if !opt.quick && paper_state.exists() {
        let mut s = scenario::load_file(Path::new("scenarios/paper/lid_vane.toml"), &[])?;
        let e = State::load(paper_state)?;
        e.apply(&mut s, &paper_state.display().to_string())?;
        (s, e)
    } else {
        let mut s = load(BED, "scenarios/accuracy/bed.toml", &[])?;
        st.apply(&mut s, "<accuracy bed>")?;
        (s, st.clone())
    };
    scene.choose_tracers(crate::sweep::DEFAULT_TRACERS);
    let eff = crate::bench::effects(gpu, &scene, &est, if opt.quick { 300 } else { 1000 })?;
    let effects = crate::bench::effects_table(gpu, &eff);
    Ok(Report { rows, dt_max_s: dt_max, effects, seconds: t0.elapsed().as_secs_f64() })
}

fn sigmas(a: Mean, b: Mean) -> f64 {
    (a.mean - b.mean) / (a.se * a.se + b.se * b.se).sqrt().max(1e-300)
}

/// Does this setting reproduce the finest one's bed statistics (each within 2 combined standard
/// errors) and the analytic cases to `tol`?
fn agrees(r: &Row, finest: &Row, tol: f64) -> bool {
    let stats = [(r.k, finest.k), (r.k_rot, finest.k_rot), (r.floor_rate, finest.floor_rate)];
    stats.iter().all(|(a, b)| sigmas(*a, *b).abs() < 2.0) && r.worst_analytic() < tol
}

/// The recommended settings, each with its reason. The time step is the knob that buys speed
/// (skin and rebuilds change no number, only cost), so each use gets the cheapest dt that meets
/// its criterion, given also as a fraction of the scene's dt_max (the criterion carries over to
/// another scene through dt_max, not through the absolute dt).
pub fn recommend(rows: &[Row], dt_max: f64) -> Vec<(String, String, String)> {
    let finest = &rows[0];
    let paper = rows.iter().find(|r| r.setting.family == "dt" && r.setting.dt_s == PAPER_DT_S).unwrap_or(finest);
    let cheapest = |tol: f64| -> &Row {
        rows.iter()
            .filter(|r| r.setting.family == "dt" && agrees(r, finest, tol))
            .min_by(|a, b| a.cost.total_cmp(&b.cost))
            .unwrap_or(finest)
    };
    let line = |r: &Row, why: String| {
        format!(
            "{why}: worst analytic error {:.2}%, K {:+.1} sigma from the finest; dt = {:.2} dt_max, {:.2}x the paper dt's cost",
            100.0 * r.worst_analytic(),
            sigmas(r.k, finest.k),
            r.setting.dt_s / dt_max,
            r.cost / paper.cost
        )
    };
    let quick = cheapest(0.01);
    let prod = cheapest(1e-3);
    vec![
        (
            "quick look".to_string(),
            quick.setting.name.clone(),
            line(
                quick,
                "the cheapest step whose bed statistics agree with the finest within 2 sigma and whose analytic errors \
                 stay below 1%"
                    .into(),
            ),
        ),
        (
            "production sweep".to_string(),
            prod.setting.name.clone(),
            line(
                prod,
                "the cheapest step whose bed statistics agree within 2 sigma and whose analytic errors stay below 0.1%: \
                 a relative error d on e changes the energy lost per collision, 1 - e^2, by 2 d e^2 / (1 - e^2), several \
                 times d for the paper's e, and a sweep averaged long enough to resolve K to a percent must not carry \
                 a bias of that size"
                    .into(),
            ),
        ),
        (
            "validation".to_string(),
            finest.setting.name.clone(),
            line(
                finest,
                format!(
                    "the finest step, against which the others are judged; its cluster stays within {:.1e} m of the \
                     f64 twin",
                    finest.cluster_m
                ),
            ),
        ),
    ]
}

/// What the table says about the knobs other than dt, read from the rows.
fn knob_notes(rows: &[Row]) -> String {
    let Some(paper) = rows.iter().find(|r| r.setting.family == "dt" && r.setting.dt_s == PAPER_DT_S) else {
        return String::new();
    };
    let same = |r: &Row| {
        r.k.mean == paper.k.mean
            && r.k_rot.mean == paper.k_rot.mean
            && r.floor_rate.mean == paper.floor_rate.mean
            && r.cluster_m == paper.cluster_m
            && r.restitution == paper.restitution
    };
    let mut s = String::new();
    for r in rows.iter().filter(|r| r.setting.family == "skin" || r.setting.family == "rebuild") {
        let _ = write!(
            s,
            "{}: {} numbers as the paper setting, {:.2}x its cost. ",
            r.setting.name,
            if same(r) { "the same" } else { "different" },
            r.cost / paper.cost
        );
    }
    if let Some(p) = rows.iter().find(|r| r.setting.plain_positions) {
        let _ = write!(
            s,
            "Plain f32 positions: the cluster ends {:.1e} m from its f64 twin against {:.1e} m with the split \
             representation (a step moves a grain by a few ulps of its coordinate, so f32 rounding of the position \
             itself dominates), at {:.2}x the cost. ",
            p.cluster_m,
            paper.cluster_m,
            p.cost / paper.cost
        );
    }
    s
}

/// The Pareto figure: worst analytic error against the cost, one series per knob.
pub fn figure(rows: &[Row], path: &Path) -> Result<()> {
    let mut data = Vec::new();
    for fam in ["dt", "positions", "skin", "rebuild"] {
        let pts: Vec<(f64, f64, f64)> = rows
            .iter()
            .filter(|r| r.setting.family == fam)
            .map(|r| (r.cost, r.worst_analytic().max(1e-7), 0.0))
            .collect();
        if !pts.is_empty() {
            data.push(crate::plot::Series { label: fam.to_string(), points: pts });
        }
    }
    // the Pareto front: no other setting is both cheaper and more accurate
    let mut front: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| !rows.iter().any(|o| o.cost < r.cost && o.worst_analytic() < r.worst_analytic()))
        .map(|r| (r.cost, r.worst_analytic().max(1e-7)))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let fig = crate::plot::Figure {
        title: "accuracy against cost",
        x_label: "wall time per simulated second of the bed (s)",
        y_label: "worst analytic error (contact time, e, 5/7 roll)",
        log_x: true,
        log_y: true,
        data,
        curves: vec![("Pareto front".to_string(), front)],
    };
    crate::plot::render(&fig, path)
}

/// docs/accuracy.md.
pub fn markdown(r: &Report, opt: &Options, adapter: &str, figure: &str) -> String {
    let finest = &r.rows[0];
    let mut s = String::new();
    let _ = writeln!(s, "# What accuracy costs in time\n");
    let _ = writeln!(
        s,
        "Generated by `vibrodem accuracy{}` on {adapter} ({:.0} s; vibrodem {} {}). The bed is \
         `scenarios/accuracy/bed.toml` (80 grains and a 20 g lid in the paper's container at 1/3 size, driven at \
         A = 0.026 mm, 200 Hz), its {} s window after a {} s transient; the stability check accepts dt up to \
         dt_max = {:.3e} s ({:.1}x the paper's {PAPER_DT_S:e} s) for it.\n",
        if opt.quick { " --quick" } else { "" },
        r.seconds,
        env!("CARGO_PKG_VERSION"),
        option_env!("VIBRODEM_GIT_COMMIT").unwrap_or(""),
        if opt.quick { 0.05 } else { 0.5 },
        if opt.quick { 0.01 } else { 0.05 },
        r.dt_max_s,
        r.dt_max_s / PAPER_DT_S
    );
    let _ = writeln!(
        s,
        "Analytic cases (relative errors): the elastic Hertz contact time at 0.5 m/s against its closed form; \
         the restitution of the paper's damped contact at 0.5 m/s against the f64 twin at dt = 1e-8 s; the rolling \
         speed of a sphere launched sliding against 5/7 v0. Cluster: the largest distance of a grain of the 50-grain \
         frictional pyramid to its f64 twin at the same dt after {} s. Bed statistics: mean +- block-averaged \
         standard error; in brackets the difference from the finest setting in combined standard errors (a \
         chaotic bed is compared in its statistics, not its trajectory). Cost: wall seconds per simulated second \
         of the bed on this adapter.\n",
        if opt.quick { 3000.0 * PAPER_DT_S } else { 10_000.0 * PAPER_DT_S }
    );
    let _ = writeln!(
        s,
        "| setting | dt (s) | contact time | e | 5/7 roll | cluster (m) | K (J) | K_rot (J) | floor rate (1/s) | cost (s/s) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let stat = |m: Mean, f: Mean| format!("{:.3e} +- {:.1e} ({:+.1})", m.mean, m.se, sigmas(m, f));
        let _ = writeln!(
            s,
            "| {} | {:.3e} | {:+.2e} | {:+.2e} | {:+.2e} | {:.2e} | {} | {} | {} | {:.1} |",
            row.setting.name,
            row.setting.dt_s,
            row.contact_time,
            row.restitution,
            row.rolling,
            row.cluster_m,
            stat(row.k, finest.k),
            stat(row.k_rot, finest.k_rot),
            stat(row.floor_rate, finest.floor_rate),
            row.cost
        );
    }
    let _ = writeln!(s, "\n![accuracy against cost]({figure})\n");
    let _ = writeln!(s, "## Recommended settings\n");
    for (use_, name, why) in recommend(&r.rows, r.dt_max_s) {
        let _ = writeln!(s, "- **{use_}**: {name}, {why}.");
    }
    let _ = writeln!(
        s,
        "\nThe other knobs: {}Velocities are f32 in every setting (no higher-precision velocity option exists \
         yet); f32 velocity rounding is what holds the cluster at about 1e-9 m from its twin whatever the dt. The \
         skin and rebuilds cannot change a number because the forces do not depend on when the lists were built; \
         the table checks it.\n",
        knob_notes(&r.rows)
    );
    let _ = writeln!(s, "## What each effect costs in the step\n");
    let _ = writeln!(
        s,
        "`vibrodem bench --effects`: the bed with each effect taken out in turn (the state adjusted to match), five \
         round-robin timings each, the fastest kept; the full scene is timed first and last, and their difference \
         is the noise of the measurement on this adapter.\n"
    );
    let _ = writeln!(s, "```\n{}```", r.effects);
    s
}

/// `vibrodem accuracy`: runs, writes the report and its figure; returns the report's path.
pub fn write(gpu: &Gpu, opt: &Options) -> Result<PathBuf> {
    let r = run(gpu, opt)?;
    let dir = opt.out.parent().unwrap_or(Path::new(".")).to_path_buf();
    let figs = dir.join("figures");
    std::fs::create_dir_all(&figs)?;
    let png = figs.join("accuracy_pareto.png");
    figure(&r.rows, &png)?;
    let md = markdown(&r, opt, &gpu.describe(), "figures/accuracy_pareto.png");
    crate::files::write_atomic(&opt.out, md.as_bytes())?;
    Ok(opt.out.clone())
}
