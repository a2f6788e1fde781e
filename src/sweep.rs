//! `vibrodem sweep`: a grid of scenario points (frequency, amplitude, damping, stiffness or any
//! key), run as replicas side by side in the same dispatches, each reduced to the paper's
//! observables with standard errors. Finished points are kept on disk; an interrupted sweep
//! resumes where it stopped.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;

use crate::files;
use crate::gpu::Gpu;
use crate::observe::analysis::{self, Mean};
use crate::observe::{field, Sample};
use crate::output;
use crate::scenario::{self, schema::ScenarioFile, Dof, Scene};
use crate::sim::Simulation;
use crate::state::State;

/// One swept key and its values.
/// Grains followed for the MSD when sweep.tracers is not given.
pub const DEFAULT_TRACERS: usize = 20;

#[derive(Debug, Clone, PartialEq)]

pub struct Axis {
    pub key: String,
    pub values: Vec<f64>,
}

/// `KEY=a..b:log:n`, `KEY=a..b:lin:n` or `KEY=v1,v2,...`.
pub fn parse_over(spec: &str) -> Result<Axis> {
    let (key, vals) = spec.split_once('=').ok_or_else(|| anyhow!("--over {spec:?}: expected KEY=VALUES"))?;
    let bad = || anyhow!("--over {spec:?}: values are a..b:log:n, a..b:lin:n or v1,v2,...");
    let values = if let Some((range, rest)) = vals.split_once(':') {
        let (a, b) = range.split_once("..").ok_or_else(bad)?;
        let (kind, n) = rest.split_once(':').ok_or_else(bad)?;
        let (a, b): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n < 1 {
            return Err(bad());
        }
        let u = |k: usize| if n == 1 { 0.0 } else { k as f64 / (n - 1) as f64 };
        match kind {
            "log" if a > 0.0 && b > 0.0 => (0..n).map(|k| (a.ln() + u(k) * (b.ln() - a.ln())).exp()).collect(),
            "lin" => (0..n).map(|k| a + u(k) * (b - a)).collect(),
            _ => return Err(bad()),
        }
    } else {
        vals.split(',').map(|v| v.trim().parse::<f64>().map_err(|_| bad())).collect::<Result<Vec<_>>>()?
    };
    Ok(Axis { key: key.trim().to_string(), values })
}

/// The cartesian product of the axes, first axis slowest.
pub fn grid(axes: &[Axis]) -> Vec<Vec<(String, f64)>> {
    let mut pts = vec![Vec::new()];
    for ax in axes {
        let mut next = Vec::new();
        for p in &pts {
            for v in &ax.values {
                let mut q = p.clone();
                q.push((ax.key.clone(), *v));
                next.push(q);
            }
        }
        pts = next;
    }
    pts
}

/// `--set` overrides for one swept key. Aliases: `f` (every moving wall's frequency_hz), `A`
/// (every moving wall's amplitude_m), `gamma_n` (every material and pair, gamma_t scaled with
/// it as in the paper), `k_n` (every material and pair not used by a wall: contact set (a));
/// any other key is a scenario key path.
pub fn overrides_for(file: &ScenarioFile, key: &str, v: f64) -> Vec<String> {
    let moving: Vec<usize> =
        file.walls.iter().enumerate().filter(|(_, w)| w.motion().is_some()).map(|(i, _)| i).collect();
    let wall_mats: Vec<&str> = file.walls.iter().map(|w| w.material()).collect();
    match key {
        "f" => moving.iter().map(|i| format!("walls.{i}.motion.frequency_hz={v:e}")).collect(),
        "A" => moving.iter().map(|i| format!("walls.{i}.motion.amplitude_m={v:e}")).collect(),
        "gamma_n" => {
            let mut o = Vec::new();
            let mut add = |path: String, c: &scenario::schema::ContactSection| {
                o.push(format!("{path}.gamma_n={v:e}"));
                if c.gamma_n > 0.0 {
                    o.push(format!("{path}.gamma_t={:e}", c.gamma_t * v / c.gamma_n));
                }
            };
            for (n, c) in &file.materials {
                add(format!("materials.{n}"), c);
            }
            for (n, c) in &file.pairs {
                add(format!("pairs.{n}"), c);
            }
            o
        }
        "k_n" => {
            let mut o = Vec::new();
            for n in file.materials.keys().filter(|n| !wall_mats.contains(&n.as_str())) {
                o.push(format!("materials.{n}.k_n={v:e}"));
            }
            for n in file.pairs.keys().filter(|n| !n.split(':').any(|m| wall_mats.contains(&m.trim()))) {
                o.push(format!("pairs.{n}.k_n={v:e}"));
            }
            o
        }
        other => vec![format!("{other}={v:e}")],
    }
}

