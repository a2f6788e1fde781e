//! LAMMPS's verdict beside vibrodem's. The points behind claims 1, 2, 3, 4, 7 and 8 (the gamma_n,
//! k_n and A sweeps of the bed with its lid) and claim 5 (the vane sweep of the bed with lid and
//! vane) are run again by LAMMPS (benches/lammps/lid2600.in and lid_vane2600.in: the bodies as
//! `fix rigid`) from the report's settled beds, with the same law, drive, steps and samples.
//! Each LAMMPS point is written as a `PointResult` holding vibrodem's parameters and LAMMPS's K,
//! K_rot, lid height, floor collision rate and vane, so that the claims are judged for both codes
//! by the same functions, statistics and intervals.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};

use super::{claims, group, k_series, Profile, Results, Row, TITLES};
use crate::gpu::Gpu;
use crate::lammps::Thermo;
use crate::model;
use crate::observe::analysis::{self, Mean};
use crate::state::State;
use crate::sweep::{self, PointResult};

/// The sweeps LAMMPS reruns, by part name.
pub const SWEEPS: [&str; 4] = ["gamma_n", "k_n", "A", "vane"];

/// The LAMMPS twins of the profile's two beds.
pub struct ClaimsTwin {
    /// the bed with its lid (the gamma_n, k_n and A sweeps)
    pub bed: &'static str,
    /// the bed with lid and vane (the vane sweep)
    pub vane: &'static str,
}

/// LAMMPS runs at once (the report's LAMMPS runs one rank each).
const WORKERS: usize = 2;

/// One LAMMPS point: the sweep's point with LAMMPS's observables, and its loop time.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LammpsPoint {
    pub point: PointResult,
    /// LAMMPS's loop time on one rank (s)
    pub loop_s: f64,
}

/// The four sweeps as LAMMPS ran them, in the order of vibrodem's points.
pub struct LammpsSweeps {
    pub gamma_sweep: Vec<PointResult>,
    pub kn_sweep: Vec<PointResult>,
    pub amp_sweep: Vec<PointResult>,
    pub vane_sweep: Vec<PointResult>,
    /// the sum of the points' loop times on one rank (s)
    pub loop_s: f64,
    /// points still missing (0 when every point of vibrodem's sweeps has its LAMMPS twin)
    pub missing: usize,
}

fn point_path(work: &Path, part: &str, index: usize) -> PathBuf {
    work.join("lammps_claims").join(part).join(format!("p{index:04}.json"))
}

/// The LAMMPS points finished so far in `work`, for the vibrodem points of the four sweeps
/// (None where none has run).
pub fn finished(ours: [&[PointResult]; 4], work: &Path) -> Result<Option<LammpsSweeps>> {
    let mut out: [Vec<PointResult>; 4] = Default::default();
    let (mut loop_s, mut missing, mut any) = (0.0, 0, false);
    for (k, part) in SWEEPS.iter().enumerate() {
        for pt in ours[k] {
            let path = point_path(work, part, pt.index);
            match std::fs::read(&path) {
                Ok(b) => {
                    let lp: LammpsPoint = serde_json::from_slice(&b)
                        .with_context(|| format!("{} is damaged: delete it to rerun the point", path.display()))?;
                    loop_s += lp.loop_s;
                    out[k].push(lp.point);
                    any = true;
                }
                Err(_) => missing += 1,
            }
        }
    }
    let [gamma_sweep, kn_sweep, amp_sweep, vane_sweep] = out;
    Ok(any.then_some(LammpsSweeps { gamma_sweep, kn_sweep, amp_sweep, vane_sweep, loop_s, missing }))
}

