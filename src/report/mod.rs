//! `vibrodem report`: runs the paper's sweeps, fits, draws, and writes the profile's report
//! (docs/reproduction-quick.md, docs/reproduction.md, docs/reproduction-full.md) with a table
//! of the claims of PHYSICS.md §5 and whether each holds. `--quick` uses the half-size bed of
//! scenarios/quick/lid.toml, fewer points and shorter windows (each reduction is stated in the
//! report); the full profile is the paper's bed and run lengths, for a GPU.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Context, Result};

use crate::gpu::Gpu;
use crate::model;
use crate::observe::analysis::{self, Mean};
use crate::state::State;
use crate::sweep::{self, Axis, PointResult, SweepInput};
use crate::verdict::{self, Interval, Verdict};

pub mod lammps_claims;
pub mod vane_lammps;
pub mod windows;

pub use vane_lammps::{run_vane_lammps, write_vane_lammps, VaneEnsembles};

pub struct Profile {
    pub name: &'static str,
    pub scenario: &'static str,
    pub freqs: Vec<f64>,
    pub gammas: Vec<f64>,
    pub k_ns: Vec<f64>,
    /// The frequencies of the k_n sweep (the standard profile runs only those around the peak)
    pub kn_freqs: Vec<f64>,
    pub amps: Vec<f64>,
    pub amp_freqs: Vec<f64>,
    pub set: Vec<String>,
    pub notes: Vec<String>,
    /// The vane sweep that judges claim 5; None where the profile has none
    pub vane: Option<VaneSweep>,
    /// K(f) of the bed without lid in both codes; None where the profile has none
    pub lammps: Option<LammpsTwin>,
    /// The vane against LAMMPS `fix rigid`, ensembles of perturbed runs; None where the profile has none
    pub vane_lammps: Option<VaneTwin>,
    /// The LAMMPS twin of `scenario` (the bed with its lid as `fix rigid`) that reruns the gamma_n,
    /// k_n and A sweeps for LAMMPS's verdicts; None where the profile has none
    pub lammps_claims: Option<lammps_claims::ClaimsTwin>,
    /// The points without a plateau rerun with a longer window, and claim 6's cage study; None
    /// where the profile has none
    pub windows: Option<windows::WindowStudy>,
    /// Steps between a batch's checkpoints: a multiple of the 20,000-step chunks a sweep advances
    /// by, so that checkpoints add no stop and move no number; a killed batch loses at most this
    pub checkpoint_every: u64,
}

/// <Omega> of the torque-driven vane in a vibrated bed, over an ensemble of runs per code from the
/// same packing, each run's torque changed by k `perturb` (k = 0..runs), so that the chaotic runs
/// part (a vane-stirred bed has long-lived states: single runs need not agree).
pub struct VaneTwin {
    pub scenario: &'static str,
    pub input: &'static str,
    pub runs: usize,
    pub perturb: f64,
    /// one ensemble per code at each frequency
    pub frequencies_hz: Vec<f64>,
    /// frequencies where vibrodem's ensemble is run a second time from the packing with its
    /// tangential histories at zero, LAMMPS's initial condition (a data file carries none)
    pub fresh_histories_hz: Vec<f64>,
    pub set: Vec<String>,
}

/// K against f of the paper's bed without lid, run by vibrodem and by LAMMPS from the same
/// packing with the same law, drive, steps and samples (`input` is the LAMMPS twin).
pub struct LammpsTwin {
    pub scenario: &'static str,
    pub input: &'static str,
    pub freqs: Vec<f64>,
    /// The twin's transient and window (`sweep.*` keys), for both codes
    pub set: Vec<String>,
}

/// K_v and <Omega> against f for a few gamma_n, on the bed with lid and vane.
pub struct VaneSweep {
    pub scenario: &'static str,
    pub freqs: Vec<f64>,
    pub gammas: Vec<f64>,
}

/// The sweeps of a report by name, in the order it runs them (`vibrodem report --only NAME`).
pub const PARTS: [&str; 8] = ["gamma_n", "k_n", "A", "vane", "lammps", "vane_lammps", "lammps_claims", "windows"];

/// The report's profiles by name (`vibrodem report --profile NAME`).
pub const PROFILES: [&str; 3] = ["quick", "standard", "full"];

/// Where a profile's report goes unless `--out` says otherwise: each profile its own file.
pub fn default_out(profile: &str) -> &'static str {
    match profile {
        "quick" => "docs/reproduction-quick.md",
        "standard" => "docs/reproduction.md",
        _ => "docs/reproduction-full.md",
    }
}

/// The profile a report file was written from (its first line, `# Reproduction report (NAME
/// profile)`), if it is one.
pub fn report_profile(path: &Path) -> Option<&'static str> {
    let text = std::fs::read_to_string(path).ok()?;
    let first = text.lines().next()?;
    let name = first.strip_prefix("# Reproduction report (")?.strip_suffix(" profile)")?;
    PROFILES.iter().copied().find(|p| *p == name)
}

/// Refuses to overwrite a report written from a longer profile (PROFILES runs from the shortest
/// to the longest) unless `force`: a quick report must not replace the standard one, which took
/// hours. Bad input, named in the message with the way out.
pub fn check_destination(profile: &str, dest: &Path, force: bool) -> Result<()> {
    let rank = |p: &str| PROFILES.iter().position(|x| *x == p).unwrap_or(0);
    match report_profile(dest) {
        Some(there) if rank(there) > rank(profile) && !force => Err(crate::error::bad_input(anyhow!(
            "{} holds the report of the {there} profile, longer than {profile}: the {profile} report would \
             overwrite it. Write it elsewhere with --out FILE (its own file is {}), or pass --force to overwrite",
            dest.display(),
            default_out(profile)
        ))),
        _ => Ok(()),
    }
}