#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct PointResult {
    pub index: usize,
    pub params: BTreeMap<String, f64>,
    pub frequency_hz: f64,
    pub amplitude_m: f64,
    /// Input strength S = (2 pi f)^2 A^2 / (g d)
    pub s: f64,
    /// Peak acceleration Gamma = (2 pi f)^2 A / g
    pub gamma: f64,
    pub k_j: Mean,
    /// Whether K's block-averaging error reached its plateau (else its error is a lower bound)
    #[serde(default)]
    pub k_plateau: bool,
    pub k_rot_j: Mean,
    pub vane_omega_rad_s: Option<Mean>,
    /// I (<Omega^2> - <Omega>^2) / 2
    pub vane_k_v_j: Option<f64>,
    /// K_v's block-averaged standard error
    #[serde(default)]
    pub vane_k_v_se: Option<f64>,
    pub floor_collisions_per_s: Mean,
    pub power_in_w: Mean,
    pub power_dissipated_w: Mean,
    pub power_sliding_w: Mean,
    pub lid_z_m: Option<Mean>,
    /// The largest peaks of the lid height's amplitude spectrum (Hz, m)
    pub lid_peaks: Vec<(f64, f64)>,
    pub tau_c_s: Option<f64>,
    pub s_c_m: Option<f64>,
    pub v_xy_m_s: Option<f64>,
    pub samples: usize,
    pub window_s: f64,
    /// The tracers' XY MSD: (lag in s, m^2)
    #[serde(default)]
    pub msd: Vec<(f64, f64)>,
}

pub struct Plan {
    pub transient_s: f64,
    pub window_s: f64,
    pub tracers: usize,
    pub batch: usize,
}

pub fn plan(file: &ScenarioFile, origin: &str) -> Result<Plan> {
    let s = file.sweep.clone().unwrap_or_default();
    let p = Plan {
        transient_s: s.transient_s.unwrap_or(scenario::keys::DEFAULT_SWEEP_TRANSIENT_S),
        window_s: s.window_s.unwrap_or(scenario::keys::DEFAULT_SWEEP_WINDOW_S),
        tracers: s.tracers.unwrap_or(DEFAULT_TRACERS),
        batch: s.batch.unwrap_or(scenario::keys::DEFAULT_SWEEP_BATCH),
    };
    for (k, v) in
        [("sweep.transient_s", p.transient_s), ("sweep.window_s", p.window_s), ("sweep.batch", p.batch as f64)]
    {
        scenario::keys::check(origin, k, k, v)?;
    }
    Ok(p)
}