/// The point as LAMMPS saw it: `ours` with K, K_rot, and where the input reports them the floor
/// collision rate, the lid's height and the vane's <Omega> and K_v (`inertia_kg_m2` its I),
/// replaced by the block means of LAMMPS's thermo rows in the window, reduced as the engine's
/// sweep reduces its samples; every observable LAMMPS does not report is cleared (NaN or none).
pub fn lammps_point(
    ours: &PointResult,
    rows: &[Thermo],
    (transient, window): (u64, u64),
    interval_s: f64,
    inertia_kg_m2: f64,
) -> Result<PointResult> {
    let after: Vec<&Thermo> = rows.iter().filter(|x| x.step > transient && x.step <= transient + window).collect();
    let col = |f: fn(&Thermo) -> Option<f64>| -> Option<Vec<f64>> { after.iter().map(|x| f(x)).collect() };
    let k: Vec<f64> = after.iter().map(|x| x.k_j).collect();
    if k.len() < 16 {
        anyhow::bail!("only {} LAMMPS samples after the transient (16 needed)", k.len());
    }
    let kr: Vec<f64> = after.iter().map(|x| x.k_rot_j).collect();
    let none = Mean { mean: f64::NAN, se: f64::NAN };
    let mut r = ours.clone();
    r.k_j = analysis::block_mean(&k);
    r.k_plateau = analysis::block_plateau(&k);
    r.k_rot_j = analysis::block_mean(&kr);
    r.floor_collisions_per_s = match col(|x| x.new_floor) {
        Some(n) => analysis::block_mean(&n.iter().map(|n| n / interval_s).collect::<Vec<_>>()),
        None => none,
    };
    r.lid_z_m = col(|x| x.z_lid_m).map(|z| analysis::block_mean(&z));
    (r.vane_omega_rad_s, r.vane_k_v_j, r.vane_k_v_se) = match col(|x| x.omega_rad_s) {
        Some(om) => {
            let m = analysis::block_mean(&om);
            let m2 = om.iter().map(|x| x * x).sum::<f64>() / om.len() as f64;
            let kv = analysis::block_mean(
                &om.iter().map(|x| 0.5 * inertia_kg_m2 * (x - m.mean).powi(2)).collect::<Vec<_>>(),
            );
            (Some(m), Some(0.5 * inertia_kg_m2 * (m2 - m.mean * m.mean)), Some(kv.se))
        }
        None => (None, None, None),
    };
    r.power_in_w = none;
    r.power_dissipated_w = none;
    r.power_sliding_w = none;
    r.lid_peaks = Vec::new();
    r.tau_c_s = None;
    r.s_c_m = None;
    r.v_xy_m_s = None;
    r.msd = Vec::new();
    r.samples = k.len();
    Ok(r)
}

/// What one sweep's LAMMPS runs share: the input, the data and body files written from the
/// sweep's settled state, the vane's torque spread and inertia, and the run's length.
struct Setup {
    input: &'static str,
    data: PathBuf,
    body: PathBuf,
    /// the vane's sum of x^2 + y^2 (m^2) and its torque (N m), where the bed has a vane
    vane: Option<(f64, f64)>,
    inertia_kg_m2: f64,
    set_a: crate::scenario::PairCoeffs,
    every: u64,
    interval_s: f64,
    transient: u64,
    window: u64,
    steps: u64,
}