/// A profile by name: `quick` (half-size bed, minutes on a CPU adapter), `standard` (the paper's
/// bed and lid, fewer points, windows long enough for the block-error plateau: hours on a CPU
/// adapter), `full` (the paper's lengths, for a GPU).
pub fn profile(name: &str) -> Result<Profile> {
    let logspace =
        |a: f64, b: f64, n: usize| (0..n).map(|k| a * (b / a).powf(k as f64 / (n - 1) as f64)).collect::<Vec<_>>();
    match name {
        "quick" => Ok(Profile {
            name: "quick",
            scenario: "scenarios/quick/lid.toml",
            freqs: logspace(25.0, 1000.0, 8),
            gammas: vec![2.9e6, 2.9e7, 2.9e8],
            k_ns: vec![3.0e7, 1.2e8],
            kn_freqs: logspace(25.0, 1000.0, 8),
            amps: vec![1.4e-5, 2.6e-5, 5.3e-5],
            amp_freqs: vec![200.0, 800.0],
            set: vec!["sweep.transient_s=0.03".into(), "sweep.window_s=0.08".into()],
            notes: vec![
                "bed: half the paper's diameter (45 mm), 650 grains instead of 2600, lid 54.5 g instead of 218 g \
                 (the same bed height and lid pressure); no vane"
                    .into(),
                "each point: 0.03 s transient, 0.08 s average (the paper: 3e7 steps, 78 s)".into(),
                "f: 8 points 25..1000 Hz (log); gamma_n: 2.9e6, 2.9e7, 2.9e8; k_n: 3e7, 1.2e8 (at gamma_n = 2.9e7); \
                 A: 0.014, 0.026, 0.053 mm at 200 and 800 Hz"
                    .into(),
            ],
            vane: None,
            lammps: None,
            vane_lammps: None,
            lammps_claims: None,
            windows: None,
            checkpoint_every: 20_000,
        }),
        "standard" => Ok(Profile {
            name: "standard",
            scenario: "scenarios/paper/lid.toml",
            freqs: logspace(50.0, 1000.0, 6),
            gammas: vec![2.9e6, 2.9e7, 2.9e8],
            k_ns: vec![3.0e7, 1.2e8],
            kn_freqs: logspace(50.0, 1000.0, 6)[2..].to_vec(),
            amps: vec![1.4e-5, 2.6e-5, 5.3e-5],
            amp_freqs: vec![200.0, 600.0],
            set: vec!["sweep.transient_s=0.03".into(), "sweep.window_s=0.15".into()],
            notes: vec![
                "the paper's bed (2600 grains in the 90 mm cone, lid 218 g) and vane (scenarios/paper/lid_vane.toml)"
                    .into(),
                "each point: 0.03 s transient, 0.15 s average (the paper: 3e7 steps, 78 s); the points table says \
                 where K's block error reached its plateau"
                    .into(),
                "f: 6 points 50..1000 Hz (log); gamma_n: 2.9e6, 2.9e7, 2.9e8; k_n: 3e7, 1.2e8 at gamma_n = 2.9e7 \
                 and the 4 frequencies from 166 Hz up (the peak's range); A: 0.014, 0.026, 0.053 mm at 200 and \
                 600 Hz; vane: 9 frequencies 40..1000 Hz (3 below 0.8 f_1, 3 between f_1 and K_v's peak) at \
                 gamma_n = 2.9e6 and 2.9e7"
                    .into(),
                "LAMMPS side by side: the bed without lid (scenarios/paper/no_lid.toml and benches/lammps/cone2600.in), \
                 the same 6 frequencies and windows"
                    .into(),
                "50 points of 66,981 steps (dt = 2.7e-6 s): 3.3e6 replica-steps of the bed with lid and vane; on \
                 2026-12-24 (ce3f69b, a 2-core lavapipe shared with builds and tests) the gamma_n sweep (18 points, \
                 batches of 16 and 2) took 37 minutes, k_n and A (14 points) about 20, the vane (18 points) 19: \
                 about 1.3 hours in all; the LAMMPS comparison (6 points in each code) 5 minutes more"
                    .into(),
                "LAMMPS's verdicts (`--only lammps_claims`): the 50 points again in LAMMPS, two at a time, 14 minutes \
                 (1649 s of loop time on one core, 2026-12-24, 7fae98d); the vane ensembles (`--only vane_lammps`, 16 \
                 runs per code at 70, 100 and 200 Hz): about 12 minutes per frequency, and 8 more for each history-free \
                 rerun of vibrodem's ensemble (70 and 200 Hz); the window study (`--only windows`): the cage study's \
                 runs about 20 minutes, each point rerun with a 0.6 s window about 5"
                    .into(),
            ],
            vane: Some(VaneSweep {
                scenario: "scenarios/paper/lid_vane.toml",
                // 3 points below 0.8 f_1 (78 Hz at A = 0.026 mm), 3 between f_1 = 98 Hz and K_v's
                // peak, 3 on its way down
                freqs: vec![40.0, 55.0, 70.0, 110.0, 150.0, 200.0, 300.0, 500.0, 1000.0],
                gammas: vec![2.9e6, 2.9e7],
            }),
            lammps: Some(LammpsTwin {
                scenario: "scenarios/paper/no_lid.toml",
                input: "benches/lammps/cone2600.in",
                freqs: logspace(50.0, 1000.0, 6),
                set: vec!["sweep.transient_s=0.03".into(), "sweep.window_s=0.15".into()],
            }),
            vane_lammps: Some(VaneTwin {
                scenario: "scenarios/bench/vane2600.toml",
                input: "benches/lammps/vane2600.in",
                runs: 16,
                perturb: 1e-4,
                // below f_1 = 98 Hz (0.71 f_1), next to it, and the peak's range
                frequencies_hz: vec![70.0, 100.0, 200.0],
                // where K_v differed between the codes by more than 3 errors (8% at 70 Hz, 12% at
                // 200 Hz): below f_1 the bed hardly moves and its contacts keep the settling history
                fresh_histories_hz: vec![70.0, 200.0],
                set: vec!["sweep.transient_s=0.05".into(), "sweep.window_s=0.15".into()],
            }),
            lammps_claims: Some(lammps_claims::ClaimsTwin {
                bed: "benches/lammps/lid2600.in",
                vane: "benches/lammps/lid_vane2600.in",
            }),
            windows: Some(windows::WindowStudy {
                long_window_s: 0.6,
                cage: Some(windows::CageStudy {
                    fine_every: 37,
                    fine_window_s: 0.05,
                    // the points with Gamma > 1
                    fine_freqs: logspace(50.0, 1000.0, 6)[2..].to_vec(),
                    windows: vec![(0.5, vec![logspace(50.0, 1000.0, 6)[3], 1000.0]), (1.0, vec![logspace(50.0, 1000.0, 6)[3]])],
                }),
            }),
            checkpoint_every: 20_000,
        }),
        "full" => Ok(Profile {
            name: "full",
            scenario: "scenarios/paper/lid.toml",
            freqs: logspace(20.0, 1000.0, 16),
            gammas: vec![2.9e5, 2.9e6, 2.9e7, 2.9e8],
            k_ns: vec![3.0e7, 6.1e7, 1.2e8],
            kn_freqs: logspace(20.0, 1000.0, 16),
            amps: vec![1.4e-5, 2.6e-5, 3.9e-5, 5.3e-5],
            amp_freqs: vec![200.0, 400.0, 800.0],
            set: vec!["sweep.transient_s=2.0".into(), "sweep.window_s=78.0".into()],
            notes: vec![
                "the paper's bed (2600 grains, lid 218 g), 2 s transient, 78 s average".into(),
                "vane: scenarios/paper/lid_vane.toml, 16 frequencies 20..1000 Hz at gamma_n = 2.9e6 and 2.9e7".into(),
                "LAMMPS side by side: the bed without lid, 16 frequencies, 0.5 s transient, 2 s average".into(),
            ],
            vane: Some(VaneSweep {
                scenario: "scenarios/paper/lid_vane.toml",
                freqs: logspace(20.0, 1000.0, 16),
                gammas: vec![2.9e6, 2.9e7],
            }),
            lammps: Some(LammpsTwin {
                scenario: "scenarios/paper/no_lid.toml",
                input: "benches/lammps/cone2600.in",
                freqs: logspace(20.0, 1000.0, 16),
                // LAMMPS on one core: 2.5 s per point is about 5 minutes
                set: vec!["sweep.transient_s=0.5".into(), "sweep.window_s=2.0".into()],
            }),
            vane_lammps: Some(VaneTwin {
                scenario: "scenarios/bench/vane2600.toml",
                input: "benches/lammps/vane2600.in",
                runs: 4,
                perturb: 1e-4,
                frequencies_hz: vec![200.0],
                fresh_histories_hz: Vec::new(),
                set: vec!["sweep.transient_s=0.05".into(), "sweep.window_s=0.15".into()],
            }),
            lammps_claims: Some(lammps_claims::ClaimsTwin {
                bed: "benches/lammps/lid2600.in",
                vane: "benches/lammps/lid_vane2600.in",
            }),
            windows: None,
            checkpoint_every: 100_000,
        }),
        _ => Err(crate::error::bad_input(anyhow::anyhow!(
            "report: no profile `{name}` (valid: {})",
            PROFILES.join(", ")
        ))),
    }
}

/// Everything the claims are judged on.
pub struct Results {
    pub gamma_sweep: Vec<PointResult>,
    pub kn_sweep: Vec<PointResult>,
    pub amp_sweep: Vec<PointResult>,
    /// empty where the profile has no vane sweep
    pub vane_sweep: Vec<PointResult>,
    /// empty where the profile has no LAMMPS comparison
    pub lammps: Vec<TwinPoint>,
    /// One per frequency of the vane comparison that has run (empty where none has)
    pub vane_lammps: Vec<VaneEnsembles>,
    /// The bed sweeps as LAMMPS ran them; None where none has run
    pub lammps_claims: Option<lammps_claims::LammpsSweeps>,
    /// The window study; None where the profile has none or none has run
    pub windows: Option<windows::Windows>,
    pub fits: String,
    /// wall time of the invocation that ran the sweeps; None when it only read finished ones
    pub seconds: Option<f64>,
}

impl Results {
    /// The four sweeps' points alone, as the claims read them (no comparisons, fits or timing):
    /// LAMMPS's points, a window study's substitutions, synthetic beds in tests.
    pub fn of_sweeps(
        gamma_sweep: Vec<PointResult>,
        kn_sweep: Vec<PointResult>,
        amp_sweep: Vec<PointResult>,
        vane_sweep: Vec<PointResult>,
    ) -> Results {
        Results {
            gamma_sweep,
            kn_sweep,
            amp_sweep,
            vane_sweep,
            lammps: Vec::new(),
            vane_lammps: Vec::new(),
            lammps_claims: None,
            windows: None,
            fits: String::new(),
            seconds: None,
        }
    }
}

pub(crate) fn run_sweep(
    gpu: &Gpu,
    origin: &str,
    set: &[String],
    axes: &[Axis],
    state: &State,
    out: &Path,
    checkpoint_every: u64,
) -> Result<Vec<PointResult>> {
    let text = std::fs::read_to_string(origin).with_context(|| format!("cannot read {origin}"))?;
    let base = Path::new(origin).parent().unwrap_or(Path::new(".")).to_path_buf();
    sweep::run(
        gpu,
        &SweepInput {
            text: &text,
            origin,
            base_dir: &base,
            set,
            axes,
            state: Some(state),
            state_path: None,
            out_dir: out,
            batch: None,
            checkpoint_every: Some(checkpoint_every),
            shard: None,
            adapter: "",
            progress: true,
            snapshots: None,
        },
    )
}

/// The settled state of `scenario` in `path`, prepared there first if missing.
pub(crate) fn settled(gpu: &Gpu, scenario: &str, set: &[String], path: &Path) -> Result<State> {
    if !path.exists() {
        let scene = crate::scenario::load_file(Path::new(scenario), set)?;
        crate::prepare::prepare(gpu, &scene, path, true)?;
    }
    State::load(path)
}

/// Runs (or resumes, or just reads back when finished) one sweep of the report, in
/// `work/<part>`; a killed run continues from its checkpoints, so a long profile runs in chunks.
pub fn run_part(gpu: &Gpu, p: &Profile, work: &Path, part: &str) -> Result<Vec<PointResult>> {
    std::fs::create_dir_all(work)?;
    let ax = |k: &str, v: &[f64]| Axis { key: k.into(), values: v.to_vec() };
    let (scenario, axes) = match part {
        "gamma_n" => (p.scenario, vec![ax("gamma_n", &p.gammas), ax("f", &p.freqs)]),
        "k_n" => (p.scenario, vec![ax("k_n", &p.k_ns), ax("f", &p.kn_freqs)]),
        "A" => (p.scenario, vec![ax("f", &p.amp_freqs), ax("A", &p.amps)]),
        "vane" => match &p.vane {
            Some(v) => (v.scenario, vec![ax("gamma_n", &v.gammas), ax("f", &v.freqs)]),
            None => return Ok(Vec::new()),
        },
        "lammps" | "vane_lammps" | "lammps_claims" | "windows" => {
            anyhow::bail!("report: the LAMMPS comparisons run by run_lammps, run_vane_lammps and lammps_claims::run")
        }
        _ => anyhow::bail!("report --only: `{part}` is not a sweep of the report (valid: {})", PARTS.join(", ")),
    };
    let state_file = if part == "vane" { "vane.state" } else { "bed.state" };
    let state = settled(gpu, scenario, &p.set, &work.join(state_file))?;
    run_sweep(gpu, scenario, &p.set, &axes, &state, &work.join(part), p.checkpoint_every)
}

/// One frequency of the LAMMPS comparison: K (J) in each code, with block errors and plateaus.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TwinPoint {
    pub frequency_hz: f64,
    pub gamma: f64,
    pub vibrodem_k_j: Mean,
    pub vibrodem_plateau: bool,
    pub lammps_k_j: Mean,
    pub lammps_plateau: bool,
    pub lammps_k_rot_j: f64,
    pub vibrodem_k_rot_j: f64,
    /// LAMMPS's loop time for the point on one rank (s)
    pub lammps_loop_s: f64,
}

impl TwinPoint {
    /// (K_vibrodem - K_LAMMPS) in units of their combined standard error
    pub fn z(&self) -> f64 {
        (self.vibrodem_k_j.mean - self.lammps_k_j.mean) / self.vibrodem_k_j.se.hypot(self.lammps_k_j.se)
    }
}

