//! The `run` job: one scene on the GPU, sampled series, summary, optional dumps and checkpoints.
//!
//! Files in the output folder:
//! - scenario.resolved.toml and run.json (what was asked): written first, so that a killed run
//!   can be resumed (`vibrodem run --resume DIR`);
//! - checkpoint.bin every --checkpoint-every steps (atomic); removed when the run succeeds;
//! - dump.lammpstrj[.gz] grows as dump.lammpstrj[.gz].partial (a resumed run truncates it to
//!   the checkpoint's length) and takes its name when the run succeeds;
//! - final.state (the grains, bodies and tangential histories at the last step, in the format
//!   `vibrodem prepare` writes, with the time level reached), series.csv and summary.json,
//!   written (atomically) only when the run has succeeded: `run --state DIR/final.state`
//!   continues the packing, `snapshot DIR` draws it when there is no dump, `export` reads it.
//!
//! A run that starts from a state continues at the state's time level: `--steps N` (or
//! run.steps) are N more steps, from level s to s + N, so that the walls' drive phase, the sample
//! times and the list-build period carry on as in one run of s + N steps.
//!
//! A run that fails with an error leaves no result file (one that went unstable leaves
//! last_good.state); a run that is killed leaves its checkpoint and partial dump for resuming.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::checkpoint::Checkpoint;
use crate::files;
use crate::gpu::Gpu;
use crate::observe::{self, Sample};
use crate::output;
use crate::provenance;
use crate::scenario::{self, Scene};
use crate::sim::Simulation;
use crate::state::State;

/// What a run was asked to do (DIR/run.json), so that `--resume DIR` does the same.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunOptions {
    #[serde(skip)]
    pub out_dir: PathBuf,
    pub steps: Option<u64>,
    pub dump_every: Option<u64>,
    /// the dump's file name in the folder; ending in .gz: compressed (one gzip member per frame)
    pub dump_name: String,
    pub checkpoint_every: Option<u64>,
    /// The state file the run started from (provenance; a resumed run starts from its checkpoint
    /// or, if it was killed before the first one, from this state again).
    pub state: Option<PathBuf>,
    #[serde(skip)]
    pub progress: bool,
    /// Frames every N steps into OUT/frames/ (staged like the other results). Not kept in
    /// run.json: a resumed run draws no frames (their numbering would restart).
    #[serde(skip)]
    pub snapshots: Option<crate::render::FrameSpec>,
}

pub struct RunResult {
    pub series: Vec<Sample>,
    pub summary: serde_json::Value,
}

pub const RESOLVED: &str = "scenario.resolved.toml";
pub const RUN_JSON: &str = "run.json";
pub const CHECKPOINT: &str = "checkpoint.bin";
/// The state a successful run ends with.
pub const FINAL: &str = "final.state";

fn partial(p: &Path) -> PathBuf {
    let mut n = p.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    n.push(".partial");
    p.with_file_name(n)
}

/// The dump being written: frames appended to the .partial file.
struct Dump {
    file: std::fs::File,
    path: PathBuf,
    gz: bool,
    bytes: u64,
    layout: (Vec<u64>, [f64; 3], [f64; 3]),
}

impl Dump {
    fn frame(&mut self, sim: &Simulation) -> Result<()> {
        let st = sim.read_state()?;
        let props = sim.sphere_props()?;
        let (ids, lo, hi) = &self.layout;
        let mols = sim.molecule_ids();
        let layout = output::DumpLayout { lo: *lo, hi: *hi, ids, mols: &mols[0] };
        let mut text = String::new();
        output::dump_frame(&mut text, sim.step, sim.step as f64 * sim.dt_s, &layout, &st[0], &props[0]);
        let bytes = if self.gz {
            let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
            e.write_all(text.as_bytes())?;
            e.finish()?
        } else {
            text.into_bytes()
        };
        self.file.write_all(&bytes).with_context(|| format!("cannot write {}", self.path.display()))?;
        self.bytes += bytes.len() as u64;
        Ok(())
    }
}

/// Runs `scene`, continuing `start` (a saved state, already applied to the scene) if given.
pub fn run_scene(gpu: &Gpu, scene: &Scene, start: Option<&State>, opt: &RunOptions) -> Result<RunResult> {
    if let Some(s) = &opt.snapshots {
        crate::render::Renderer::check_size(gpu, s.options.size)?; // bad input: before any file
    }
    begin(scene, opt)?;
    execute(gpu, scene, start, None, opt)
}