/// Writes `name`.data and `name`.body in `dir` for `scenario`'s bodies from `state`.
fn setup(p: &Profile, input: &'static str, scenario: &str, state: &Path, dir: &Path, name: &str) -> Result<Setup> {
    let state = State::load(state)?;
    let scene = crate::scenario::load_file(Path::new(scenario), &p.set)?;
    let atoms = crate::lammps::scene_atoms(&scene, &state, scenario)?;
    let first_body_type = state.grains.iter().map(|g| g.material + 1).max().unwrap_or(0) + 1;
    let mut infile = format!("{}\n", scene.bodies.len());
    let mut vane = None;
    let mut inertia_kg_m2 = 0.0;
    for (bi, b) in scene.bodies.iter().enumerate() {
        let (line, sr2) = crate::lammps::rigid_body_line(&scene, &atoms, first_body_type + bi, bi, bi + 1)?;
        infile.push_str(&line);
        if b.dof == crate::scenario::Dof::RotateZ {
            vane = Some((sr2, b.torque_n_m));
            inertia_kg_m2 = b.inertia_kg_m2;
        }
    }
    let data = dir.join(format!("{name}.data"));
    let body = dir.join(format!("{name}.body"));
    crate::files::write_atomic(
        &data,
        crate::lammps::data_file(&atoms, scene.domain_lo_m, scene.domain_hi_m)?.as_bytes(),
    )?;
    crate::files::write_atomic(&body, infile.as_bytes())?;
    let file: crate::scenario::schema::ScenarioFile = toml::from_str(&scene.resolved)?;
    let plan = sweep::plan(&file, scenario)?;
    let every = scene.sample_every;
    let transient = (plan.transient_s / scene.dt_s).round() as u64;
    let window = ((plan.window_s / scene.dt_s).round() as u64).div_ceil(every) * every;
    let grain = scene.particles.first().map(|g| g.material).unwrap_or(0);
    Ok(Setup {
        input,
        data,
        body,
        vane,
        inertia_kg_m2,
        set_a: scene.pair(grain, grain),
        every,
        interval_s: every as f64 * scene.dt_s,
        transient,
        window,
        // a whole number of thermo intervals: the floor count's `fix ave/time` is only defined
        // on their ends, and LAMMPS prints a row at the last step
        steps: (transient + window).div_ceil(every) * every,
    })
}

/// Runs the LAMMPS points still missing (two at a time), after vibrodem's four sweeps (run
/// first where unfinished), and returns both codes' points. Each point is its own file: a
/// killed run redoes only the points it had not finished.
pub fn run(gpu: &Gpu, p: &Profile, work: &Path) -> Result<Option<LammpsSweeps>> {
    let Some(twin) = &p.lammps_claims else { return Ok(None) };
    let lmp = crate::lammps::binary().ok_or_else(|| {
        anyhow!("report: LAMMPS's verdicts need LAMMPS: apt-get install -y lammps (binary `lmp`, or set LMP=path)")
    })?;
    let ours: Vec<Vec<PointResult>> =
        SWEEPS.iter().map(|part| super::run_part(gpu, p, work, part)).collect::<Result<_>>()?;
    let dir = work.join("lammps_claims");
    for part in SWEEPS {
        std::fs::create_dir_all(dir.join(part))?;
    }
    let bed = setup(p, twin.bed, p.scenario, &work.join("bed.state"), &dir, "lid")?;
    let vane = match &p.vane {
        Some(v) => Some(setup(p, twin.vane, v.scenario, &work.join("vane.state"), &dir, "lid_vane")?),
        None => None,
    };
    let mut jobs = Vec::new();
    for (k, part) in SWEEPS.iter().enumerate() {
        let Some(su) = (if *part == "vane" { vane.as_ref() } else { Some(&bed) }) else { continue };
        for pt in &ours[k] {
            if !point_path(work, part, pt.index).exists() {
                jobs.push((*part, su, pt.clone()));
            }
        }
    }
    let total = jobs.len();
    crate::lammps::run_parallel(total, WORKERS, |i| {
        let (part, su, pt) = &jobs[i];
        let log = dir.join(part).join(format!("lammps_p{:04}.log", pt.index));
        eprintln!(
            "LAMMPS {}/{total}: {part} point {} ({:.0} Hz, A {:.3} mm), {} steps ({})",
            i + 1,
            pt.index,
            pt.frequency_hz,
            pt.amplitude_m * 1e3,
            su.steps,
            log.display()
        );
        let gn = pt.params.get("gamma_n").copied().unwrap_or(su.set_a.gamma_n);
        let kn = pt.params.get("k_n").copied().unwrap_or(su.set_a.k_n);
        let mut vars = vec![
            ("data", su.data.display().to_string()),
            ("body", su.body.display().to_string()),
            ("steps", su.steps.to_string()),
            ("freq", format!("{:?}", pt.frequency_hz)),
            ("A", format!("{:?}", pt.amplitude_m)),
            ("gn", format!("{gn:?}")),
            ("every", su.every.to_string()),
        ];
        match su.vane {
            Some((sr2, torque)) => {
                vars.push(("sr2", format!("{sr2:?}")));
                vars.push(("T", format!("{torque:?}")));
            }
            None => vars.push(("kn", format!("{kn:?}"))),
        }
        let run = match crate::lammps::finished_log(&log, su.steps) {
            Some(run) => run,
            None => crate::lammps::run(&lmp, Path::new(su.input), &vars, &log)?,
        };
        let point = lammps_point(pt, &run.rows, (su.transient, su.window), su.interval_s, su.inertia_kg_m2)
            .with_context(|| format!("LAMMPS, {part} point {} ({})", pt.index, log.display()))?;
        let lp = LammpsPoint { point, loop_s: run.loop_s };
        crate::files::write_atomic(&point_path(work, part, pt.index), &serde_json::to_vec_pretty(&lp)?)
    })?;
    let refs: Vec<&[PointResult]> = ours.iter().map(|v| v.as_slice()).collect();
    finished([refs[0], refs[1], refs[2], refs[3]], work)
}