/// Reduces one replica's window of samples to the point's observables.
pub fn reduce(scene: &Scene, samples: &[Sample], index: usize, params: BTreeMap<String, f64>) -> PointResult {
    let col = |f: usize| -> Vec<f64> { samples.iter().map(|s| s.get(f)).collect() };
    let nw = scene.walls.len();
    let nb = scene.bodies.len();
    let dt_sample = if samples.len() > 1 { samples[1].t_s - samples[0].t_s } else { 0.0 };
    let span = dt_sample * samples.len() as f64;
    let rate = |f: usize| -> Mean {
        let m = analysis::block_mean(&col(f));
        Mean { mean: m.mean / dt_sample, se: m.se / dt_sample }
    };
    let drive = scene.walls.iter().find_map(|w| w.motion);
    let (f, a) = drive.map(|m| (m.frequency_hz, m.amplitude_m)).unwrap_or((0.0, 0.0));
    let g = scene.gravity_m_s2.iter().map(|x| x * x).sum::<f64>().sqrt();
    let d = 2.0 * scene.particles.iter().map(|p| p.radius_m).sum::<f64>() / scene.particles.len().max(1) as f64;
    let w = 2.0 * std::f64::consts::PI * f;
    let vane = scene.bodies.iter().position(|b| b.dof == Dof::RotateZ);
    let lid = scene.bodies.iter().position(|b| b.dof == Dof::TranslateZ);
    let (omega, k_v) = match vane {
        Some(b) => {
            let om = col(field::body(nw, b, 2));
            let m = analysis::block_mean(&om);
            let m2 = om.iter().map(|x| x * x).sum::<f64>() / om.len().max(1) as f64;
            let i = scene.bodies[b].inertia_kg_m2;
            // K_v's error: the block error of the series whose mean it is, I (Omega - <Omega>)^2 / 2
            let kv = analysis::block_mean(&om.iter().map(|x| 0.5 * i * (x - m.mean).powi(2)).collect::<Vec<_>>());
            (Some(m), Some((0.5 * i * (m2 - m.mean * m.mean), kv.se)))
        }
        None => (None, None),
    };
    let (lid_z, lid_peaks) = match lid {
        Some(b) => {
            let z = col(field::body(nw, b, 0));
            (Some(analysis::block_mean(&z)), analysis::peaks(&analysis::amplitude_spectrum(&z, dt_sample), 5))
        }
        None => (None, Vec::new()),
    };
    let nt = scene.tracers.len();
    let xy: Vec<Vec<[f64; 2]>> = (0..nt)
        .map(|t| {
            let o = field::tracer(nw, nb, t);
            samples.iter().map(|s| [s.get(o) + s.get(o + 1), s.get(o + 2) + s.get(o + 3)]).collect()
        })
        .collect();
    let msd = if nt > 0 { analysis::msd(&xy, dt_sample) } else { Vec::new() };
    let cage = analysis::cage(&msd);
    let diss: Vec<f64> = samples.iter().map(|s| s.get(field::E_DAMP_N) + s.get(field::E_TANGENTIAL)).collect();
    let dm = analysis::block_mean(&diss);
    PointResult {
        index,
        params,
        frequency_hz: f,
        amplitude_m: a,
        s: w * w * a * a / (g * d),
        gamma: w * w * a / g,
        k_j: analysis::block_mean(&col(field::K)),
        k_plateau: analysis::block_plateau(&col(field::K)),
        k_rot_j: analysis::block_mean(&col(field::K_ROT)),
        vane_omega_rad_s: omega,
        vane_k_v_j: k_v.map(|k| k.0),
        vane_k_v_se: k_v.map(|k| k.1),
        floor_collisions_per_s: rate(field::FLOOR_COLLISIONS),
        power_in_w: rate(field::E_IN),
        power_dissipated_w: Mean { mean: dm.mean / dt_sample, se: dm.se / dt_sample },
        power_sliding_w: rate(field::E_SLIDING),
        lid_z_m: lid_z,
        lid_peaks,
        tau_c_s: cage.map(|c| c.0),
        s_c_m: cage.map(|c| c.1),
        v_xy_m_s: cage.map(|c| c.1 / c.0),
        samples: samples.len(),
        window_s: span,
        msd,
    }
}

pub struct SweepInput<'a> {
    pub text: &'a str,
    pub origin: &'a str,
    pub base_dir: &'a Path,
    pub set: &'a [String],
    pub axes: &'a [Axis],
    pub state: Option<&'a State>,
    /// The state file `state` came from (recorded in sweep.json)
    pub state_path: Option<&'a Path>,
    pub out_dir: &'a Path,
    pub batch: Option<usize>,
    /// Write each batch's checkpoint every N steps (DIR/checkpoints/): a rerun continues mid-point
    pub checkpoint_every: Option<u64>,
    /// Run only the I-th of N slices of the grid (0-based I)
    pub shard: Option<(usize, usize)>,
    /// Adapter description, for the points' provenance
    pub adapter: &'a str,
    pub progress: bool,
    /// Frames every N steps of each point into OUT/frames/pNNNN/, committed with the point.
    pub snapshots: Option<&'a crate::render::FrameSpec>,
}

fn point_path(dir: &Path, i: usize) -> PathBuf {
    dir.join("points").join(format!("p{i:04}.json"))
}

/// The identity of a sweep (DIR/sweep.json): a folder only resumes, and `merge` only combines,
/// the same sweep.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SweepId {
    /// hash of the resolved scenario (--set overrides applied), as in provenance
    pub scenario_hash: String,
    pub axes: Vec<(String, Vec<f64>)>,
    pub state: Option<String>,
    pub points: usize,
}

