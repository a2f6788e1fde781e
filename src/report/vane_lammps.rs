//! The vane against LAMMPS `fix rigid`: at each frequency of the profile's `VaneTwin`, an
//! ensemble of runs per code from the same packing (the torque perturbed by a hair run to run,
//! so that the chaotic runs part), compared by their means of <Omega>, K_v and the grains' K.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};

use super::{run_sweep, settled, Profile, Results};
use crate::gpu::Gpu;
use crate::observe::analysis::Mean;
use crate::sweep::{self, Axis, PointResult};

/// LAMMPS runs at once.
const WORKERS: usize = 2;

/// The two ensembles at one frequency: each run's torque, and its <Omega>, K_v and the grains' K
/// over the window, in each code.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct VaneEnsembles {
    pub frequency_hz: f64,
    pub torques_n_m: Vec<f64>,
    pub vibrodem_omega_rad_s: Vec<f64>,
    pub lammps_omega_rad_s: Vec<f64>,
    /// I (<Omega^2> - <Omega>^2) / 2 of each run (J)
    #[serde(default)]
    pub vibrodem_k_v_j: Vec<f64>,
    #[serde(default)]
    pub lammps_k_v_j: Vec<f64>,
    /// the grains' translational K of each run (J)
    #[serde(default)]
    pub vibrodem_k_j: Vec<f64>,
    #[serde(default)]
    pub lammps_k_j: Vec<f64>,
    pub lammps_loop_s: Vec<f64>,
    /// vibrodem's ensemble again from the packing without tangential histories (LAMMPS's initial
    /// condition): <Omega>, K_v, K of each run; empty where not run
    #[serde(default)]
    pub fresh_omega_rad_s: Vec<f64>,
    #[serde(default)]
    pub fresh_k_v_j: Vec<f64>,
    #[serde(default)]
    pub fresh_k_j: Vec<f64>,
}