/// LAMMPS's points as the claims read them (the bed sweeps only).
fn as_results(l: &LammpsSweeps) -> Results {
    Results::of_sweeps(l.gamma_sweep.clone(), l.kn_sweep.clone(), l.amp_sweep.clone(), l.vane_sweep.clone())
}

/// Why LAMMPS does not judge claim 6: the same reason in every report.
const NO_CAGE: &str =
    "not run: the cage time needs the tracers' MSD, which the LAMMPS twin does not dump; vibrodem finds \
                       no cage in this window either, so there is nothing to compare yet (see the window study)";

/// LAMMPS's row for each claim: its verdict by the same functions as vibrodem's (claims 1-4, 7,
/// 8), or why it has none. None where LAMMPS has not run.
pub fn rows(p: &Profile, r: &Results) -> Option<Vec<Row>> {
    let l = r.lammps_claims.as_ref()?;
    let mut rows = if l.missing > 0 {
        let why = format!(
            "{} of the LAMMPS points are missing: not judged until `vibrodem report --profile {} --only lammps_claims` \
             finishes",
            l.missing, p.name
        );
        TITLES.iter().map(|t| (t.to_string(), why.clone(), "not judged".to_string())).collect()
    } else {
        claims(p, &as_results(l))
    };
    rows[5] = (TITLES[5].into(), NO_CAGE.into(), "not run".into());
    Some(rows)
}

/// The A sweep's points at `fa`, by A.
fn by_a(v: &[PointResult], fa: f64) -> Vec<&PointResult> {
    let mut g = group(v, "f", fa);
    g.sort_by(|x, y| x.amplitude_m.total_cmp(&y.amplitude_m));
    g
}

/// The gamma_n sweep's points at the typical gamma_n, by f.
fn typical(v: &[PointResult]) -> Vec<&PointResult> {
    group(v, "gamma_n", super::TYPICAL_GAMMA_N)
}

/// A figure's group: its label, vibrodem's points and LAMMPS's (x, y, y error).
type Both = (String, Vec<(f64, f64, f64)>, Vec<(f64, f64, f64)>);

/// One figure of both codes: for each key value, vibrodem's series then LAMMPS's.
fn both(
    figdir: &Path,
    name: &str,
    fig: (&str, &str, &str, bool),
    groups: &[Both],
    curves: Vec<(String, Vec<(f64, f64)>)>,
) -> Result<String> {
    let mut data = Vec::new();
    for (label, ours, theirs) in groups {
        data.push(crate::plot::Series { label: format!("vibrodem {label}"), points: ours.clone() });
        data.push(crate::plot::Series { label: format!("LAMMPS {label}"), points: theirs.clone() });
    }
    let file = format!("{name}.png");
    crate::plot::render(
        &crate::plot::Figure { title: fig.0, x_label: fig.1, y_label: fig.2, log_x: true, log_y: fig.3, data, curves },
        &figdir.join(&file),
    )?;
    Ok(format!("![{name}](figures/{file})"))
}