/// The points of slice `i` of `n` of a grid of `len` points (contiguous: batched points share
/// one shape).
pub fn shard_range(len: usize, i: usize, n: usize) -> std::ops::Range<usize> {
    (i * len / n)..((i + 1) * len / n)
}

/// `I/N` (1-based I on the command line), or from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT.
pub fn parse_shard(spec: Option<&str>) -> Result<Option<(usize, usize)>> {
    let bad = |m: String| crate::error::bad_input(anyhow!(m));
    let (i, n) = match spec {
        Some(s) => {
            let (i, n) = s.split_once('/').ok_or_else(|| bad(format!("--shard {s:?}: expected I/N, e.g. 3/16")))?;
            (i.trim().parse::<usize>().ok(), n.trim().parse::<usize>().ok())
        }
        None => match (std::env::var("SLURM_ARRAY_TASK_ID"), std::env::var("SLURM_ARRAY_TASK_COUNT")) {
            (Ok(i), Ok(n)) => {
                let min = std::env::var("SLURM_ARRAY_TASK_MIN").ok().and_then(|m| m.parse::<usize>().ok()).unwrap_or(0);
                (i.parse::<usize>().ok().map(|i| i - min + 1), n.parse().ok())
            }
            _ => return Ok(None),
        },
    };
    match (i, n) {
        (Some(i), Some(n)) if n >= 1 && (1..=n).contains(&i) => Ok(Some((i - 1, n))),
        _ => Err(bad(format!("shard {i:?} of {n:?}: I must be in 1..=N"))),
    }
}

/// The points a sweep folder holds so far (its points/p*.json), in grid order; none for a folder
/// that does not exist.
pub fn finished_points(dir: &Path) -> Result<Vec<PointResult>> {
    let Ok(entries) = std::fs::read_dir(dir.join("points")) else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for e in entries {
        let path = e?.path();
        if path.extension().and_then(|x| x.to_str()) == Some("json") {
            let r: PointResult = serde_json::from_slice(&std::fs::read(&path)?)
                .with_context(|| format!("{} is damaged: delete it to rerun the point", path.display()))?;
            out.push(r);
        }
    }
    out.sort_by_key(|r| r.index);
    Ok(out)
}

fn read_point(dir: &Path, i: usize, params: &BTreeMap<String, f64>) -> Result<Option<PointResult>> {
    let Ok(bytes) = std::fs::read(point_path(dir, i)) else { return Ok(None) };
    let v: serde_json::Value = serde_json::from_slice(&bytes)
        .with_context(|| format!("{} is damaged: delete it to rerun the point", point_path(dir, i).display()))?;
    let same = v["params"]
        .as_object()
        .map(|o| {
            o.len() == params.len()
                && params.iter().all(|(k, x)| {
                    o.get(k).and_then(|y| y.as_f64()).map(|y| (y - x).abs() <= 1e-12 * x.abs()).unwrap_or(false)
                })
        })
        .unwrap_or(false);
    if !same {
        bail!("{} holds another sweep's point {i}: use a new --out folder", point_path(dir, i).display());
    }
    Ok(Some(serde_json::from_value(v).map_err(|e| anyhow!("{}: {e}", point_path(dir, i).display()))?))
}

/// Records the sweep's identity in `dir`, or checks it against the one there.
fn check_identity(dir: &Path, id: &SweepId) -> Result<()> {
    let p = dir.join("sweep.json");
    match std::fs::read(&p) {
        Ok(bytes) => {
            let old: SweepId = serde_json::from_slice(&bytes).map_err(|e| anyhow!("{}: {e}", p.display()))?;
            if &old != id {
                bail!(crate::error::BadInput(format!(
                    "{} belongs to another sweep (scenario {} / axes {:?} / state {:?}, this one {} / {:?} / {:?}): \
                     resume it with the same scenario, --set, --over and --state, or use a new --out folder",
                    p.display(),
                    old.scenario_hash,
                    old.axes,
                    old.state,
                    id.scenario_hash,
                    id.axes,
                    id.state
                )));
            }
            Ok(())
        }
        Err(_) => files::write_atomic(&p, &serde_json::to_vec_pretty(id)?),
    }
}

