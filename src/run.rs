//! The `run` job: one scene on the GPU, sampled series, summary, optional dumps. Every result
//! file is staged under a temporary name and renamed only when the run has succeeded.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use crate::files;
use crate::gpu::Gpu;
use crate::observe::{self, Sample};
use crate::output;
use crate::scenario::Scene;
use crate::sim::Simulation;
use crate::state::State;

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub steps: Option<u64>,
    pub dump_every: Option<u64>,
    pub progress: bool,
}

pub struct RunResult {
    pub series: Vec<Sample>,
    pub summary: serde_json::Value,
}

/// Staged result files: removed unless committed.
struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
    committed: bool,
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            for (tmp, _) in &self.files {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

/// Runs `scene`, continuing `start` (a saved state, already applied to the scene) if given.
pub fn run_scene(gpu: &Gpu, scene: &Scene, start: Option<&State>, opt: &RunOptions) -> Result<RunResult> {
    let steps = opt.steps.unwrap_or(scene.steps);
    anyhow::ensure!(steps >= 1, "--steps must be >= 1");
    if let Some(d) = opt.dump_every {
        anyhow::ensure!(d >= 1, "--dump-every must be >= 1");
    }
    std::fs::create_dir_all(&opt.out_dir)
        .with_context(|| format!("cannot create output folder {}", opt.out_dir.display()))?;
    let path = |name: &str| opt.out_dir.join(name);
    let mut staged = Staged { files: Vec::new(), committed: false };

    let t_setup = Instant::now();
    let mut sim = Simulation::with_states(gpu, std::slice::from_ref(scene), start.as_slice())?;
    let setup_s = t_setup.elapsed().as_secs_f64();

    let ids: Vec<u64> = sim.ids(0).to_vec();
    let mut types: Vec<usize> = scene.particles.iter().map(|p| p.material).collect();
    let mut radii: Vec<f64> = scene.particles.iter().map(|p| p.radius_m).collect();
    for b in &scene.bodies {
        types.extend(b.members.iter().map(|_| b.material));
        radii.extend(b.members.iter().map(|m| m.1));
    }
    let mut dump = String::new();
    let mut dump_file = None;
    if opt.dump_every.is_some() {
        let fin = path("dump.lammpstrj");
        let tmp = files::tmp_path(&fin);
        dump_file = Some(std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?);
        staged.files.push((tmp, fin));
    }
    let write_dump = |sim: &Simulation, dump: &mut String, file: &mut Option<std::fs::File>| -> Result<()> {
        if let Some(f) = file {
            use std::io::Write;
            let st = sim.read_state()?;
            let layout = output::DumpLayout {
                lo: scene.domain_lo_m,
                hi: scene.domain_hi_m,
                ids: &ids,
                types: &types,
                radii: &radii,
            };
            output::dump_frame(dump, sim.step, &layout, &st[0]);
            f.write_all(dump.as_bytes())?;
            dump.clear();
        }
        Ok(())
    };

    let mut series = sim.sample_now()?;
    write_dump(&sim, &mut dump, &mut dump_file)?;
    let mut bar = crate::progress::Progress::new(opt.progress, Some(steps), "run");
    let chunk = opt.dump_every.unwrap_or(u64::MAX).min((steps / 100).max(2000)).max(1);
    let t_run = Instant::now();
    let mut done = 0;
    while done < steps {
        let n = chunk.min(steps - done);
        let mut got = sim.advance(n, scene.sample_every)?;
        series.append(&mut got[0]);
        done += n;
        if let Some(d) = opt.dump_every {
            if done % d == 0 {
                write_dump(&sim, &mut dump, &mut dump_file)?;
            }
        }
        bar.update(done, "");
    }
    let run_s = t_run.elapsed().as_secs_f64();
    bar.finish();
    drop(dump_file);

    let names: Vec<String> = scene.bodies.iter().map(|b| b.name.clone()).collect();
    let fields = observe::field_names(scene.walls.len(), &names, scene.tracers.len());
    let last = series.last().cloned();
    let n = scene.particles.len() + scene.n_members();
    let summary = json!({
        "scenario": scene.source,
        "name": scene.name,
        "adapter": gpu.describe(),
        "grains": scene.particles.len(),
        "body_members": scene.n_members(),
        "steps": steps,
        "dt_s": scene.dt_s,
        "simulated_time_s": steps as f64 * scene.dt_s,
        "setup_wall_time_s": setup_s,
        "wall_time_s": run_s,
        "particle_steps_per_s": (n as f64 * steps as f64) / run_s,
        "steps_per_s": steps as f64 / run_s,
        "neighbor_rebuilds": sim.counters.rebuilds,
        "longest_neighbor_list": sim.counters.max_neighbors_seen,
        "neighbor_list_capacity": sim.spec.max_nbr,
        "gpu_bytes_per_sphere": sim.gpu_bytes() as f64 / n as f64,
        "effects": { "rotation": scene.effects.rotation, "tangential_history": scene.effects.friction,
                     "gravity": scene.effects.gravity, "walls": scene.walls.len() },
        "positions": format!("{:?}", scene.positions).to_lowercase(),
        "final": last.as_ref().map(|s| {
            let mut m = serde_json::Map::new();
            m.insert("step".into(), json!(s.step));
            m.insert("t_s".into(), json!(s.t_s));
            for (k, f) in fields.iter().enumerate() { m.insert(f.clone(), json!(s.values[k])); }
            serde_json::Value::Object(m)
        }),
    });
    let csv = output::series_csv(&fields, std::slice::from_ref(&series));
    for (name, bytes) in [("series.csv", csv.into_bytes()), ("summary.json", serde_json::to_vec_pretty(&summary)?)] {
        let fin = path(name);
        let tmp = files::tmp_path(&fin);
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        staged.files.push((tmp, fin));
    }
    for (tmp, fin) in &staged.files {
        std::fs::rename(tmp, fin).with_context(|| format!("cannot rename {} to {}", tmp.display(), fin.display()))?;
    }
    staged.committed = true;
    Ok(RunResult { series, summary })
}