/// The section of the report that puts LAMMPS's verdicts and points beside vibrodem's, with a
/// figure per claim showing both codes on the same axes.
pub fn write_section(s: &mut String, p: &Profile, r: &Results, figdir: &Path) -> Result<()> {
    use std::fmt::Write as _;
    let _ = writeln!(s, "\n## LAMMPS's verdicts beside vibrodem's\n");
    let Some(twin) = &p.lammps_claims else {
        let _ = writeln!(s, "This profile has no LAMMPS twin of its bed (the standard and full profiles run it).");
        return Ok(());
    };
    let (Some(l), Some(lr)) = (r.lammps_claims.as_ref(), rows(p, r)) else {
        let _ = writeln!(s, "Not run: `vibrodem report --profile {} --only lammps_claims` (needs `lmp`).", p.name);
        return Ok(());
    };
    let ours = claims(p, r);
    let _ = writeln!(
        s,
        "Every point of the gamma_n, k_n and A sweeps run again by LAMMPS (`{}`: `pair gran/hertz/history`, \
         `wall/gran/region` on the cone and the cylinder moved as A sin(2 pi f t), the lid as `fix rigid single` free \
         along z, `fix nve/sphere` for the grains) from the same settled bed (`bed.state` as a LAMMPS data file; \
         LAMMPS starts every contact's tangential history at zero), with the same dt, steps, samples and window; \
         the vane sweep likewise (`{}`: lid and vane in one `fix rigid`, the funnel as a `region cone`). \
         LAMMPS's K, K_rot and lid height are its thermo rows; its floor collisions are the grains that touch the \
         cone and did not one step before, as the engine counts them. Each claim is judged for both codes by the \
         same function, statistic and interval. {} points, {:.0} s of LAMMPS loop time on one core (two run at \
         once); made by `vibrodem report --profile {} --only lammps_claims`.\n",
        twin.bed,
        twin.vane,
        l.gamma_sweep.len() + l.kn_sweep.len() + l.amp_sweep.len() + l.vane_sweep.len(),
        l.loop_s,
        p.name
    );
    let _ = writeln!(s, "| claim | measured (LAMMPS) | LAMMPS | vibrodem |\n|---|---|---|---|");
    for (a, b) in lr.iter().zip(&ours) {
        let _ = writeln!(s, "| {} | {} | {} | {} |", a.0, a.1, a.2, b.2);
    }
    let _ = writeln!(
        s,
        "\nPoint by point (z: the difference in units of the two block errors combined):\n\n| sweep | gamma_n | k_n | \
         A (mm) | f (Hz) | K vibrodem (J) | K LAMMPS (J) | z | K_rot vibrodem / LAMMPS | floor rate vibrodem / \
         LAMMPS (1/s) | plateau vibrodem / LAMMPS |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let pairs = [
        ("gamma_n", &r.gamma_sweep, &l.gamma_sweep),
        ("k_n", &r.kn_sweep, &l.kn_sweep),
        ("A", &r.amp_sweep, &l.amp_sweep),
    ];
    let mut zs = Vec::new();
    for (name, a, b) in pairs {
        for y in b.iter() {
            let Some(x) = a.iter().find(|x| x.index == y.index) else { continue };
            let z = (x.k_j.mean - y.k_j.mean) / x.k_j.se.hypot(y.k_j.se);
            zs.push(z);
            let yn = |v: bool| if v { "yes" } else { "no" };
            let _ = writeln!(
                s,
                "| {name} | {:.1e} | {:.1e} | {:.3} | {:.0} | {:.3e} +- {:.1e} | {:.3e} +- {:.1e} | {z:+.2} | {:.2e} / \
                 {:.2e} | {:.3e} / {:.3e} | {} / {} |",
                x.params.get("gamma_n").copied().unwrap_or(super::TYPICAL_GAMMA_N),
                x.params.get("k_n").copied().unwrap_or(6.1e7),
                x.amplitude_m * 1e3,
                x.frequency_hz,
                x.k_j.mean,
                x.k_j.se,
                y.k_j.mean,
                y.k_j.se,
                x.k_rot_j.mean,
                y.k_rot_j.mean,
                x.floor_collisions_per_s.mean,
                y.floor_collisions_per_s.mean,
                yn(x.k_plateau),
                yn(y.k_plateau)
            );
        }
    }
    let within = zs.iter().filter(|z| z.abs() < 2.0).count();
    let _ = writeln!(s, "\nK agrees within two combined errors at {within} of {} points.\n", zs.len());
    if !l.vane_sweep.is_empty() {
        let _ = writeln!(
            s,
            "Vane points (claim 5), each code one run per point:\n\n| gamma_n | f (Hz) | <Omega> vibrodem (rad/s) | \
             <Omega> LAMMPS (rad/s) | K_v vibrodem (J) | K_v LAMMPS (J) | z (K_v) | K vibrodem / LAMMPS (J) |\n\
             |---|---|---|---|---|---|---|---|"
        );
        let mut zv = Vec::new();
        for y in &l.vane_sweep {
            let Some(x) = r.vane_sweep.iter().find(|x| x.index == y.index) else { continue };
            let om = |r: &PointResult| r.vane_omega_rad_s.unwrap_or(Mean { mean: f64::NAN, se: f64::NAN });
            let kv = |r: &PointResult| (r.vane_k_v_j.unwrap_or(f64::NAN), r.vane_k_v_se.unwrap_or(f64::NAN));
            let z = (kv(x).0 - kv(y).0) / kv(x).1.hypot(kv(y).1);
            zv.push(z);
            let _ = writeln!(
                s,
                "| {:.1e} | {:.0} | {:.2e} +- {:.1e} | {:.2e} +- {:.1e} | {:.2e} +- {:.1e} | {:.2e} +- {:.1e} | {z:+.2} | \
                 {:.2e} / {:.2e} |",
                x.params.get("gamma_n").copied().unwrap_or(f64::NAN),
                x.frequency_hz,
                om(x).mean,
                om(x).se,
                om(y).mean,
                om(y).se,
                kv(x).0,
                kv(x).1,
                kv(y).0,
                kv(y).1,
                x.k_j.mean,
                y.k_j.mean
            );
        }
        let within = zv.iter().filter(|z| z.abs() < 2.0).count();
        let _ = writeln!(s, "\nK_v agrees within two combined errors at {within} of {} vane points.\n", zv.len());
    }
    // figures: K(f) by gamma_n with each code's oscillator fit (claims 1, 2, 8), K(f) by k_n
    // (claim 2), K(A) (claim 3), K_rot / K (claim 4), the floor collision rate (claim 7)
    let series = |v: &[&PointResult], x: fn(&PointResult) -> f64, y: fn(&PointResult) -> (f64, f64)| {
        v.iter().map(|r| (x(r), y(r).0, y(r).1)).collect::<Vec<_>>()
    };
    let f_of = |r: &PointResult| r.frequency_hz;
    let k_of = |r: &PointResult| (r.k_j.mean, r.k_j.se);
    let lres = as_results(l);
    let mut g_groups = Vec::new();
    let mut curves = Vec::new();
    for &gm in &p.gammas {
        let (a, b) = (group(&r.gamma_sweep, "gamma_n", gm), group(&lres.gamma_sweep, "gamma_n", gm));
        let label = format!("gamma_n {gm:.1e}");
        for (code, g) in [("vibrodem", &a), ("LAMMPS", &b)] {
            let (f, k, _) = k_series(g);
            let amp = g.first().map(|x| x.amplitude_m).unwrap_or(f64::NAN);
            if let Ok(fit) = model::fit_k_of_f(&f, &k, amp, Some(2.0 / 3.0), None) {
                let (lo, hi) = (f[0], f[f.len() - 1]);
                let c = (0..60)
                    .map(|i| lo * (hi / lo).powf(i as f64 / 59.0))
                    .map(|x| (x, model::kinetic(&fit.params, amp, x)));
                curves.push((format!("model {code} {label}"), c.collect()));
            }
        }
        g_groups.push((label, series(&a, f_of, k_of), series(&b, f_of, k_of)));
    }
    let mut figs = vec![both(
        figdir,
        &format!("{}_lammps_claims_K_vs_f", p.name),
        ("Claims 1, 2, 8: K(f) under the lid, both codes, oscillator fits (f_k free)", "f (Hz)", "K (J)", true),
        &g_groups,
        curves,
    )?];
    let k_groups: Vec<_> = p
        .k_ns
        .iter()
        .map(|&kn| {
            let (a, b) = (group(&r.kn_sweep, "k_n", kn), group(&lres.kn_sweep, "k_n", kn));
            (format!("k_n {kn:.1e}"), series(&a, f_of, k_of), series(&b, f_of, k_of))
        })
        .collect();
    figs.push(both(
        figdir,
        &format!("{}_lammps_claims_K_vs_f_kn", p.name),
        ("Claim 2: K(f) by k_n (Pa), gamma_n 2.9e7, both codes", "f (Hz)", "K (J)", true),
        &k_groups,
        Vec::new(),
    )?);
    let a_of = |r: &PointResult| r.amplitude_m * 1e3;
    let a_groups: Vec<_> = p
        .amp_freqs
        .iter()
        .map(|&fa| {
            (
                format!("{fa:.0} Hz"),
                series(&by_a(&r.amp_sweep, fa), a_of, k_of),
                series(&by_a(&lres.amp_sweep, fa), a_of, k_of),
            )
        })
        .collect();
    figs.push(both(
        figdir,
        &format!("{}_lammps_claims_K_vs_A", p.name),
        ("Claim 3: K(A) at fixed f, both codes", "A (mm)", "K (J)", true),
        &a_groups,
        Vec::new(),
    )?);
    let rot = |r: &PointResult| {
        let q = r.k_rot_j.mean / r.k_j.mean;
        (q, q * (r.k_rot_j.se / r.k_rot_j.mean).hypot(r.k_j.se / r.k_j.mean))
    };
    figs.push(both(
        figdir,
        &format!("{}_lammps_claims_Krot", p.name),
        ("Claim 4: K_rot / K, gamma_n 2.9e7, both codes", "f (Hz)", "K_rot / K", false),
        &[("".into(), series(&typical(&r.gamma_sweep), f_of, rot), series(&typical(&lres.gamma_sweep), f_of, rot))],
        Vec::new(),
    )?);
    let rate = |r: &PointResult| (r.floor_collisions_per_s.mean, r.floor_collisions_per_s.se);
    figs.push(both(
        figdir,
        &format!("{}_lammps_claims_floor_rate", p.name),
        ("Claim 7: grain-floor collision rate, gamma_n 2.9e7, both codes", "f (Hz)", "new floor contacts (1/s)", true),
        &[("".into(), series(&typical(&r.gamma_sweep), f_of, rate), series(&typical(&lres.gamma_sweep), f_of, rate))],
        Vec::new(),
    )?);
    if let Some(v) = &p.vane {
        let kv = |r: &PointResult| (r.vane_k_v_j.unwrap_or(f64::NAN), r.vane_k_v_se.unwrap_or(f64::NAN));
        let v_groups: Vec<_> = v
            .gammas
            .iter()
            .map(|&gm| {
                let (a, b) = (group(&r.vane_sweep, "gamma_n", gm), group(&lres.vane_sweep, "gamma_n", gm));
                (format!("gamma_n {gm:.1e}"), series(&a, f_of, kv), series(&b, f_of, kv))
            })
            .collect();
        figs.push(both(
            figdir,
            &format!("{}_lammps_claims_vane", p.name),
            ("Claim 5: the vane's K_v(f) under the lid, both codes", "f (Hz)", "K_v (J)", true),
            &v_groups,
            Vec::new(),
        )?);
    }
    for f in figs {
        let _ = writeln!(s, "{f}\n");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> PointResult {
        let m = Mean { mean: 1.0, se: 0.1 };
        PointResult {
            index: 3,
            params: [("f".to_string(), 200.0)].into(),
            frequency_hz: 200.0,
            amplitude_m: 2.6e-5,
            s: 1.0,
            gamma: 4.2,
            k_j: m,
            k_plateau: true,
            k_rot_j: m,
            vane_omega_rad_s: Some(m),
            vane_k_v_j: Some(1.0),
            vane_k_v_se: Some(0.1),
            floor_collisions_per_s: m,
            power_in_w: m,
            power_dissipated_w: m,
            power_sliding_w: m,
            lid_z_m: Some(m),
            lid_peaks: vec![(200.0, 1e-6)],
            tau_c_s: Some(0.01),
            s_c_m: Some(1e-4),
            v_xy_m_s: Some(0.01),
            samples: 10,
            window_s: 0.1,
            msd: vec![(0.001, 1e-9)],
        }
    }

    #[test]
    fn lammps_rows_in_the_window_replace_the_points_observables() {
        let (every, transient, window) = (370u64, 745u64, 370 * 40);
        let interval_s = every as f64 * 2.7e-6;
        // rows outside (transient, transient + window] carry values that would show
        let rows: Vec<Thermo> = (0..50u64)
            .map(|i| {
                let inside = i * every > transient && i * every <= transient + window;
                Thermo {
                    step: i * every,
                    k_j: if inside { 1e-5 * (1 + i % 3) as f64 } else { 1.0 },
                    k_rot_j: if inside { 2e-6 } else { 1.0 },
                    omega_rad_s: Some(if inside { 1.0 + 0.1 * if i % 2 == 0 { 1.0 } else { -1.0 } } else { 99.0 }),
                    z_lid_m: Some(if inside { 0.033 } else { 1.0 }),
                    new_floor: Some(if inside { 10.0 } else { 1e6 }),
                }
            })
            .collect();
        let inertia = 3.53e-7;
        let r = lammps_point(&base(), &rows, (transient, window), interval_s, inertia).unwrap();
        assert_eq!(r.samples, 40);
        let want_k: f64 = (3..43).map(|i| 1e-5 * (1 + i % 3) as f64).sum::<f64>() / 40.0;
        assert!((r.k_j.mean / want_k - 1.0).abs() < 1e-12, "{} vs {want_k}", r.k_j.mean);
        assert!((r.k_rot_j.mean / 2e-6 - 1.0).abs() < 1e-12);
        assert!((r.floor_collisions_per_s.mean * interval_s / 10.0 - 1.0).abs() < 1e-12);
        assert!((r.lid_z_m.unwrap().mean - 0.033).abs() < 1e-15);
        // K_v = I (<Omega^2> - <Omega>^2) / 2 with Omega = 1 +- 0.1 half the time each
        assert!((r.vane_omega_rad_s.unwrap().mean - 1.0).abs() < 1e-12);
        assert!((r.vane_k_v_j.unwrap() / (0.5 * inertia * 0.01) - 1.0).abs() < 1e-9);
        // what LAMMPS does not report is cleared, what the point is stays
        assert!(r.power_in_w.mean.is_nan() && r.tau_c_s.is_none() && r.msd.is_empty() && r.lid_peaks.is_empty());
        assert_eq!((r.index, r.frequency_hz, r.gamma), (3, 200.0, 4.2));
        // a bed input without a vane or a floor count: none and NaN, not the vibrodem values
        let plain: Vec<Thermo> =
            rows.iter().map(|x| Thermo { omega_rad_s: None, new_floor: None, z_lid_m: None, ..*x }).collect();
        let r = lammps_point(&base(), &plain, (transient, window), interval_s, inertia).unwrap();
        assert!(r.vane_omega_rad_s.is_none() && r.vane_k_v_j.is_none() && r.lid_z_m.is_none());
        assert!(r.floor_collisions_per_s.mean.is_nan());
        assert!(lammps_point(&base(), &rows[..5], (transient, window), interval_s, inertia).is_err(), "too few rows");
    }
}