/// Runs (or reads back) the LAMMPS comparison of the profile in `work/lammps`: the bed without
/// lid prepared once, swept in f by vibrodem, and each f run by `lmp` from the same packing
/// (data file from the prepared state) for the same steps; LAMMPS's thermo K sampled at the
/// engine's sample interval is reduced by the same block averaging, over the same window.
pub fn run_lammps(gpu: &Gpu, p: &Profile, work: &Path) -> Result<Vec<TwinPoint>> {
    let Some(t) = &p.lammps else { return Ok(Vec::new()) };
    let dir = work.join("lammps");
    let done = dir.join("k_of_f.json");
    if done.exists() {
        let v: Vec<TwinPoint> = serde_json::from_slice(&std::fs::read(&done)?)
            .with_context(|| format!("cannot read {}", done.display()))?;
        if v.len() == t.freqs.len() {
            return Ok(v);
        }
    }
    let lmp = crate::lammps::binary().ok_or_else(|| {
        anyhow::anyhow!(
            "report: the LAMMPS comparison needs LAMMPS: apt-get install -y lammps (binary `lmp`, or set LMP=path)"
        )
    })?;
    std::fs::create_dir_all(&dir)?;
    let state = settled(gpu, t.scenario, &t.set, &work.join("no_lid.state"))?;
    let ax = Axis { key: "f".into(), values: t.freqs.clone() };
    let ours = run_sweep(
        gpu,
        t.scenario,
        &t.set,
        std::slice::from_ref(&ax),
        &state,
        &dir.join("vibrodem"),
        p.checkpoint_every,
    )?;
    let scene = crate::scenario::load_file(Path::new(t.scenario), &t.set)?;
    let file: crate::scenario::schema::ScenarioFile = toml::from_str(&scene.resolved)?;
    let plan = sweep::plan(&file, t.scenario)?;
    let every = scene.sample_every;
    let transient = (plan.transient_s / scene.dt_s).round() as u64;
    let window = ((plan.window_s / scene.dt_s).round() as u64).div_ceil(every) * every;
    let data = dir.join("packing.data");
    crate::files::write_atomic(
        &data,
        crate::lammps::data_file(&crate::lammps::grain_atoms(&state), scene.domain_lo_m, scene.domain_hi_m)?.as_bytes(),
    )?;
    let amp = scene.walls.iter().find_map(|w| w.motion).map(|m| m.amplitude_m).unwrap_or(0.0);
    let gamma_n = scene.pairs[0].gamma_n;
    let mut out = Vec::new();
    for (i, &f) in t.freqs.iter().enumerate() {
        let r = ours
            .iter()
            .find(|x| (x.frequency_hz / f - 1.0).abs() < 1e-9)
            .ok_or_else(|| anyhow::anyhow!("report: the vibrodem sweep in {} has no point at {f} Hz", dir.display()))?;
        let log = dir.join(format!("lammps_p{i:04}.log"));
        eprintln!("LAMMPS: {f:.1} Hz, {} steps ({})", transient + window, log.display());
        let run = crate::lammps::run(
            &lmp,
            Path::new(t.input),
            &[
                ("data", data.display().to_string()),
                ("steps", (transient + window).to_string()),
                ("drive", "sine".into()),
                ("freq", format!("{f:?}")),
                ("A", format!("{amp:?}")),
                ("gn", format!("{gamma_n:?}")),
                ("every", every.to_string()),
            ],
            &log,
        )?;
        let k: Vec<f64> = run.rows.iter().filter(|x| x.step > transient).map(|x| x.k_j).collect();
        let kr: Vec<f64> = run.rows.iter().filter(|x| x.step > transient).map(|x| x.k_rot_j).collect();
        out.push(TwinPoint {
            frequency_hz: f,
            gamma: r.gamma,
            vibrodem_k_j: r.k_j,
            vibrodem_plateau: r.k_plateau,
            lammps_k_j: analysis::block_mean(&k),
            lammps_plateau: analysis::block_plateau(&k),
            lammps_k_rot_j: kr.iter().sum::<f64>() / kr.len().max(1) as f64,
            vibrodem_k_rot_j: r.k_rot_j.mean,
            lammps_loop_s: run.loop_s,
        });
    }
    crate::files::write_atomic(&done, &serde_json::to_vec_pretty(&out)?)?;
    Ok(out)
}

/// The results of the sweeps finished so far in `work`, running nothing (`report --no-run`): a
/// claim whose sweep has not finished is reported as not judged. Figures are drawn for the
/// complete sweeps.
pub fn finished(p: &Profile, work: &Path) -> Result<Results> {
    let part = |d: &str| sweep::finished_points(&work.join(d));
    let (gamma_sweep, kn_sweep, amp_sweep, vane_sweep) = (part("gamma_n")?, part("k_n")?, part("A")?, part("vane")?);
    let lammps_file = work.join("lammps").join("k_of_f.json");
    let lammps: Vec<TwinPoint> = match std::fs::read(&lammps_file) {
        Ok(b) if p.lammps.is_some() => {
            serde_json::from_slice(&b).with_context(|| format!("cannot read {}", lammps_file.display()))?
        }
        _ => Vec::new(),
    };
    let vane_lammps = vane_lammps::finished(p, work)?;
    let gamma_csv = work.join("gamma_n").join("points.csv");
    let fits = if gamma_csv.exists() {
        // f_k held at the paper's value, then free (fit.json keeps the latter)
        model::fit_points_csv(&gamma_csv, Some(2.0 / 3.0), Some(PAPER_FK_HZ))?
            + &model::fit_points_csv(&gamma_csv, Some(2.0 / 3.0), None)?
    } else {
        String::new()
    };
    for d in ["gamma_n", "k_n", "A", "vane"] {
        if work.join(d).join("points.json").exists() {
            crate::plot::plot_dir(&work.join(d))?;
        }
    }
    let lammps_claims = match p.lammps_claims {
        Some(_) => lammps_claims::finished([&gamma_sweep, &kn_sweep, &amp_sweep, &vane_sweep], work)?,
        None => None,
    };
    let mut r = Results {
        gamma_sweep,
        kn_sweep,
        amp_sweep,
        vane_sweep,
        lammps,
        vane_lammps,
        lammps_claims,
        windows: None,
        fits,
        seconds: None,
    };
    r.windows = windows::finished(p, work, &r)?;
    Ok(r)
}

pub fn run(gpu: &Gpu, p: &Profile, work: &Path) -> Result<Results> {
    let t0 = Instant::now();
    for part in ["gamma_n", "k_n", "A", "vane"] {
        run_part(gpu, p, work, part)?;
    }
    run_lammps(gpu, p, work)?;
    run_vane_lammps(gpu, p, work)?;
    lammps_claims::run(gpu, p, work)?;
    windows::run(gpu, p, work)?;
    // every sweep is finished now: the report reads them back as `--no-run` does
    let mut r = finished(p, work)?;
    r.seconds = Some(t0.elapsed().as_secs_f64());
    Ok(r)
}

fn group<'a>(rs: &'a [PointResult], key: &str, v: f64) -> Vec<&'a PointResult> {
    let mut g: Vec<&PointResult> =
        rs.iter().filter(|r| r.params.get(key).map(|x| (x / v - 1.0).abs() < 1e-9).unwrap_or(false)).collect();
    g.sort_by(|a, b| a.frequency_hz.partial_cmp(&b.frequency_hz).unwrap());
    g
}

/// Frequencies, K means and K errors of a group sorted by f.
fn k_series(g: &[&PointResult]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    (
        g.iter().map(|r| r.frequency_hz).collect(),
        g.iter().map(|r| r.k_j.mean).collect(),
        g.iter().map(|r| r.k_j.se).collect(),
    )
}

fn peak_of(f: &[f64], k: &[f64]) -> f64 {
    model::measured_peak_hz(f, k).unwrap_or(f64::NAN)
}

/// ">= " or "<= " where the largest K of the group is at the last or first frequency (the peak is
/// then at or beyond the sweep's edge), else "".
fn edge_mark(g: &[&PointResult]) -> &'static str {
    let (_, k, _) = k_series(g);
    match (0..k.len()).max_by(|&a, &b| k[a].total_cmp(&k[b])) {
        Some(0) => "<= ",
        Some(i) if i + 1 == k.len() => ">= ",
        _ => "",
    }
}

/// The measured peak frequency of a group, with its bootstrap interval.
fn peak_interval(g: &[&PointResult], seed: u64) -> Interval {
    let (f, k, se) = k_series(g);
    verdict::bootstrap(&k, &se, seed, |kk| peak_of(&f, kk))
}

/// Several groups drawn together: their K means and errors end to end, and where each starts.
struct Joint {
    f: Vec<Vec<f64>>,
    mean: Vec<f64>,
    se: Vec<f64>,
}

impl Joint {
    fn new(groups: &[Vec<&PointResult>]) -> Joint {
        let mut j = Joint { f: Vec::new(), mean: Vec::new(), se: Vec::new() };
        for g in groups {
            let (f, k, se) = k_series(g);
            j.f.push(f);
            j.mean.extend(k);
            j.se.extend(se);
        }
        j
    }

    /// Each group's slice of a draw.
    fn split<'a>(&self, y: &'a [f64]) -> Vec<&'a [f64]> {
        let mut out = Vec::new();
        let mut at = 0;
        for f in &self.f {
            out.push(&y[at..at + f.len()]);
            at += f.len();
        }
        out
    }

    /// How ln(peak f) moves with ln(key) across the groups.
    fn peak_slope(&self, keys: &[f64], seed: u64) -> Interval {
        verdict::bootstrap(&self.mean, &self.se, seed, |y| {
            let peaks: Vec<f64> = self.split(y).iter().zip(&self.f).map(|(k, f)| peak_of(f, k)).collect();
            verdict::loglog_slope(keys, &peaks, None)
        })
    }
}

/// Points in the fluidised range, Gamma > 1: below it the bed does not leave the floor.
fn fluidised<'a>(g: &[&'a PointResult]) -> Vec<&'a PointResult> {
    g.iter().copied().filter(|r| r.gamma > 1.0).collect()
}