/// Continues the run in `dir` from its last checkpoint (or from its start, if it was killed
/// before the first one).
pub fn resume(gpu: &Gpu, dir: &Path, progress: bool) -> Result<RunResult> {
    let bad = |m: String| crate::error::bad_input(anyhow::anyhow!(m));
    let text = std::fs::read_to_string(dir.join(RESOLVED))
        .map_err(|e| bad(format!("{}: not a run folder to resume ({e})", dir.join(RESOLVED).display())))?;
    let mut opt: RunOptions = serde_json::from_slice(
        &std::fs::read(dir.join(RUN_JSON))
            .map_err(|e| bad(format!("{}: cannot read ({e})", dir.join(RUN_JSON).display())))?,
    )
    .map_err(|e| bad(format!("{}: {e}", dir.join(RUN_JSON).display())))?;
    opt.out_dir = dir.to_path_buf();
    opt.progress = progress;
    let origin = dir.join(RESOLVED).display().to_string();
    let mut scene = scenario::load_str(&text, &origin, Path::new("."), &[])?;
    let start = match &opt.state {
        Some(p) => {
            let st = State::load(p)?;
            st.apply(&mut scene, &p.display().to_string())?;
            Some(st)
        }
        None => None,
    };
    if dir.join("summary.json").exists() && !dir.join(CHECKPOINT).exists() {
        bail!(bad(format!(
            "{}: this run has finished (summary.json is there); nothing to resume. To go on from where it \
             ended: vibrodem run SCENARIO --state {} --out NEW_FOLDER",
            dir.display(),
            dir.join(FINAL).display()
        )));
    }
    let ckpt = match dir.join(CHECKPOINT).exists() {
        true => Some(Checkpoint::load(&dir.join(CHECKPOINT), &[provenance::scenario_hash(&scene)])?),
        false => None,
    };
    execute(gpu, &scene, start.as_ref(), ckpt, &opt)
}

/// Writes what the run is asked to do into its folder.
fn begin(scene: &Scene, opt: &RunOptions) -> Result<()> {
    let steps = opt.steps.unwrap_or(scene.steps);
    anyhow::ensure!(steps >= 1, "--steps must be >= 1");
    let dump_ok = !opt.dump_name.is_empty() && !opt.dump_name.contains('/') && !opt.dump_name.ends_with(".partial");
    if !dump_ok {
        bail!(crate::error::BadInput(format!("--dump {:?}: a file name inside the output folder", opt.dump_name)));
    }
    for (name, v) in [("--dump-every", opt.dump_every), ("--checkpoint-every", opt.checkpoint_every)] {
        if v == Some(0) {
            bail!(crate::error::BadInput(format!("{name} must be >= 1 (steps)")));
        }
    }
    if let Some(st) = &opt.state {
        let same = |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        let parent = st.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if st.file_name().is_some_and(|n| n == FINAL) && same(parent, &opt.out_dir) {
            bail!(crate::error::BadInput(format!(
                "--state {}: the run would replace the state it starts from (and could not be resumed): give \
                 another --out",
                st.display()
            )));
        }
    }
    std::fs::create_dir_all(&opt.out_dir)
        .with_context(|| format!("cannot create output folder {}", opt.out_dir.display()))?;
    for stale in [CHECKPOINT, LAST_GOOD, FINAL, "series.csv", "summary.json"] {
        let _ = std::fs::remove_file(opt.out_dir.join(stale));
    }
    files::write_atomic(&opt.out_dir.join(RESOLVED), scene.resolved.as_bytes())?;
    files::write_atomic(&opt.out_dir.join(RUN_JSON), &serde_json::to_vec_pretty(opt)?)
}

/// The GPU's buffers at a step that passed its checks.
type GoodState = (u64, Vec<(u32, Vec<u8>)>);

/// File an unstable run leaves behind: its state at the last tick that passed its checks.
pub const LAST_GOOD: &str = "last_good.state";

fn save_last_good(
    sim: &mut Simulation,
    scene: &Scene,
    step: u64,
    bufs: &[(u32, Vec<u8>)],
    p: PathBuf,
) -> Result<PathBuf> {
    sim.set_gpu_state(step, bufs)?;
    let st = sim.snapshot(scene, 0, &format!("last good state of {} at step {step}", scene.source))?;
    crate::state::save(&p, &st)?;
    Ok(p)
}