/// Runs (or resumes) a sweep, or its shard; returns the results of the points it holds, in grid
/// order (all of them once the folder has every point).
pub fn run(gpu: &Gpu, inp: &SweepInput) -> Result<Vec<PointResult>> {
    // the plan and the alias expansion see the scenario with its --set overrides applied
    let resolved =
        scenario::resolved_text(inp.text, inp.origin, inp.base_dir, inp.set).map_err(crate::error::bad_input)?;
    let file: ScenarioFile =
        toml::from_str(&resolved).map_err(|e| crate::error::bad_input(anyhow!("{}: {e}", inp.origin)))?;
    let pl = plan(&file, inp.origin)?;
    let batch = inp.batch.unwrap_or(pl.batch).max(1);
    let pts = grid(inp.axes);
    for d in ["points", "series", "checkpoints"] {
        std::fs::create_dir_all(inp.out_dir.join(d))
            .with_context(|| format!("cannot create {}", inp.out_dir.display()))?;
    }
    let id = SweepId {
        scenario_hash: format!("{:016x}", scenario::text_hash(&resolved)),
        axes: inp.axes.iter().map(|a| (a.key.clone(), a.values.clone())).collect(),
        state: inp.state_path.map(|p| p.display().to_string()),
        points: pts.len(),
    };
    check_identity(inp.out_dir, &id)?;
    files::write_atomic(&inp.out_dir.join(crate::run::RESOLVED), resolved.as_bytes())?;
    let mine = match inp.shard {
        Some((i, n)) => shard_range(pts.len(), i, n),
        None => 0..pts.len(),
    };
    let mut results: Vec<Option<PointResult>> = vec![None; pts.len()];
    let mut todo = Vec::new();
    for (i, p) in pts.iter().enumerate() {
        let params: BTreeMap<String, f64> = p.iter().cloned().collect();
        results[i] = read_point(inp.out_dir, i, &params)?;
        if results[i].is_none() && mine.contains(&i) {
            todo.push(i);
        }
    }
    if inp.progress && todo.len() < mine.len() {
        eprintln!("resuming: {} of {} points already done", mine.len() - todo.len(), mine.len());
    }
    let mut frames = inp.snapshots.map(|s| crate::render::Frames::new(gpu, s)).transpose()?;
    for chunk in todo.chunks(batch) {
        let mut scenes = Vec::new();
        for &i in chunk {
            let mut set: Vec<String> = inp.set.to_vec();
            for (k, v) in &pts[i] {
                set.extend(overrides_for(&file, k, *v));
            }
            let mut s = scenario::load_str(inp.text, inp.origin, inp.base_dir, &set)?;
            if let Some(st) = inp.state {
                st.apply(&mut s, "--state")?;
            }
            s.choose_tracers(pl.tracers);
            scenes.push(s);
        }
        let got = run_batch(gpu, inp, &pl, chunk, &scenes, frames.as_mut())?;
        for (k, &i) in chunk.iter().enumerate() {
            let params: BTreeMap<String, f64> = pts[i].iter().cloned().collect();
            let r = reduce(&scenes[k], &got[k], i, params);
            let names: Vec<String> = scenes[k].bodies.iter().map(|b| b.name.clone()).collect();
            let fields = crate::observe::field_names(scenes[k].walls.len(), &names, scenes[k].tracers.len());
            files::write_atomic(
                &inp.out_dir.join("series").join(format!("p{i:04}.csv")),
                output::series_csv(&fields, std::slice::from_ref(&got[k])).as_bytes(),
            )?;
            let mut v = serde_json::to_value(&r)?;
            v["provenance"] = crate::provenance::record(inp.adapter, &scenes[k]);
            files::write_atomic(&point_path(inp.out_dir, i), &serde_json::to_vec_pretty(&v)?)?;
            results[i] = Some(r);
        }
        let _ = std::fs::remove_file(batch_checkpoint(inp.out_dir, chunk));
        if let Some(f) = &mut frames {
            f.commit()?;
        }
    }
    if results.iter().all(Option::is_some) {
        let all: Vec<PointResult> = results.into_iter().map(|r| r.expect("every point")).collect();
        write_points(inp.out_dir, &all)?;
        return Ok(all);
    }
    Ok(results.into_iter().flatten().collect())
}

fn batch_checkpoint(dir: &Path, chunk: &[usize]) -> PathBuf {
    let name = chunk.iter().map(|i| format!("{i}")).collect::<Vec<_>>().join("-");
    dir.join("checkpoints").join(format!("batch-{name}.bin"))
}