/// The frequency above the peak where y falls to half its maximum (interpolated in ln f); NaN
/// if it never does within the sweep.
fn half_max_above_peak(f: &[f64], y: &[f64]) -> f64 {
    let i = (0..y.len()).max_by(|&a, &b| y[a].total_cmp(&y[b])).unwrap_or(0);
    let half = 0.5 * y[i];
    for j in i + 1..y.len() {
        if y[j] <= half {
            let t = (y[j - 1] - half) / (y[j - 1] - y[j]);
            return (f[j - 1].ln() + t * (f[j].ln() - f[j - 1].ln())).exp();
        }
    }
    f64::NAN
}

/// The claims of PHYSICS.md §5, in order.
pub const TITLES: [&str; 8] = [
    "1. K(f) at fixed A rises, peaks, falls",
    "2. the peak moves to lower f as gamma_n grows; k_n does not move it, only scales K",
    "3. at fixed f, K grows monotonically with A",
    "4. K_rot << K, with the same shape",
    "5. vane: K_v ~ 0 below f_1, peaks, decays; f_2 ruled by gamma_n",
    "6. tau_c ~ f^-0.67; S_c non-monotonic; S_c / tau_c tracks sqrt(K)",
    "7. the grain-floor collision rate grows almost linearly with f",
    "8. the driven-damped oscillator fits K(f) and its peak",
];

/// Claim 5, the vane: for each gamma_n, K_v below f_1 = sqrt(g / A) / (2 pi) stays under a tenth of
/// its maximum, K_v has an interior peak, and falls to half its maximum at f_2 above it; f_2
/// moves with gamma_n (by more than 10% between the extreme gamma_n).
fn claim_vane(p: &Profile, r: &Results) -> Row {
    let claim = TITLES[4].to_string();
    let Some(v) = &p.vane else {
        return (
            claim,
            "this profile cannot judge it: it has no vane (the standard and full profiles sweep scenarios/paper/lid_vane.toml)"
                .into(),
            "not judged".into(),
        );
    };
    let groups: Vec<Vec<&PointResult>> = v.gammas.iter().map(|&x| group(&r.vane_sweep, "gamma_n", x)).collect();
    if groups.iter().any(|g| g.len() < 3 || g.iter().any(|x| x.vane_k_v_j.is_none())) {
        return (claim, "the vane sweep has not run (vibrodem report --only vane)".into(), "not judged".into());
    }
    let mut verdict = Verdict::Holds;
    let mut txt = Vec::new();
    let mut f2s = Vec::new();
    let mut all = (Vec::new(), Vec::new());
    for (j, (gm, g)) in v.gammas.iter().zip(&groups).enumerate() {
        let f: Vec<f64> = g.iter().map(|x| x.frequency_hz).collect();
        let kv: Vec<f64> = g.iter().map(|x| x.vane_k_v_j.unwrap_or(f64::NAN)).collect();
        let se: Vec<f64> = g.iter().map(|x| x.vane_k_v_se.unwrap_or(0.0)).collect();
        let amp = g[0].amplitude_m;
        let f1 = f1_hz(amp);
        let n = kv.len();
        // the quiet range is f < 0.8 f_1, not f < f_1: the vane is held by friction whose normal
        // load swings as (1 - Gamma sin wt) of the static one, so it slips once per period where
        // Gamma approaches 1, before the bed leaves the floor (Gamma = 0.87 at 0.93 f_1: the load
        // falls to 13%)
        let below: Vec<usize> = (0..n).filter(|&i| f[i] < QUIET_BELOW * f1).collect();
        let quiet = verdict::bootstrap(&kv, &se, 50 + j as u64, |y| {
            let m = y.iter().cloned().fold(f64::MIN, f64::max);
            below.iter().map(|&i| y[i]).fold(f64::MIN, f64::max) / m
        });
        let peaked = verdict::bootstrap(&kv, &se, 60 + j as u64, |y| {
            y[1..n - 1].iter().cloned().fold(f64::MIN, f64::max) - y[0].max(y[n - 1])
        });
        let f2 = verdict::bootstrap(&kv, &se, 70 + j as u64, |y| half_max_above_peak(&f, y));
        let v_quiet = if below.len() < 3 { Verdict::NotResolved } else { quiet.below(0.1) };
        verdict = verdict.and(v_quiet).and(peaked.above(0.0)).and(f2.within(0.0, f64::MAX));
        // K_v that stays above half its maximum to the sweep's end has no f_2 inside it
        let f2_txt = if f2.value.is_finite() {
            format!("{} Hz", f2.show(3))
        } else {
            format!("beyond {:.0} Hz (K_v stays above half its maximum to the end of the sweep)", f[n - 1])
        };
        txt.push(format!(
            "gamma_n {gm:.1e}: f_1 = {f1:.0} Hz, largest K_v below 0.8 f_1 ({} points) / max K_v = {} (criterion: < \
             0.1), peak excess {} J (> 0), f_2 = {f2_txt}",
            below.len(),
            if below.len() < 3 { "- (3 points below 0.8 f_1 needed)".to_string() } else { quiet.show(2) },
            peaked.show(2),
        ));
        f2s.push(f2);
        all.0.extend(kv);
        all.1.extend(se);
    }
    // f_2 moves with gamma_n: |ln f_2(last) / f_2(first)| > 0.1, both drawn together
    let sizes: Vec<usize> = groups.iter().map(|g| g.len()).collect();
    let fs: Vec<Vec<f64>> = groups.iter().map(|g| g.iter().map(|x| x.frequency_hz).collect()).collect();
    let moved = verdict::bootstrap(&all.0, &all.1, 80, |y| {
        let (a, rest) = y.split_at(sizes[0]);
        let b = &rest[rest.len() - sizes[sizes.len() - 1]..];
        (half_max_above_peak(&fs[fs.len() - 1], b) / half_max_above_peak(&fs[0], a)).ln().abs()
    });
    verdict = verdict.and(moved.above(0.1));
    if moved.value.is_finite() {
        txt.push(format!("|ln f_2 ratio| between the extreme gamma_n = {} (criterion: > 0.1)", moved.show(2)));
    } else {
        txt.push("|ln f_2 ratio| between the extreme gamma_n: undefined, an f_2 lies beyond the sweep".into());
    }
    (claim, txt.join("; "), verdict.text().into())
}

/// f_1 = sqrt(g / A) / (2 pi) (Hz), where the floor's peak acceleration reaches g.
fn f1_hz(amplitude_m: f64) -> f64 {
    (9.81 / amplitude_m).sqrt() / (2.0 * std::f64::consts::PI)
}

/// Claim 5's quiet range, as a fraction of f_1 (claim_vane says why not 1).
const QUIET_BELOW: f64 = 0.8;

/// One row of the claims table: (claim, measured with 95% intervals, verdict).
type Row = (String, String, String);

/// The gamma_n of the typical contact (PHYSICS.md: 2.9e7 1/(m s)).
const TYPICAL_GAMMA_N: f64 = 2.9e7;

/// Claim 1: the largest interior K exceeds both end points.
fn claim_peak(_p: &Profile, r: &Results) -> Row {
    let g = group(&r.gamma_sweep, "gamma_n", TYPICAL_GAMMA_N);
    let (f, k, se) = k_series(&g);
    let n = k.len();
    let excess = |kk: &[f64]| kk[1..n - 1].iter().cloned().fold(f64::MIN, f64::max) - kk[0].max(kk[n - 1]);
    let i1 = verdict::bootstrap(&k, &se, 1, excess);
    let imax = (0..n).max_by(|&a, &b| k[a].total_cmp(&k[b])).unwrap_or(0);
    (
        TITLES[0].into(),
        format!(
            "gamma_n = 2.9e7: K = {:.3e} J at {:.0} Hz, largest {:.3e} J at {:.0} Hz, {:.3e} J at {:.0} Hz; the largest \
             interior K exceeds both ends by {} J (criterion: > 0)",
            k[0],
            f[0],
            k[imax],
            f[imax],
            k[n - 1],
            f[n - 1],
            i1.show(3)
        ),
        i1.above(0.0).text().into(),
    )
}