impl VaneEnsembles {
    /// An ensemble's mean and the standard error of that mean (its spread / sqrt(runs)).
    pub fn stats(v: &[f64]) -> Mean {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        Mean { mean: m, se: (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt() }
    }

    /// The difference of two ensembles' means in units of their combined standard error.
    pub fn z_of(a: &[f64], b: &[f64]) -> f64 {
        let (a, b) = (Self::stats(a), Self::stats(b));
        (a.mean - b.mean) / a.se.hypot(b.se)
    }

    /// <Omega>'s difference in combined standard errors.
    pub fn z(&self) -> f64 {
        Self::z_of(&self.vibrodem_omega_rad_s, &self.lammps_omega_rad_s)
    }
}

/// One LAMMPS run's <Omega> (rad/s), K_v (J), grains' K (J) and loop time (s).
type RunStats = (f64, f64, f64, f64);

/// Whether `v` holds every run the twin asks for at its frequency.
fn complete(t: &super::VaneTwin, v: &VaneEnsembles) -> bool {
    let fresh = !t.fresh_histories_hz.contains(&v.frequency_hz) || v.fresh_k_v_j.len() == t.runs;
    v.torques_n_m.len() == t.runs && v.lammps_k_v_j.len() == t.runs && fresh
}

fn dir_of(work: &Path, f: f64) -> PathBuf {
    work.join("vane_lammps").join(format!("f{f:.0}"))
}

/// The ensembles finished in `work`, by frequency (those not run are left out).
pub fn finished(p: &Profile, work: &Path) -> Result<Vec<VaneEnsembles>> {
    let Some(t) = &p.vane_lammps else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for &f in &t.frequencies_hz {
        let done = dir_of(work, f).join("ensembles.json");
        if let Ok(b) = std::fs::read(&done) {
            let v: VaneEnsembles =
                serde_json::from_slice(&b).with_context(|| format!("cannot read {}", done.display()))?;
            if complete(t, &v) {
                out.push(v);
            }
        }
    }
    Ok(out)
}

/// Runs (or reads back) the vane comparison of the profile in `work/vane_lammps/f<Hz>`: the vane
/// bed prepared once; at each frequency vibrodem's ensemble as one batched sweep over the
/// perturbed torques, and LAMMPS's, one `fix rigid` run each (two at a time) from the same
/// packing (grains and members as a data file, the body's mass and inertia as its infile). A run
/// whose LAMMPS log is complete is read back, not rerun.
pub fn run_vane_lammps(gpu: &Gpu, p: &Profile, work: &Path) -> Result<Vec<VaneEnsembles>> {
    let Some(t) = &p.vane_lammps else { return Ok(Vec::new()) };
    let lmp = crate::lammps::binary().ok_or_else(|| {
        anyhow!("report: the vane comparison needs LAMMPS: apt-get install -y lammps (binary `lmp`, or set LMP=path)")
    })?;
    let state = settled(gpu, t.scenario, &[], &work.join("vane_bed.state"))?;
    let scene = crate::scenario::load_file(Path::new(t.scenario), &t.set)?;
    let (bi, body) = scene
        .bodies
        .iter()
        .enumerate()
        .find(|(_, b)| b.dof == crate::scenario::Dof::RotateZ)
        .ok_or_else(|| anyhow!("{}: no vane (a body with dof rot_z)", t.scenario))?;
    let torques: Vec<f64> = (0..t.runs).map(|k| body.torque_n_m * (1.0 + k as f64 * t.perturb)).collect();
    let atoms = crate::lammps::scene_atoms(&scene, &state, t.scenario)?;
    let member_type = atoms.iter().map(|a| a.ty).max().unwrap_or(1);
    let (infile, sr2) = crate::lammps::rigid_infile(&scene, &atoms, member_type, bi)?;
    let file: crate::scenario::schema::ScenarioFile = toml::from_str(&scene.resolved)?;
    let plan = sweep::plan(&file, t.scenario)?;
    let every = scene.sample_every;
    let transient = (plan.transient_s / scene.dt_s).round() as u64;
    let window = ((plan.window_s / scene.dt_s).round() as u64).div_ceil(every) * every;
    let inertia = body.inertia_kg_m2;
    let mut all = Vec::new();
    for &f in &t.frequencies_hz {
        let dir = dir_of(work, f);
        let done = dir.join("ensembles.json");
        if let Ok(b) = std::fs::read(&done) {
            let v: VaneEnsembles =
                serde_json::from_slice(&b).with_context(|| format!("cannot read {}", done.display()))?;
            if complete(t, &v) {
                all.push(v);
                continue;
            }
        }
        std::fs::create_dir_all(&dir)?;
        let axes = [
            Axis { key: "f".into(), values: vec![f] },
            Axis { key: format!("bodies.{bi}.torque_n_m"), values: torques.clone() },
        ];
        let ours = run_sweep(gpu, t.scenario, &t.set, &axes, &state, &dir.join("vibrodem"), p.checkpoint_every)?;
        let fresh = if t.fresh_histories_hz.contains(&f) {
            let st = state.without_histories();
            run_sweep(gpu, t.scenario, &t.set, &axes, &st, &dir.join("vibrodem_fresh"), p.checkpoint_every)?
        } else {
            Vec::new()
        };
        let data = dir.join("vane.data");
        let bodyfile = dir.join("vane.body");
        crate::files::write_atomic(
            &data,
            crate::lammps::data_file(&atoms, scene.domain_lo_m, scene.domain_hi_m)?.as_bytes(),
        )?;
        crate::files::write_atomic(&bodyfile, infile.as_bytes())?;
        let steps = transient + window;
        let runs: Vec<std::sync::Mutex<Option<RunStats>>> = (0..t.runs).map(|_| std::sync::Mutex::new(None)).collect();
        crate::lammps::run_parallel(t.runs, WORKERS, |k| {
            let tq = torques[k];
            let log = dir.join(format!("lammps_{k}.log"));
            let run = match crate::lammps::finished_log(&log, steps) {
                Some(run) => run,
                None => {
                    eprintln!("LAMMPS: vane at {f:.0} Hz, run {k}, T = {tq:e} N m, {steps} steps ({})", log.display());
                    crate::lammps::run(
                        &lmp,
                        Path::new(t.input),
                        &[
                            ("data", data.display().to_string()),
                            ("body", bodyfile.display().to_string()),
                            ("sr2", format!("{sr2:?}")),
                            ("T", format!("{tq:?}")),
                            ("freq", format!("{f:?}")),
                            ("steps", steps.to_string()),
                            ("every", every.to_string()),
                        ],
                        &log,
                    )?
                }
            };
            let after: Vec<_> = run.rows.iter().filter(|x| x.step > transient).collect();
            let om: Vec<f64> = after.iter().filter_map(|x| x.omega_rad_s).collect();
            if om.is_empty() {
                anyhow::bail!("{}: no v_omega column in the thermo rows", log.display());
            }
            let n = om.len() as f64;
            let m = om.iter().sum::<f64>() / n;
            let m2 = om.iter().map(|x| x * x).sum::<f64>() / n;
            let k_j = after.iter().map(|x| x.k_j).sum::<f64>() / after.len() as f64;
            *runs[k].lock().unwrap() = Some((m, 0.5 * inertia * (m2 - m * m), k_j, run.loop_s));
            Ok(())
        })?;
        let runs: Vec<RunStats> = runs.into_iter().map(|r| r.into_inner().unwrap().unwrap()).collect();
        let mut v = VaneEnsembles {
            frequency_hz: f,
            torques_n_m: torques.clone(),
            vibrodem_omega_rad_s: Vec::new(),
            lammps_omega_rad_s: runs.iter().map(|r| r.0).collect(),
            vibrodem_k_v_j: Vec::new(),
            lammps_k_v_j: runs.iter().map(|r| r.1).collect(),
            vibrodem_k_j: Vec::new(),
            lammps_k_j: runs.iter().map(|r| r.2).collect(),
            lammps_loop_s: runs.iter().map(|r| r.3).collect(),
            fresh_omega_rad_s: Vec::new(),
            fresh_k_v_j: Vec::new(),
            fresh_k_j: Vec::new(),
        };
        for tq in &torques {
            let at = |pts: &[PointResult]| -> Result<(f64, f64, f64)> {
                let r = pts
                    .iter()
                    .find(|r| r.params.get(&axes[1].key).is_some_and(|x| (x / tq - 1.0).abs() < 1e-12))
                    .ok_or_else(|| anyhow!("the vibrodem ensemble has no run at T = {tq:e} N m"))?;
                let om = r.vane_omega_rad_s.ok_or_else(|| anyhow!("the vibrodem run at T = {tq:e} N m has no vane"))?;
                Ok((om.mean, r.vane_k_v_j.unwrap_or(f64::NAN), r.k_j.mean))
            };
            let (om, kv, k) = at(&ours)?;
            v.vibrodem_omega_rad_s.push(om);
            v.vibrodem_k_v_j.push(kv);
            v.vibrodem_k_j.push(k);
            if !fresh.is_empty() {
                let (om, kv, k) = at(&fresh)?;
                v.fresh_omega_rad_s.push(om);
                v.fresh_k_v_j.push(kv);
                v.fresh_k_j.push(k);
            }
        }
        crate::files::write_atomic(&done, &serde_json::to_vec_pretty(&v)?)?;
        all.push(v);
    }
    Ok(all)
}

/// The vane comparison: per frequency, both ensembles' means of <Omega>, K_v and K with the
/// difference in combined standard errors, then each run.
pub fn write_vane_lammps(s: &mut String, p: &Profile, r: &Results) {
    let _ = writeln!(s, "\n## The vane against LAMMPS `fix rigid`\n");
    let Some(t) = &p.vane_lammps else {
        let _ = writeln!(s, "This profile has no vane comparison (the standard and full profiles run it).");
        return;
    };
    if r.vane_lammps.is_empty() {
        let _ = writeln!(s, "Not run: `vibrodem report --profile {} --only vane_lammps` (needs `lmp`).", p.name);
        return;
    }
    let _ = writeln!(
        s,
        "`{}` (the flat 2600-grain bed with the paper's vane, no lid; f_1 = 98 Hz at its A = 0.026 mm) and its LAMMPS \
         twin `{}` (the vane as `fix rigid single`, torque only about z, the torque T as tangential `fix addforce` on \
         the members): {} runs per code at each frequency, from the same packing with T (1 + k {:e}), k = 0..{}, {}. \
         Each entry is the ensemble's mean +- its standard error (the runs' spread / sqrt(runs)); z is the difference \
         in combined standard errors. Made by `vibrodem report --profile {} --only vane_lammps`.\n",
        t.scenario,
        t.input,
        t.runs,
        t.perturb,
        t.runs - 1,
        t.set.join(", "),
        p.name
    );
    let _ = writeln!(
        s,
        "| f (Hz) | <Omega> vibrodem (rad/s) | <Omega> LAMMPS (rad/s) | z | K_v vibrodem (J) | K_v LAMMPS (J) | z | \
         K vibrodem (J) | K LAMMPS (J) | z |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let cell = |v: &[f64]| {
        let m = VaneEnsembles::stats(v);
        format!("{:.4e} +- {:.1e}", m.mean, m.se)
    };
    let mut zs = Vec::new();
    let mut fresh_rows = Vec::new();
    for v in &r.vane_lammps {
        let z = [
            VaneEnsembles::z_of(&v.vibrodem_omega_rad_s, &v.lammps_omega_rad_s),
            VaneEnsembles::z_of(&v.vibrodem_k_v_j, &v.lammps_k_v_j),
            VaneEnsembles::z_of(&v.vibrodem_k_j, &v.lammps_k_j),
        ];
        zs.extend(z);
        if !v.fresh_k_v_j.is_empty() {
            let z = [
                VaneEnsembles::z_of(&v.fresh_omega_rad_s, &v.lammps_omega_rad_s),
                VaneEnsembles::z_of(&v.fresh_k_v_j, &v.lammps_k_v_j),
                VaneEnsembles::z_of(&v.fresh_k_j, &v.lammps_k_j),
            ];
            fresh_rows.push(format!(
                "| {:.0}, vibrodem without the packing's histories | {} | {} | {:+.2} | {} | {} | {:+.2} | {} | {} | {:+.2} |",
                v.frequency_hz,
                cell(&v.fresh_omega_rad_s),
                cell(&v.lammps_omega_rad_s),
                z[0],
                cell(&v.fresh_k_v_j),
                cell(&v.lammps_k_v_j),
                z[1],
                cell(&v.fresh_k_j),
                cell(&v.lammps_k_j),
                z[2]
            ));
        }
        let _ = writeln!(
            s,
            "| {:.0} | {} | {} | {:+.2} | {} | {} | {:+.2} | {} | {} | {:+.2} |",
            v.frequency_hz,
            cell(&v.vibrodem_omega_rad_s),
            cell(&v.lammps_omega_rad_s),
            z[0],
            cell(&v.vibrodem_k_v_j),
            cell(&v.lammps_k_v_j),
            z[1],
            cell(&v.vibrodem_k_j),
            cell(&v.lammps_k_j),
            z[2]
        );
    }
    for row in &fresh_rows {
        let _ = writeln!(s, "{row}");
    }
    if !fresh_rows.is_empty() {
        let _ = writeln!(
            s,
            "\nThe rows \"without the packing's histories\" are vibrodem's ensemble run again from the same packing with \
             every contact's tangential history at zero, as LAMMPS starts (its data file carries none); the counts \
             below are of the other rows."
        );
        for v in r.vane_lammps.iter().filter(|v| !v.fresh_k_v_j.is_empty()) {
            let zh = VaneEnsembles::z_of(&v.vibrodem_k_v_j, &v.lammps_k_v_j);
            let zf = VaneEnsembles::z_of(&v.fresh_k_v_j, &v.lammps_k_v_j);
            let zs = VaneEnsembles::z_of(&v.vibrodem_k_v_j, &v.fresh_k_v_j);
            let zk = VaneEnsembles::z_of(&v.fresh_k_j, &v.lammps_k_j);
            let verdict = if zh.abs() >= 2.0 && zf.abs() < 2.0 {
                "the settling histories, which LAMMPS's data file cannot carry, are what separated the codes' K_v"
            } else if zf.abs() >= 2.0 {
                "the codes' K_v differ from the same initial condition too: the gap is not the initial histories alone"
            } else {
                "the codes agree from either start"
            };
            let _ = writeln!(
                s,
                "\n{:.0} Hz: K_v differs from LAMMPS's by {zh:+.2} combined errors from the settled packing and by {zf:+.2} \
                 from the history-free one, and vibrodem's two starts differ by {zs:+.2}: {verdict}. From the history-free \
                 start the grains' K differs from LAMMPS's by {:+.2}% ({zk:+.2} errors).",
                v.frequency_hz,
                100.0 * (VaneEnsembles::stats(&v.fresh_k_j).mean / VaneEnsembles::stats(&v.lammps_k_j).mean - 1.0)
            );
        }
    }
    let worst = zs.iter().cloned().fold(0.0, |a: f64, b| a.max(b.abs()));
    let beyond = zs.iter().filter(|z| z.abs() >= 2.0).count();
    let _ = writeln!(
        s,
        "\n{} of {} comparisons differ by two combined standard errors or more (largest |z| = {worst:.2}; at 95% each, \
         about {:.1} of {} would by chance alone).\n",
        beyond,
        zs.len(),
        0.05 * zs.len() as f64,
        zs.len()
    );
    for v in &r.vane_lammps {
        let _ = writeln!(
            s,
            "{:.0} Hz, run by run:\n\n| run | T (N m) | <Omega> vibrodem / LAMMPS (rad/s) | K_v vibrodem / LAMMPS (J) | \
             LAMMPS loop (s) |\n|---|---|---|---|---|",
            v.frequency_hz
        );
        for k in 0..v.torques_n_m.len() {
            let _ = writeln!(
                s,
                "| {k} | {:.6e} | {:.4} / {:.4} | {:.3e} / {:.3e} | {:.1} |",
                v.torques_n_m[k],
                v.vibrodem_omega_rad_s[k],
                v.lammps_omega_rad_s[k],
                v.vibrodem_k_v_j.get(k).copied().unwrap_or(f64::NAN),
                v.lammps_k_v_j.get(k).copied().unwrap_or(f64::NAN),
                v.lammps_loop_s[k]
            );
        }
        let _ = writeln!(s);
    }
}