/// Runs one batch of points as replicas (transient, then the sampled window), continuing its
/// checkpoint if one is there; returns each replica's window samples.
fn run_batch(
    gpu: &Gpu,
    inp: &SweepInput,
    pl: &Plan,
    chunk: &[usize],
    scenes: &[Scene],
    mut frames: Option<&mut crate::render::Frames>,
) -> Result<Vec<Vec<Sample>>> {
    let dt = scenes[0].dt_s;
    let every = scenes[0].sample_every;
    let transient = (pl.transient_s / dt).round() as u64;
    let window = ((pl.window_s / dt).round() as u64).div_ceil(every) * every;
    let hashes: Vec<String> = scenes.iter().map(crate::provenance::scenario_hash).collect();
    let ckpt_path = batch_checkpoint(inp.out_dir, chunk);
    if inp.progress {
        eprintln!("points {:?}: {} replicas x ({transient} + {window}) steps", chunk, scenes.len());
    }
    let states: Vec<&State> = inp.state.map(|st| vec![st; scenes.len()]).unwrap_or_default();
    let mut sim = Simulation::with_states(gpu, scenes, &states)?;
    let mut got: Vec<Vec<Sample>> = vec![Vec::new(); scenes.len()];
    if ckpt_path.exists() {
        let c = crate::checkpoint::Checkpoint::load(&ckpt_path, &hashes)?;
        sim.set_gpu_state(c.step, &c.buffers)?;
        got = c.samples;
        if inp.progress {
            eprintln!("continuing points {chunk:?} from their checkpoint at step {}", c.step);
        }
    }
    let mut bar = crate::progress::Progress::new(
        inp.progress,
        Some(transient + window),
        &format!("sweep points {}..={}", chunk[0], chunk[chunk.len() - 1]),
    );
    let end = transient + window;
    // each point's frames (a batch continued from its checkpoint draws none: their numbering
    // would restart)
    let dirs: Vec<PathBuf> = chunk.iter().map(|i| inp.out_dir.join("frames").join(format!("p{i:04}"))).collect();
    if sim.step > 0 {
        frames = None;
    }
    if let Some(f) = frames.as_deref_mut() {
        f.capture(gpu, &sim, scenes, &dirs, 0)?;
    }
    while sim.step < end {
        let next = |e: Option<u64>| e.map(|e| (sim.step / e + 1) * e).unwrap_or(u64::MAX);
        let mut stop = end
            .min(next(inp.checkpoint_every))
            .min(next(Some(20_000)))
            .min(sim.step.saturating_add(crate::render::until_next(frames.as_deref(), sim.step)));
        if sim.step < transient {
            stop = stop.min(transient);
        }
        let in_window = sim.step >= transient;
        let out = sim.advance(stop - sim.step, if in_window { every } else { stop - sim.step })?;
        if in_window {
            for (g, mut v) in got.iter_mut().zip(out) {
                g.append(&mut v);
            }
        }
        if let Some(f) = frames.as_deref_mut() {
            f.capture(gpu, &sim, scenes, &dirs, sim.step)?;
        }
        if let Some(e) = inp.checkpoint_every {
            if sim.step % e == 0 && sim.step < end {
                let c = crate::checkpoint::Checkpoint {
                    scenario_hashes: hashes.clone(),
                    step: sim.step,
                    buffers: sim.gpu_state()?,
                    samples: got.clone(),
                    dump_bytes: None,
                };
                c.save(&ckpt_path)?;
            }
        }
        bar.update(sim.step, if in_window { "window" } else { "transient" });
    }
    bar.finish();
    Ok(got)
}

/// points.json and points.csv of a complete sweep.
pub fn write_points(dir: &Path, results: &[PointResult]) -> Result<()> {
    files::write_atomic(&dir.join("points.json"), &serde_json::to_vec_pretty(results)?)?;
    files::write_atomic(&dir.join("points.csv"), points_csv(results).as_bytes())
}