fn execute(
    gpu: &Gpu,
    scene: &Scene,
    start: Option<&State>,
    ckpt: Option<Checkpoint>,
    opt: &RunOptions,
) -> Result<RunResult> {
    let steps = opt.steps.unwrap_or(scene.steps);
    // a state continues at its time level: `steps` more steps from there
    let first_step = start.map_or(0, |s| s.step);
    let end = first_step + steps;
    if end > u32::MAX as u64 {
        bail!(crate::error::BadInput(format!(
            "the state is at step {first_step}; {steps} more would pass the {} steps a run may reach",
            u32::MAX
        )));
    }
    let path = |name: &str| opt.out_dir.join(name);
    let t_setup = Instant::now();
    let mut sim = Simulation::continuing(gpu, std::slice::from_ref(scene), start.as_slice())?;
    let resumed_from = ckpt.as_ref().map(|c| c.step);
    let mut series = match &ckpt {
        Some(c) => {
            sim.set_gpu_state(c.step, &c.buffers)?;
            c.samples[0].clone()
        }
        None => sim.sample_now()?,
    };
    let setup_s = t_setup.elapsed().as_secs_f64();

    let dump_fin = path(&opt.dump_name);
    let gz = opt.dump_name.ends_with(".gz");
    let mut dump = match opt.dump_every {
        None => None,
        Some(_) => {
            let p = partial(&dump_fin);
            let file = match &ckpt {
                Some(c) => {
                    let f = std::fs::OpenOptions::new()
                        .write(true)
                        .open(&p)
                        .with_context(|| format!("cannot reopen {}", p.display()))?;
                    f.set_len(c.dump_bytes.unwrap_or(0))?;
                    let mut f = f;
                    std::io::Seek::seek(&mut f, std::io::SeekFrom::End(0))?;
                    f
                }
                None => std::fs::File::create(&p).with_context(|| format!("cannot create {}", p.display()))?,
            };
            let layout = (sim.ids(0).to_vec(), scene.domain_lo_m, scene.domain_hi_m);
            let bytes = ckpt.as_ref().and_then(|c| c.dump_bytes).unwrap_or(0);
            Some(Dump { file, path: p, gz, bytes, layout })
        }
    };
    // frames (staged like the other results; a resumed run draws none: see RunOptions)
    let mut frames = opt.snapshots.as_ref().map(|s| crate::render::Frames::new(gpu, s)).transpose()?;
    let frames_dir = [path("frames")];
    let mut last_good = None;
    let result = (|last_good: &mut Option<GoodState>| -> Result<(f64, u64)> {
        if ckpt.is_none() {
            if let Some(d) = &mut dump {
                d.frame(&sim)?;
            }
            if let Some(f) = &mut frames {
                f.capture(gpu, &sim, std::slice::from_ref(scene), &frames_dir, 0)?;
            }
        }
        let mut bar = crate::progress::Progress::new(opt.progress, Some(steps), "run");
        let tick = (steps / 100).max(2000);
        let t_run = Instant::now();
        let first = sim.step;
        // the GPU's state at the last tick that passed its checks: written out as
        // last_good.state if the run goes unstable, so the moment before can be inspected
        *last_good = Some((sim.step, sim.gpu_state()?));
        while sim.step < end {
            let next = |every: Option<u64>| every.map(|e| (sim.step / e + 1) * e).unwrap_or(u64::MAX);
            let stop = end
                .min(next(opt.dump_every))
                .min(next(opt.checkpoint_every))
                .min(next(Some(tick)))
                .min(sim.step.saturating_add(crate::render::until_next(frames.as_ref(), sim.step)));
            let mut got = sim.advance(stop - sim.step, scene.sample_every)?;
            series.append(&mut got[0]);
            if let (Some(d), Some(every)) = (&mut dump, opt.dump_every) {
                if sim.step % every == 0 {
                    d.frame(&sim)?;
                }
            }
            if let Some(f) = &mut frames {
                f.capture(gpu, &sim, std::slice::from_ref(scene), &frames_dir, sim.step)?;
            }
            if let Some(every) = opt.checkpoint_every {
                if sim.step % every == 0 && sim.step < end {
                    if let Some(d) = &mut dump {
                        d.file.sync_data()?;
                    }
                    Checkpoint {
                        scenario_hashes: vec![provenance::scenario_hash(scene)],
                        step: sim.step,
                        buffers: sim.gpu_state()?,
                        samples: vec![series.clone()],
                        dump_bytes: dump.as_ref().map(|d| d.bytes),
                    }
                    .save(&path(CHECKPOINT))?;
                }
            }
            if sim.step % tick == 0 {
                *last_good = Some((sim.step, sim.gpu_state()?));
            }
            bar.update(sim.step - first_step, "");
        }
        bar.finish();
        // the frames' rendering is not the engine's time
        let run_s = t_run.elapsed().as_secs_f64() - frames.as_ref().map_or(0.0, |f| f.seconds);
        Ok((run_s, sim.step - first))
    })(&mut last_good);
    let (run_s, stepped) = match result {
        Ok(x) => x,
        Err(e) => {
            // an error (not a kill): no half-written results, and nothing to resume
            if let Some(d) = dump.take() {
                let _ = std::fs::remove_file(&d.path);
            }
            for f in [CHECKPOINT, RESOLVED, RUN_JSON] {
                let _ = std::fs::remove_file(path(f));
            }
            if e.chain().any(|c| c.is::<crate::error::Unstable>()) {
                if let Some((step, bufs)) = last_good {
                    let saved = save_last_good(&mut sim, scene, step, &bufs, path(LAST_GOOD));
                    let note = match saved {
                        Ok(p) => format!(
                            "the state at step {step}, the last that passed its checks, is in {} \
                             (vibrodem export it, or run from it with --state)",
                            p.display()
                        ),
                        Err(w) => format!("the last good state could not be saved: {w:#}"),
                    };
                    return Err(anyhow::Error::new(crate::error::Unstable(format!("{e:#}\n{note}"))));
                }
            }
            return Err(e);
        }
    };

    let names: Vec<String> = scene.bodies.iter().map(|b| b.name.clone()).collect();
    let fields = observe::field_names(scene.walls.len(), &names, scene.tracers.len());
    let last = series.last().cloned();
    let n = scene.particles.len() + scene.n_members();
    let summary = json!({
        "provenance": provenance::record(&gpu.describe(), scene),
        "scenario": scene.source,
        "name": scene.name,
        "adapter": gpu.describe(),
        "grains": scene.particles.len(),
        "body_members": scene.n_members(),
        "steps": steps,
        "first_step": first_step,
        "last_step": end,
        "resumed_from_step": resumed_from,
        "dt_s": scene.dt_s,
        "simulated_time_s": steps as f64 * scene.dt_s,
        "setup_wall_time_s": setup_s,
        "wall_time_s": run_s,
        "particle_steps_per_s": (n as f64 * stepped as f64) / run_s,
        "steps_per_s": stepped as f64 / run_s,
        "neighbor_rebuilds": sim.counters.rebuilds,
        "longest_neighbor_list": sim.counters.max_neighbors_seen,
        "neighbor_list_capacity": sim.spec.max_nbr,
        "gpu_bytes_per_sphere": sim.gpu_bytes() as f64 / n as f64,
        "effects": { "rotation": scene.effects.rotation, "tangential_history": scene.effects.friction,
                     "gravity": scene.effects.gravity, "walls": scene.walls.len(),
                     "energy_budget": scene.effects.energy, "floor_collisions": scene.effects.floor_count },
        "positions": format!("{:?}", scene.positions).to_lowercase(),
        "final_state": FINAL,
        "final": last.as_ref().map(|s| {
            let mut m = serde_json::Map::new();
            m.insert("step".into(), json!(s.step));
            m.insert("t_s".into(), json!(s.t_s));
            for (k, f) in fields.iter().enumerate() { m.insert(f.clone(), json!(s.values[k])); }
            serde_json::Value::Object(m)
        }),
    });
    let csv = output::series_csv(&fields, std::slice::from_ref(&series));
    let fin = sim.snapshot(scene, 0, &format!("final state of {} ({}) at step {end}", scene.source, scene.name))?;
    if let Some(d) = dump.take() {
        d.file.sync_all().ok();
        std::fs::rename(&d.path, &dump_fin)
            .with_context(|| format!("cannot rename {} to {}", d.path.display(), dump_fin.display()))?;
    }
    crate::state::save(&path(FINAL), &fin)?;
    files::write_atomic(&path("series.csv"), csv.as_bytes())?;
    files::write_atomic(&path("summary.json"), &serde_json::to_vec_pretty(&summary)?)?;
    let _ = std::fs::remove_file(path(CHECKPOINT));
    if let Some(f) = &mut frames {
        f.commit()?;
    }
    Ok(RunResult { series, summary })
}