/// Claim 2: the peak falls as gamma_n grows; k_n leaves it in place and scales K.
fn claim_dissipation(p: &Profile, r: &Results) -> Row {
    let gg: Vec<Vec<&PointResult>> = p.gammas.iter().map(|&x| group(&r.gamma_sweep, "gamma_n", x)).collect();
    let kg: Vec<Vec<&PointResult>> = p.k_ns.iter().map(|&x| group(&r.kn_sweep, "k_n", x)).collect();
    let s_gamma = Joint::new(&gg).peak_slope(&p.gammas, 2);
    let s_kn = Joint::new(&kg).peak_slope(&p.k_ns, 3);
    let kj = Joint::new(&kg);
    let s_kmax = verdict::bootstrap(&kj.mean, &kj.se, 4, |y| {
        let m: Vec<f64> = kj.split(y).iter().map(|k| k.iter().cloned().fold(f64::MIN, f64::max)).collect();
        verdict::loglog_slope(&p.k_ns, &m, None)
    });
    let peaks_txt = |keys: &[f64], groups: &[Vec<&PointResult>], seed: u64| {
        keys.iter()
            .zip(groups)
            .map(|(x, g)| format!("{x:.1e}: {}{} Hz", edge_mark(g), peak_interval(g, seed).show(3)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let v_gamma = s_gamma.below(-0.05);
    let v_kn = s_kn.within(-0.1, 0.1).and(s_kmax.above(0.0));
    (
        TITLES[1].into(),
        format!(
            "peak f by gamma_n: {}; d ln f_peak / d ln gamma_n = {} (criterion: < -0.05, a tenfold gamma_n lowers the \
             peak by more than 11%). Peak f by k_n: {}; d ln f_peak / d ln k_n = {} (criterion: within +-0.1); \
             d ln K_max / d ln k_n = {} (criterion: > 0). A peak marked >= or <= is the largest K at the sweep's \
             edge: the peak lies there or beyond, and a slope through it is a bound",
            peaks_txt(&p.gammas, &gg, 5),
            s_gamma.show(2),
            peaks_txt(&p.k_ns, &kg, 6),
            s_kn.show(2),
            s_kmax.show(2)
        ),
        format!("gamma_n: {}; k_n: {}", v_gamma.text(), v_kn.text()),
    )
}

/// Claim 3: at fixed f every step up in A raises K.
fn claim_amplitude(p: &Profile, r: &Results) -> Row {
    let mut v3 = Verdict::Holds;
    let mut txt = Vec::new();
    for (j, &fa) in p.amp_freqs.iter().enumerate() {
        let mut ga: Vec<&PointResult> = group(&r.amp_sweep, "f", fa);
        ga.sort_by(|a, b| a.amplitude_m.total_cmp(&b.amplitude_m));
        let (m, e): (Vec<f64>, Vec<f64>) = ga.iter().map(|x| (x.k_j.mean, x.k_j.se)).unzip();
        let i =
            verdict::bootstrap(&m, &e, 10 + j as u64, |y| y.windows(2).map(|w| w[1] - w[0]).fold(f64::MAX, f64::min));
        v3 = v3.and(i.above(0.0));
        txt.push(format!(
            "{fa:.0} Hz: {}; smallest rise {} J",
            ga.iter().map(|x| format!("{:.2e}", x.k_j.mean)).collect::<Vec<_>>().join(" < "),
            i.show(2)
        ));
    }
    (
        TITLES[2].into(),
        format!(
            "K (J) for A = {:?} mm: {} (criterion: the smallest rise > 0)",
            p.amps.iter().map(|a| a * 1e3).collect::<Vec<_>>(),
            txt.join("; ")
        ),
        v3.text().into(),
    )
}

/// Claim 4: K_rot stays under half of K, its peak within a grid step of K's.
fn claim_rotation(p: &Profile, r: &Results) -> Row {
    let g = group(&r.gamma_sweep, "gamma_n", TYPICAL_GAMMA_N);
    let (f, k, se) = k_series(&g);
    let n = k.len();
    let mut both: Vec<f64> = k.clone();
    both.extend(g.iter().map(|x| x.k_rot_j.mean));
    let mut both_se: Vec<f64> = se.clone();
    both_se.extend(g.iter().map(|x| x.k_rot_j.se));
    let ratio = verdict::bootstrap(&both, &both_se, 20, |y| (0..n).map(|i| y[n + i] / y[i]).fold(f64::MIN, f64::max));
    let shift = verdict::bootstrap(&both, &both_se, 21, |y| (peak_of(&f, &y[n..]) / peak_of(&f, &y[..n])).ln());
    let step = (p.freqs[1] / p.freqs[0]).ln();
    (
        TITLES[3].into(),
        format!(
            "largest K_rot / K = {} (criterion: < 0.5); ln(f_peak of K_rot / f_peak of K) = {} (criterion: within one \
             grid step, +-{step:.2})",
            ratio.show(3),
            shift.show(2)
        ),
        ratio.below(0.5).and(shift.within(-step, step)).text().into(),
    )
}

/// Claim 6: tau_c ~ f^-0.67 over the fluidised points where the cage was found.
fn claim_cage(_p: &Profile, r: &Results) -> Row {
    let g = group(&r.gamma_sweep, "gamma_n", TYPICAL_GAMMA_N);
    let fl = fluidised(&g);
    let tc: Vec<(f64, f64)> = fl.iter().filter_map(|x| x.tau_c_s.map(|t| (x.frequency_hz, t))).collect();
    let i6 = verdict::loglog_slope_ols(
        &tc.iter().map(|a| a.0).collect::<Vec<_>>(),
        &tc.iter().map(|a| a.1).collect::<Vec<_>>(),
    );
    (
        TITLES[5].into(),
        format!(
            "cage time found at {} of the {} points with Gamma > 1 ({} points in all); log-log slope {} (least squares, \
             Student t; criterion: within -0.67 +- 0.2; three points needed)",
            tc.len(),
            fl.len(),
            g.len(),
            if i6.lo.is_nan() { "-".to_string() } else { i6.show(2) }
        ),
        i6.within(-0.87, -0.47).text().into(),
    )
}

/// Claim 7: the floor collision rate ~ f over the fluidised range.
fn claim_collisions(_p: &Profile, r: &Results) -> Row {
    let g = group(&r.gamma_sweep, "gamma_n", TYPICAL_GAMMA_N);
    let fl = fluidised(&g);
    let (fr, (cr, ce)): (Vec<f64>, (Vec<f64>, Vec<f64>)) =
        fl.iter().map(|x| (x.frequency_hz, (x.floor_collisions_per_s.mean, x.floor_collisions_per_s.se))).unzip();
    let i7 = if fr.len() >= 3 {
        verdict::loglog_slope_interval(&fr, &cr, &ce, 30)
    } else {
        Interval { value: f64::NAN, lo: f64::NAN, hi: f64::NAN }
    };
    (
        TITLES[6].into(),
        format!(
            "fitted over the {} points with Gamma > 1 ({:.0}..{:.0} Hz; below Gamma = 1 the bed does not leave the floor \
             and the rate of new contacts is not the claim's): rate {:.3e} .. {:.3e} /s; log-log slope {} (weighted by \
             the block errors; criterion: within 1 +- 0.3)",
            fr.len(),
            fr.first().copied().unwrap_or(f64::NAN),
            fr.last().copied().unwrap_or(f64::NAN),
            cr.first().copied().unwrap_or(f64::NAN),
            cr.last().copied().unwrap_or(f64::NAN),
            if i7.lo.is_nan() { "-".to_string() } else { i7.show(2) }
        ),
        i7.within(0.7, 1.3).text().into(),
    )
}

/// The paper's fit of the oscillator model (PHYSICS.md §5): 2 pi f_k = 11905 1/s, m_eff = 912.6 g.
const PAPER_FK_HZ: f64 = 11905.0 / (2.0 * std::f64::consts::PI);
const PAPER_M_EFF_KG: f64 = 0.9126;

/// ln(model peak / measured peak) for K values `k` at `f`: the model fitted to `k` with alpha = 2/3
/// held and f_k held (`free_fk` false) or free, from `start`. NaN where the fit fails or the
/// measured peak is at the grid's edge.
fn peak_log_ratio(f: &[f64], k: &[f64], amp: f64, start: &model::Params, free_fk: bool) -> f64 {
    let measured = peak_of(f, k);
    let top = (0..k.len()).max_by(|&a, &b| k[a].total_cmp(&k[b]));
    if top == Some(0) || top == Some(k.len() - 1) || !measured.is_finite() {
        return f64::NAN;
    }
    match model::fit(f, k, amp, *start, [false, true, !free_fk, false]) {
        Ok(fit) => (fit.peak_hz / measured).ln(),
        Err(_) => f64::NAN,
    }
}

/// Claim 8: the oscillator model, fitted as the paper fits it (a, f_k and m_eff free, alpha = 2/3),
/// puts its peak where the measured one is. The statistic is ln(model peak / measured peak), both
/// from the same bootstrap draw of the points (so the interval holds the fit's uncertainty and
/// the measured peak's together); the criterion is that it lies within half a grid step. The
/// fit with f_k held at the paper's value is shown beside it.
fn claim_model(p: &Profile, r: &Results) -> Row {
    let gg: Vec<Vec<&PointResult>> = p.gammas.iter().map(|&x| group(&r.gamma_sweep, "gamma_n", x)).collect();
    let mut v8 = Verdict::Holds;
    let mut txt = Vec::new();
    let half_step = 0.5 * (p.freqs[p.freqs.len() - 1] / p.freqs[0]).ln() / (p.freqs.len() - 1) as f64;
    for (j, (gm, grp)) in p.gammas.iter().zip(&gg).enumerate() {
        let (ff, kk, se) = k_series(grp);
        let amp = grp.first().map(|x| x.amplitude_m).unwrap_or(f64::NAN);
        let measured = peak_interval(grp, 40 + j as u64);
        let edge = edge_mark(grp);
        let held = model::fit_k_of_f(&ff, &kk, amp, Some(2.0 / 3.0), Some(PAPER_FK_HZ));
        let free = model::fit_k_of_f(&ff, &kk, amp, Some(2.0 / 3.0), None);
        let (Ok(held), Ok(free)) = (held, free) else {
            v8 = v8.and(Verdict::NotResolved);
            txt.push(format!("gamma_n {gm:.1e}: the fit failed"));
            continue;
        };
        let start = free.params;
        let d = verdict::bootstrap(&kk, &se, 80 + j as u64, |k| peak_log_ratio(&ff, k, amp, &start, true));
        v8 = v8.and(if !edge.is_empty() { Verdict::NotResolved } else { d.within(-half_step, half_step) });
        // in the overdamped regime only a / f_k^2 is identified: f_k then runs off with an error
        // larger than itself
        let fk = if free.errors[2] < 1.0 {
            format!("{:.0} +- {:.0} Hz", free.params.f_k_hz, free.errors[2] * free.params.f_k_hz)
        } else {
            format!(
                "not identified (it runs off to {:.1e} Hz; only a / f_k^2 = {:.3e} is)",
                free.params.f_k_hz,
                free.params.a / free.params.f_k_hz.powi(2)
            )
        };
        txt.push(format!(
            "gamma_n {gm:.1e}: measured peak {edge}{} Hz; f_k free: model peak {:.0} Hz, f_k {fk} (paper \
             {PAPER_FK_HZ:.0}), m_eff = {:.0} +- {:.0} g (paper {:.1}), chi2/dof {:.2e}, ln(model / measured) = {}; \
             f_k held: model peak {:.0} Hz, chi2/dof {:.2e}",
            measured.show(3),
            free.peak_hz,
            free.params.m_eff_kg * 1e3,
            free.errors[3] * free.params.m_eff_kg * 1e3,
            PAPER_M_EFF_KG * 1e3,
            free.chi2_per_dof,
            d.show(2),
            held.peak_hz,
            held.chi2_per_dof,
        ));
    }
    (
        TITLES[7].into(),
        format!(
            "alpha = 2/3 held, a, f_k and m_eff fitted to ln K: {} (criterion: ln(model peak / measured peak), the fit \
             redone in every bootstrap draw, within half a grid step, +-{half_step:.2}; not resolved where the measured \
             peak is at the sweep's edge)",
            txt.join("; ")
        ),
        v8.text().into(),
    )
}

/// One point's mean power (W) into the bed and out of it by channel, from the series the sweep
/// kept (DIR/series/pNNNN.csv: the energy terms accumulated over each sample interval), each
/// with its block error.
struct Channels {
    f_hz: f64,
    p_in: Mean,
    damp_n: Mean,
    /// the tangential force's losses while the contact sticks (damping and spring)
    stick: Mean,
    sliding: Mean,
}

fn channels_of(dir: &Path, pt: &PointResult) -> Result<Channels> {
    let path = dir.join("series").join(format!("p{:04}.csv", pt.index));
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        head.iter().position(|h| *h == name).with_context(|| format!("{}: no column {name}", path.display()))
    };
    let (ct, ci, cd, ctg, cs) =
        (col("t_s")?, col("E_in_J")?, col("E_damp_n_J")?, col("E_tangential_J")?, col("E_sliding_J")?);
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect()).collect();
    if rows.len() < 2 {
        anyhow::bail!("{}: fewer than 2 samples", path.display());
    }
    let dt = rows[1][ct] - rows[0][ct];
    let rate = |v: Vec<f64>| {
        let m = analysis::block_mean(&v);
        Mean { mean: m.mean / dt, se: m.se / dt }
    };
    Ok(Channels {
        f_hz: pt.frequency_hz,
        p_in: rate(rows.iter().map(|r| r[ci]).collect()),
        damp_n: rate(rows.iter().map(|r| r[cd]).collect()),
        stick: rate(rows.iter().map(|r| r[ctg] - r[cs]).collect()),
        sliding: rate(rows.iter().map(|r| r[cs]).collect()),
    })
}

/// The loss channels of the gamma_n sweep (beyond the paper): a table per gamma_n and a paragraph
/// that says which channel's share grows from K's peak to the highest frequency, and by how much.
fn write_channels(s: &mut String, p: &Profile, r: &Results, work: &Path, figdir: &Path) -> Result<()> {
    let dir = work.join("gamma_n");
    let mut groups = Vec::new();
    for &gm in &p.gammas {
        let grp = group(&r.gamma_sweep, "gamma_n", gm);
        let ch: Vec<Channels> = match grp.iter().map(|pt| channels_of(&dir, pt)).collect::<Result<_>>() {
            Ok(c) => c,
            Err(_) => return Ok(()), // series not kept (an older sweep): no table
        };
        if ch.is_empty() {
            return Ok(());
        }
        let (f, k, _) = k_series(&grp);
        groups.push((gm, ch, peak_of(&f, &k)));
    }
    let _ = writeln!(
        s,
        "\n## Where the energy goes: the loss channels against f (beyond the paper)\n\n\
         The paper says the bed cools above f* because \"dissipation mechanisms become dominant\", without saying \
         which. The energy terms every contact accumulates (PHYSICS.md §1; `E_damp_n_J`, `E_tangential_J`, \
         `E_sliding_J` of series.csv) split the power the moving walls put in, P_in, into normal damping, the \
         tangential force while a contact sticks (its damping and spring), and Coulomb sliding; in the steady \
         state they sum to P_in within their errors. Mean powers (W) over each point's window, with block errors; \
         shares of their sum in brackets.\n"
    );
    let mut para = Vec::new();
    for (gm, ch, fpk) in &groups {
        let _ = writeln!(
            s,
            "gamma_n = {gm:.1e} (K's peak at {fpk:.0} Hz):\n\n| f (Hz) | P_in (W) | normal damping (W) | tangential, sticking (W) | sliding (W) |\n|---|---|---|---|---|"
        );
        for c in ch {
            let tot = c.damp_n.mean + c.stick.mean + c.sliding.mean;
            let cell = |m: &Mean| format!("{:.3e} +- {:.1e} [{:.0}%]", m.mean, m.se, 100.0 * m.mean / tot);
            let _ = writeln!(
                s,
                "| {:.0} | {:.3e} +- {:.1e} | {} | {} | {} |",
                c.f_hz,
                c.p_in.mean,
                c.p_in.se,
                cell(&c.damp_n),
                cell(&c.stick),
                cell(&c.sliding)
            );
        }
        let _ = writeln!(s);
        // the share of each channel at the point nearest the peak and at the highest f
        let near =
            (0..ch.len()).min_by(|&a, &b| (ch[a].f_hz / fpk).ln().abs().total_cmp(&(ch[b].f_hz / fpk).ln().abs()));
        if let (Some(a), true) = (near, fpk.is_finite()) {
            let b = ch.len() - 1;
            if a < b {
                let share = |c: &Channels| {
                    let t = c.damp_n.mean + c.stick.mean + c.sliding.mean;
                    [c.damp_n.mean / t, c.stick.mean / t, c.sliding.mean / t]
                };
                let (sa, sb) = (share(&ch[a]), share(&ch[b]));
                let names = ["normal damping", "sticking tangential losses", "sliding"];
                let grow = (0..3).max_by(|&x, &y| (sb[x] - sa[x]).total_cmp(&(sb[y] - sa[y]))).unwrap();
                para.push(format!(
                    "at gamma_n = {gm:.1e}, from {:.0} Hz (nearest the peak) to {:.0} Hz {} grows from {:.0}% to {:.0}% \
                     of the losses (normal damping {:.0}% -> {:.0}%, sticking {:.0}% -> {:.0}%, sliding {:.0}% -> \
                     {:.0}%), while P_in changes by a factor {:.2}",
                    ch[a].f_hz,
                    ch[b].f_hz,
                    names[grow],
                    100.0 * sa[grow],
                    100.0 * sb[grow],
                    100.0 * sa[0],
                    100.0 * sb[0],
                    100.0 * sa[1],
                    100.0 * sb[1],
                    100.0 * sa[2],
                    100.0 * sb[2],
                    ch[b].p_in.mean / ch[a].p_in.mean
                ));
            }
        }
    }
    if !para.is_empty() {
        let _ = writeln!(s, "Past the peak: {}.\n", para.join("; "));
    }
    // the shares of the losses (the sticking tangential channel, a few % either way, left out)
    let mut data = Vec::new();
    for (gm, ch, _) in &groups {
        let share = |m: fn(&Channels) -> Mean| {
            ch.iter()
                .map(|c| {
                    let t = c.damp_n.mean + c.stick.mean + c.sliding.mean;
                    (c.f_hz, m(c).mean / t, m(c).se / t)
                })
                .collect::<Vec<_>>()
        };
        data.push(crate::plot::Series { label: format!("normal damping, {gm:.0e}"), points: share(|c| c.damp_n) });
        data.push(crate::plot::Series { label: format!("sliding, {gm:.0e}"), points: share(|c| c.sliding) });
    }
    let fig = figdir.join(format!("{}_loss_channels.png", p.name));
    crate::plot::render(
        &crate::plot::Figure {
            title: "Share of the losses by channel, per gamma_n (1/(m s))",
            x_label: "f (Hz)",
            y_label: "share of the power lost",
            log_x: true,
            log_y: false,
            data,
            curves: vec![],
        },
        &fig,
    )?;
    let _ = writeln!(s, "![loss channels](figures/{})\n", fig.file_name().unwrap().to_string_lossy());
    Ok(())
}

/// The claims table. Each claim is judged by the interval of the statistic it is about (see
/// `verdict`), over the range it is about.
pub fn claims(p: &Profile, r: &Results) -> Vec<Row> {
    let missing = |part: &str, got: usize, want: usize| -> Option<String> {
        (got < want).then(|| {
            format!(
                "the {part} sweep has {got} of its {want} points: not judged until it finishes \
                 (`vibrodem report --profile {} --only {part}`)",
                p.name
            )
        })
    };
    let gamma = missing("gamma_n", r.gamma_sweep.len(), p.gammas.len() * p.freqs.len());
    let kn = missing("k_n", r.kn_sweep.len(), p.k_ns.len() * p.kn_freqs.len());
    let amp = missing("A", r.amp_sweep.len(), p.amps.len() * p.amp_freqs.len());
    let vane = p.vane.as_ref().and_then(|v| missing("vane", r.vane_sweep.len(), v.gammas.len() * v.freqs.len()));
    let judge = |i: usize, why: &[&Option<String>], f: &dyn Fn() -> Row| -> Row {
        match why.iter().find_map(|w| w.as_ref()) {
            Some(w) => (TITLES[i].into(), w.clone(), "not judged".into()),
            None => f(),
        }
    };
    vec![
        judge(0, &[&gamma], &|| claim_peak(p, r)),
        judge(1, &[&gamma, &kn], &|| claim_dissipation(p, r)),
        judge(2, &[&amp], &|| claim_amplitude(p, r)),
        judge(3, &[&gamma], &|| claim_rotation(p, r)),
        judge(4, &[&vane], &|| claim_vane(p, r)),
        judge(5, &[&gamma], &|| claim_cage(p, r)),
        judge(6, &[&gamma], &|| claim_collisions(p, r)),
        judge(7, &[&gamma], &|| claim_model(p, r)),
    ]
}

/// The vane sweep's points: <Omega> and K_v with their block errors.
fn write_vane_points(s: &mut String, r: &Results) {
    if r.vane_sweep.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "\nVane points (scenarios/paper/lid_vane.toml; <Omega> and K_v = I (<Omega^2> - <Omega>^2) / 2 with one \
         block-averaged standard error):\n\n| gamma_n (1/(m s)) | f (Hz) | Gamma | <Omega> (rad/s) | K_v (J) | K (J) | plateau |\n\
         |---|---|---|---|---|---|---|"
    );
    for x in &r.vane_sweep {
        let om = x.vane_omega_rad_s.unwrap_or(Mean { mean: f64::NAN, se: f64::NAN });
        let _ = writeln!(
            s,
            "| {:.1e} | {:.0} | {:.2} | {:.3e} +- {:.1e} | {:.3e} +- {:.1e} | {:.3e} +- {:.1e} | {} |",
            x.params["gamma_n"],
            x.frequency_hz,
            x.gamma,
            om.mean,
            om.se,
            x.vane_k_v_j.unwrap_or(f64::NAN),
            x.vane_k_v_se.unwrap_or(f64::NAN),
            x.k_j.mean,
            x.k_j.se,
            if x.k_plateau { "yes" } else { "no" }
        );
    }
}