/// `vibrodem merge`: the points of shards of one sweep (folders with the same sweep.json)
/// gathered into `out` (its points/, series/, points.json, points.csv).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<PointResult>> {
    let bad = |m: String| crate::error::bad_input(anyhow!(m));
    let read_id = |d: &Path| -> Result<SweepId> {
        let p = d.join("sweep.json");
        let b = std::fs::read(&p).map_err(|e| bad(format!("{}: not a sweep folder ({e})", p.display())))?;
        serde_json::from_slice(&b).map_err(|e| bad(format!("{}: {e}", p.display())))
    };
    let first = dirs.first().ok_or_else(|| bad("merge needs at least one sweep folder".into()))?;
    let id = read_id(first)?;
    for d in &dirs[1..] {
        let other = read_id(d)?;
        if other != id {
            return Err(bad(format!(
                "{} and {} hold different sweeps (scenario {} vs {}, axes {:?} vs {:?}): refusing to merge",
                first.display(),
                d.display(),
                id.scenario_hash,
                other.scenario_hash,
                id.axes,
                other.axes
            )));
        }
    }
    let axes: Vec<Axis> = id.axes.iter().map(|(k, v)| Axis { key: k.clone(), values: v.clone() }).collect();
    let pts = grid(&axes);
    for d in ["points", "series"] {
        std::fs::create_dir_all(out.join(d))?;
    }
    let mut results = Vec::new();
    for (i, p) in pts.iter().enumerate() {
        let params: BTreeMap<String, f64> = p.iter().cloned().collect();
        let mut found = None;
        for d in dirs {
            if let Some(r) = read_point(d, i, &params)? {
                if d.as_path() != out {
                    std::fs::copy(point_path(d, i), point_path(out, i))?;
                    let series = d.join("series").join(format!("p{i:04}.csv"));
                    if series.exists() {
                        std::fs::copy(&series, out.join("series").join(format!("p{i:04}.csv")))?;
                    }
                }
                found = Some(r);
                break;
            }
        }
        results.push(found.ok_or_else(|| {
            bad(format!("point {i} of {} is in none of the folders: a shard has not finished", pts.len()))
        })?);
    }
    if dirs.iter().all(|d| d.as_path() != out) {
        files::write_atomic(&out.join("sweep.json"), &serde_json::to_vec_pretty(&id)?)?;
        let resolved = first.join(crate::run::RESOLVED);
        if resolved.exists() {
            std::fs::copy(&resolved, out.join(crate::run::RESOLVED))?;
        }
    }
    write_points(out, &results)?;
    Ok(results)
}

pub fn points_csv(rs: &[PointResult]) -> String {
    let keys: Vec<String> = rs.first().map(|r| r.params.keys().cloned().collect()).unwrap_or_default();
    let mut s = String::from("index");
    for k in &keys {
        s += &format!(",{k}");
    }
    s += ",frequency_hz,amplitude_m,S,Gamma,K_J,K_J_se,K_rot_J,K_rot_J_se,vane_omega_rad_s,vane_omega_rad_s_se,\
          vane_K_v_J,floor_collisions_per_s,floor_collisions_per_s_se,P_in_W,P_in_W_se,P_dissipated_W,\
          P_dissipated_W_se,P_sliding_W,lid_z_m,lid_peak_hz,tau_c_s,S_c_m,v_xy_m_s,samples,window_s\n";
    let o = |x: Option<f64>| x.map(|v| format!("{v}")).unwrap_or_default();
    for r in rs {
        s += &format!("{}", r.index);
        for k in &keys {
            s += &format!(",{}", r.params[k]);
        }
        s += &format!(
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.frequency_hz,
            r.amplitude_m,
            r.s,
            r.gamma,
            r.k_j.mean,
            r.k_j.se,
            r.k_rot_j.mean,
            r.k_rot_j.se,
            o(r.vane_omega_rad_s.map(|m| m.mean)),
            o(r.vane_omega_rad_s.map(|m| m.se)),
            o(r.vane_k_v_j),
            r.floor_collisions_per_s.mean,
            r.floor_collisions_per_s.se,
            r.power_in_w.mean,
            r.power_in_w.se,
            r.power_dissipated_w.mean,
            r.power_dissipated_w.se,
            r.power_sliding_w.mean,
            o(r.lid_z_m.map(|m| m.mean)),
            o(r.lid_peaks.first().map(|p| p.0)),
            o(r.tau_c_s),
            o(r.s_c_m),
            o(r.v_xy_m_s),
            r.samples,
            r.window_s
        );
    }
    s
}