/// The LAMMPS comparison: its table, its figure (into `figdir`) and the commands.
fn write_lammps(s: &mut String, p: &Profile, r: &Results, figdir: &Path) -> Result<()> {
    let _ = writeln!(s, "\n## vibrodem and LAMMPS side by side\n");
    let Some(t) = &p.lammps else {
        let _ = writeln!(s, "This profile has no LAMMPS comparison (the standard and full profiles run it).");
        return Ok(());
    };
    if r.lammps.is_empty() {
        let _ = writeln!(s, "Not run: `vibrodem report --profile {} --only lammps` (needs `lmp`).", p.name);
        return Ok(());
    }
    let agree = r.lammps.iter().filter(|x| x.z().abs() < 2.0).count();
    let ratio: Vec<f64> = r.lammps.iter().map(|x| x.vibrodem_k_j.mean / x.lammps_k_j.mean).collect();
    let _ = writeln!(
        s,
        "The paper's bed without lid (`{}`; its LAMMPS twin `{}`: `pair gran/hertz/history`, `wall/gran` on the \
         cylinder and `wall/gran/region` on the cone, `fix nve/sphere`, the walls moved as A sin(2 pi f t)), both \
         codes from the same prepared packing (a LAMMPS data file written from the state; LAMMPS starts every \
         contact's tangential history at zero), the same dt, steps, samples (every {} steps) and window ({}), K \
         reduced by the same block averaging. Made by `vibrodem report --profile {} --only lammps` (LAMMPS 1 rank). \
         K agrees within two combined standard errors (|z| < 2) at {agree} of {} frequencies; K_vibrodem / \
         K_LAMMPS = {:.3} .. {:.3}. |z| well below 1 says the two series share much of their variance (the drive's \
         cycle, the same in both codes, is a large part of K's fluctuation), so each mean's error overstates the \
         noise of their difference: the comparison tests the model and its integration, and both codes' errors are \
         the statistics of one run each.\n",
        t.scenario,
        t.input,
        370,
        t.set.join(", "),
        p.name,
        r.lammps.len(),
        ratio.iter().cloned().fold(f64::INFINITY, f64::min),
        ratio.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    );
    let _ = writeln!(
        s,
        "| f (Hz) | Gamma | K vibrodem (J) | plateau | K LAMMPS (J) | plateau | ratio | z | K_rot vibrodem (J) | \
         K_rot LAMMPS (J) | LAMMPS loop (s) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let yn = |b: bool| if b { "yes" } else { "no" };
    for (x, q) in r.lammps.iter().zip(&ratio) {
        let _ = writeln!(
            s,
            "| {:.0} | {:.2} | {:.4e} +- {:.1e} | {} | {:.4e} +- {:.1e} | {} | {q:.3} | {:+.2} | {:.3e} | {:.3e} | {:.1} |",
            x.frequency_hz,
            x.gamma,
            x.vibrodem_k_j.mean,
            x.vibrodem_k_j.se,
            yn(x.vibrodem_plateau),
            x.lammps_k_j.mean,
            x.lammps_k_j.se,
            yn(x.lammps_plateau),
            x.z(),
            x.vibrodem_k_rot_j,
            x.lammps_k_rot_j,
            x.lammps_loop_s
        );
    }
    let series = |label: &str, m: fn(&TwinPoint) -> Mean| crate::plot::Series {
        label: label.into(),
        points: r.lammps.iter().map(|x| (x.frequency_hz, m(x).mean, m(x).se)).collect(),
    };
    let name = format!("{}_lammps_K_vs_f.png", p.name);
    crate::plot::render(
        &crate::plot::Figure {
            title: "K(f), paper bed without lid: vibrodem and LAMMPS",
            x_label: "f (Hz)",
            y_label: "K (J)",
            log_x: true,
            log_y: true,
            data: vec![series("vibrodem", |x| x.vibrodem_k_j), series("LAMMPS", |x| x.lammps_k_j)],
            curves: Vec::new(),
        },
        &figdir.join(&name),
    )?;
    let _ = writeln!(s, "\n![{name}](figures/{name})");
    Ok(())
}

pub fn write_markdown(p: &Profile, r: &Results, work: &Path, dest: &Path, adapter: &str) -> Result<PathBuf> {
    let figdir = dest.parent().unwrap_or(Path::new(".")).join("figures");
    std::fs::create_dir_all(&figdir)?;
    let mut figs = Vec::new();
    for d in ["gamma_n", "k_n", "A", "vane"] {
        let Ok(entries) = std::fs::read_dir(work.join(d)) else { continue };
        for e in entries {
            let e = e?;
            let name = e.file_name().to_string_lossy().to_string();
            if name.ends_with(".png") {
                let to = figdir.join(format!("{}_{d}_{name}", p.name));
                std::fs::copy(e.path(), &to)?;
                figs.push((d, to.file_name().unwrap().to_string_lossy().to_string()));
            }
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "# Reproduction report ({} profile)\n", p.name);
    let _ = match r.seconds {
        Some(t) => writeln!(
            s,
            "Generated by `vibrodem report --profile {}` on {adapter}, {} (UTC), vibrodem {}. This invocation took {t:.0} \
             s of wall time; points already finished in `{}` from earlier (interrupted) invocations were reused, as a \
             sweep resumes.\n",
            p.name,
            crate::provenance::utc_date(),
            crate::provenance::GIT_COMMIT,
            work.display()
        ),
        None => writeln!(
            s,
            "Written by `vibrodem report --profile {} --no-run` on {adapter}, {} (UTC), vibrodem {}, from the sweeps \
             finished in `{}` (run earlier, possibly in several sittings: a sweep continues from its checkpoints).\n",
            p.name,
            crate::provenance::utc_date(),
            crate::provenance::GIT_COMMIT,
            work.display()
        ),
    };
    let _ = writeln!(
        s,
        "Reference: Plati et al., PRR 3, 013011 (2021); claims as listed in `../shared/PHYSICS.md` §5. \
         Scenario: `{}`.\n",
        p.scenario
    );
    let _ = writeln!(s, "Reductions from the paper in this profile:\n");
    for n in &p.notes {
        let _ = writeln!(s, "- {n}");
    }
    let _ = writeln!(
        s,
        "Each claim is judged by the 95% interval of the statistic it is about (in brackets): a parametric \
         bootstrap over the points, each point redrawn from its block-averaged standard error ({} draws, fixed \
         seeds). A claim holds when the whole interval meets its criterion, does not hold when none of it does, \
         and is not resolved when the interval straddles the criterion's edge.\n",
        verdict::DRAWS
    );
    let theirs = lammps_claims::rows(p, r);
    let _ = writeln!(
        s,
        "LAMMPS's verdict is the same claim judged by the same function on LAMMPS's run of the same points (section \
         \"LAMMPS's verdicts beside vibrodem's\"). Why each failing claim fails is said below the table.\n"
    );
    let _ = writeln!(s, "| claim | measured (vibrodem) | vibrodem | LAMMPS |\n|---|---|---|---|");
    let ours = claims(p, r);
    for (i, (c, m, v)) in ours.iter().enumerate() {
        let l = theirs.as_ref().map(|t| t[i].2.clone()).unwrap_or_else(|| "not run".into());
        let _ = writeln!(s, "| {c} | {m} | {v} | {l} |");
    }
    write_why(&mut s, p, r, &ours, theirs.as_deref());
    let _ = writeln!(
        s,
        "\nFits of the oscillator model (alpha = 2/3 held; first with f_k = 1895 Hz held as well, then with f_k \
         free, as the paper fits it):\n\n```\n{}```",
        r.fits.lines().filter(|l| !l.starts_with("wrote ")).map(|l| format!("{l}\n")).collect::<String>()
    );
    let sweeps =
        [("gamma_n", "gamma_n (1/(m s))", &r.gamma_sweep), ("k_n", "k_n", &r.kn_sweep), ("A", "A (mm)", &r.amp_sweep)];
    let all: Vec<&PointResult> = sweeps.iter().flat_map(|(_, _, v)| v.iter()).collect();
    let short = all.iter().filter(|x| !x.k_plateau).count();
    let _ = writeln!(
        s,
        "\nPoints (K with one standard error from block averaging; plateau: whether that error reached its \
         plateau, else it is a lower bound and the window is too short for it). {short} of {} points did not reach \
         it.",
        all.len()
    );
    for (key, head, pts) in sweeps.iter().filter(|(_, _, v)| !v.is_empty()) {
        let _ = writeln!(
            s,
            "\n`{key}` sweep:\n\n| {head} | f (Hz) | S | Gamma | K (J) | plateau | K_rot (J) | floor collisions (1/s) | P_in (W) | P_diss (W) |\n\
             |---|---|---|---|---|---|---|---|---|---|"
        );
        for x in pts.iter() {
            let v = x.params.get(*key).copied().unwrap_or(f64::NAN);
            let shown = if *key == "A" { format!("{:.3}", v * 1e3) } else { format!("{v:.1e}") };
            let _ = writeln!(
                s,
                "| {shown} | {:.0} | {:.2e} | {:.2} | {:.3e} +- {:.1e} | {} | {:.2e} | {:.3e} | {:.2e} | {:.2e} |",
                x.frequency_hz,
                x.s,
                x.gamma,
                x.k_j.mean,
                x.k_j.se,
                if x.k_plateau { "yes" } else { "no" },
                x.k_rot_j.mean,
                x.floor_collisions_per_s.mean,
                x.power_in_w.mean,
                x.power_dissipated_w.mean
            );
        }
    }
    write_channels(&mut s, p, r, work, &figdir)?;
    write_vane_points(&mut s, r);
    windows::write_section(&mut s, p, r);
    lammps_claims::write_section(&mut s, p, r, &figdir)?;
    write_lammps(&mut s, p, r, &figdir)?;
    write_vane_lammps(&mut s, p, r);
    let _ = writeln!(s, "\n## Figures\n");
    for (d, f) in figs {
        let _ = writeln!(s, "`{d}` sweep: ![{f}](figures/{f})\n");
    }
    crate::files::write_atomic(dest, s.as_bytes())?;
    Ok(dest.to_path_buf())
}

/// One line per failing claim saying where the failure lies: the engine (the codes disagree),
/// the model or an apparatus setting the paper does not state (LAMMPS fails it too), the window
/// or the grid. `ours` and `theirs` are the claims tables of vibrodem and LAMMPS.
fn write_why(s: &mut String, p: &Profile, r: &Results, ours: &[Row], theirs: Option<&[Row]>) {
    let failing: Vec<usize> = (0..ours.len()).filter(|&i| ours[i].2 != Verdict::Holds.text()).collect();
    if failing.is_empty() {
        return;
    }
    let _ = writeln!(s, "\nWhy each failing claim fails:\n");
    for i in failing {
        let lv = theirs.map(|t| t[i].2.as_str());
        let codes = match lv {
            None => "LAMMPS has not run it".to_string(),
            Some("not run") => "LAMMPS does not run it".to_string(),
            Some("not judged") => "LAMMPS has not judged it yet".to_string(),
            Some(l) if l == ours[i].2 => {
                "not the engine: LAMMPS, on the same points, gives the same verdict".to_string()
            }
            Some(l) if l == Verdict::Holds.text() => format!(
                "the engine, until shown otherwise: LAMMPS finds that it holds on the same points (vibrodem: {})",
                ours[i].2
            ),
            Some(l) => format!("not the engine alone: LAMMPS fails it too ({l})"),
        };
        let cause = cause_of(i, p, r);
        let _ = writeln!(s, "- **{}** (vibrodem: {}): {codes}; {cause}.", TITLES[i], ours[i].2);
    }
}

/// Where claim `i` (from 0) fails, from the points: which point or gamma_n breaks it, and what
/// would decide it.
fn cause_of(i: usize, p: &Profile, r: &Results) -> String {
    let peaks = |keys: &[f64], key: &str, v: &[PointResult]| -> Vec<String> {
        keys.iter()
            .map(|&x| {
                let g = group(v, key, x);
                let (f, k, _) = k_series(&g);
                format!("{x:.1e}: {}{:.0} Hz", edge_mark(&g), peak_of(&f, &k))
            })
            .collect()
    };
    match i {
        1 => format!(
            "the grid, and a setting the paper does not state: K's peak by gamma_n is {}; a peak marked >= is the \
             largest K at the grid's last frequency, beyond which the peak lies, so the slope through it is a bound \
             (the bed is overdamped there and K still rises at 1000 Hz); the interior peaks do fall as gamma_n grows. \
             The paper does not give Fig. 2's gamma_n values: gamma_n whose peaks lie inside the grid, or a grid past \
             1000 Hz, would decide it. The k_n half (peaks {}) is unresolved on a {}-point grid, whose step is wider \
             than the peaks' difference",
            peaks(&p.gammas, "gamma_n", &r.gamma_sweep).join(", "),
            peaks(&p.k_ns, "k_n", &r.kn_sweep).join(", "),
            p.kn_freqs.len()
        ),
        4 => {
            let Some(v) = &p.vane else { return "no vane sweep".into() };
            let mut parts = Vec::new();
            for &gm in &v.gammas {
                let g = group(&r.vane_sweep, "gamma_n", gm);
                let kv: Vec<f64> = g.iter().map(|x| x.vane_k_v_j.unwrap_or(f64::NAN)).collect();
                let top = kv.iter().cloned().fold(f64::MIN, f64::max);
                let f1 = g.first().map(|x| f1_hz(x.amplitude_m)).unwrap_or(f64::NAN);
                let below: Vec<String> = g
                    .iter()
                    .zip(&kv)
                    .filter(|(x, _)| x.frequency_hz < QUIET_BELOW * f1)
                    .map(|(x, k)| format!("{:.0} Hz (Gamma {:.2}) {:.3}", x.frequency_hz, x.gamma, k / top))
                    .collect();
                let above = g.iter().zip(&kv).find(|(x, _)| x.frequency_hz > f1);
                parts.push(format!(
                    "gamma_n {gm:.1e}: K_v / max K_v below 0.8 f_1 = {}{}",
                    below.join(", "),
                    above
                        .map(|(x, k)| format!("; at {:.0} Hz, just above f_1, {:.3}", x.frequency_hz, k / top))
                        .unwrap_or_default()
                ));
            }
            format!(
                "the apparatus: {}. The vane is quiet far below f_1 and the quiet range fails on its last point, \
                 where the floor's acceleration (its Gamma above) lowers the grains' load on the vane once a period \
                 and the vane slips: K_v there exceeds its value just above f_1. The paper's quiet range needs a \
                 setting it does not state (the vane's depth, its clearance to the floor, the torque against the \
                 bed's friction), or a criterion on the points below about 0.6 f_1",
                parts.join("; ")
            )
        }
        5 => match r.windows.as_ref().map(|w| &w.cage) {
            Some(cage) if !cage.is_empty() => {
                let runs: Vec<String> = cage
                    .iter()
                    .map(|(what, pts)| {
                        let found = pts.iter().filter(|x| x.tau_c_s.is_some()).count();
                        format!("{what}: a slope below 1 at {found} of {} points", pts.len())
                    })
                    .collect();
                // the finest-sampled run: where its slope's first minimum lies, in drive periods
                let fine = cage.iter().min_by(|a, b| {
                    let lag =
                        |v: &[PointResult]| v.first().and_then(|x| x.msd.first()).map(|m| m.0).unwrap_or(f64::MAX);
                    lag(&a.1).total_cmp(&lag(&b.1))
                });
                let dip = fine
                    .map(|(what, pts)| {
                        let (i, n) = windows::minimum_scaling(pts);
                        let periods: Vec<String> = pts
                            .iter()
                            .filter_map(|x| {
                                windows::slope_minimum(&x.msd).map(|(t, _)| format!("{:.2}", t * x.frequency_hz))
                            })
                            .collect();
                        format!(
                            "; {what}, the end of the ballistic regime shows as the slope's first minimum, at {} drive \
                             periods, so it scales as f^{} ({n} points) where the paper has f^-0.67: in this apparatus \
                             the time the grains take to lose their flight is set by the drive's cycle",
                            periods.join(", "),
                            i.show(2)
                        )
                    })
                    .unwrap_or_default();
                // the local slopes past 1 ms, over every run: their range says whether the MSD turns
                let late: Vec<f64> = cage
                    .iter()
                    .flat_map(|(_, pts)| pts.iter())
                    .flat_map(|x| windows::local_slopes(&x.msd))
                    .filter(|&(t0, _, _)| t0 >= 1e-3)
                    .map(|x| x.2)
                    .collect();
                let longest = cage
                    .iter()
                    .flat_map(|(_, pts)| pts.iter())
                    .filter_map(|x| x.msd.last())
                    .map(|m| m.0)
                    .fold(0.0, f64::max);
                let found: Vec<String> = cage
                    .iter()
                    .flat_map(|(what, pts)| pts.iter().map(move |x| (what, x)))
                    .filter_map(|(what, x)| {
                        x.tau_c_s.map(|t| format!("tau_c = {t:.2e} s at {:.0} Hz ({what})", x.frequency_hz))
                    })
                    .collect();
                let rule = if found.is_empty() {
                    "the rule 'first lag with slope < 1' finds no cage in any window".to_string()
                } else {
                    format!(
                        "the rule 'first lag with slope < 1' finds a cage only where the slope's noise dips it \
                         below 1 ({})",
                        found.join("; ")
                    )
                };
                format!(
                    "the measurement more than the window: {}; past 1 ms the local slope lies between {:.2} and {:.2} \
                     up to lags of {longest:.2} s, mostly superdiffusive (a slow flow of the bed), so {rule}{dip}",
                    runs.join("; "),
                    late.iter().cloned().fold(f64::INFINITY, f64::min),
                    late.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                )
            }
            _ => "the window or the sampling: in the report's 0.15 s window, sampled every 1 ms, the XY MSD's local \
                  slope stays above 1 at every lag from 1 ms on; `--only windows` runs the cage study"
                .into(),
        },
        7 => {
            let txt: Vec<String> = p
                .gammas
                .iter()
                .filter_map(|&gm| {
                    let g = group(&r.gamma_sweep, "gamma_n", gm);
                    let (f, k, _) = k_series(&g);
                    let amp = g.first()?.amplitude_m;
                    let fit = model::fit_k_of_f(&f, &k, amp, Some(2.0 / 3.0), None).ok()?;
                    let m = peak_of(&f, &k);
                    Some(if edge_mark(&g).is_empty() {
                        format!(
                            "{gm:.1e}: model peak {:.0} Hz, measured {m:.0} Hz ({:+.0}%)",
                            fit.peak_hz,
                            100.0 * (fit.peak_hz / m - 1.0)
                        )
                    } else {
                        format!("{gm:.1e}: measured peak beyond the grid (not resolved)")
                    })
                })
                .collect();
            let half_step = 0.5 * (p.freqs[p.freqs.len() - 1] / p.freqs[0]).ln() / (p.freqs.len() - 1) as f64;
            format!(
                "the grid, with the model's peak low: fitted with f_k free, as the paper fits it, the oscillator puts \
                 its peak below the measured one at every gamma_n whose peak lies inside the grid ({}); the criterion \
                 allows half a grid step (|ln ratio| < {half_step:.2}), which a 20% offset meets or straddles on this \
                 grid, and at a gamma_n whose peak lies beyond the grid nothing is judged. f_k is not identified (the \
                 overdamped fit fixes only a / f_k^2). A grid that holds every peak, and finer around it, decides \
                 whether the model's low peak is within the claim",
                txt.join("; ")
            )
        }
        _ => "not yet diagnosed".into(),
    }
}
