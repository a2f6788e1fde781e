//! `vibrodem bench`: throughput of the step on the adapter in use, for the bundled default scene
//! and variants of it, measured side by side in one process and reported as ratios.

use std::time::Instant;

use anyhow::Result;

use crate::gpu::Gpu;
use crate::scenario::{self, Scene};
use crate::sim::Simulation;

pub struct Row {
    pub name: String,
    pub spheres: usize,
    pub replicas: usize,
    pub steps_per_s: f64,
    pub particle_steps_per_s: f64,
}

fn default_with(set: &[&str]) -> Result<Scene> {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    scenario::load_str(scenario::DEFAULT_SCENARIO, "<default scenario>", std::path::Path::new("."), &set)
}

/// Steps `steps` after `warmup` steps; returns steps per second of the whole batch.
fn time_steps(gpu: &Gpu, scenes: &[Scene], warmup: u64, steps: u64) -> Result<f64> {
    let mut sim = Simulation::new(gpu, scenes)?;
    sim.advance(warmup, warmup.max(1))?;
    let t = Instant::now();
    sim.advance(steps, steps)?;
    Ok(steps as f64 / t.elapsed().as_secs_f64())
}

pub fn run(gpu: &Gpu, steps: u64) -> Result<Vec<Row>> {
    let warmup = steps / 4;
    let mut rows = Vec::new();
    let mut add = |name: &str, scenes: Vec<Scene>| -> Result<()> {
        let sps = time_steps(gpu, &scenes, warmup, steps)?;
        let n = scenes[0].particles.len() + scenes[0].n_members();
        rows.push(Row {
            name: name.into(),
            spheres: n,
            replicas: scenes.len(),
            steps_per_s: sps,
            particle_steps_per_s: sps * (n * scenes.len()) as f64,
        });
        Ok(())
    };
    let base = default_with(&[])?;
    add("default: 400 grains, friction + rotation, 5 walls", vec![base.clone()])?;
    add(
        "  frictionless (history and rotation compiled out)",
        vec![default_with(&["materials.grain.mu=0", "materials.wall.mu=0", "pairs.grain:wall.mu=0"])?],
    )?;
    add("  no gravity", vec![default_with(&["run.gravity_m_s2=[0.0, 0.0, 0.0]", "run.impact_speed_m_s=0.5"])?])?;
    add("  plain f32 positions", vec![default_with(&["run.positions=plain"])?])?;
    add("  8 replicas in one batch", vec![base.clone(); 8])?;
    add(
        "  2000 grains",
        vec![default_with(&[
            "particles.random.count=2000",
            "particles.random.box_hi_m=[0.02, 0.02, 0.18]",
            "domain.hi_m=[0.021, 0.021, 0.19]",
        ])?],
    )?;
    Ok(rows)
}

pub fn table(gpu: &Gpu, rows: &[Row]) -> String {
    let base = rows.first().map(|r| r.particle_steps_per_s).unwrap_or(1.0);
    let mut s = format!("adapter: {}\n", gpu.describe());
    s += &format!(
        "{:<52} {:>8} {:>8} {:>10} {:>16} {:>8}\n",
        "scene", "spheres", "replicas", "steps/s", "particle-steps/s", "ratio"
    );
    for r in rows {
        s += &format!(
            "{:<52} {:>8} {:>8} {:>10.0} {:>16.3e} {:>8.2}\n",
            r.name,
            r.spheres,
            r.replicas,
            r.steps_per_s,
            r.particle_steps_per_s,
            r.particle_steps_per_s / base
        );
    }
    s
}

/// Per-pass profile of one scene (timestamp queries), with its throughput measured alone
/// (ordinary submissions) and its list statistics.
pub struct Profile {
    pub passes: Vec<(&'static str, f64)>,
    pub step_s: f64,
    pub spheres: usize,
    pub grains: usize,
    pub neighbours_per_sphere: f64,
    pub contacts_per_grain: f64,
    pub gpu_bytes: u64,
    /// neighbour-list rebuilds per profiled step
    pub rebuilds_per_step: f64,
}

pub fn profile_scene(gpu: &Gpu, scene: &Scene, state: Option<&crate::state::State>, steps: u64) -> Result<Profile> {
    let mut sim = Simulation::with_states(gpu, std::slice::from_ref(scene), state.as_slice())?;
    sim.advance(steps / 4 + 1, steps)?;
    let t = Instant::now();
    let got = sim.advance(steps, steps)?;
    let step_s = t.elapsed().as_secs_f64() / steps as f64;
    let r0 = sim.counters.rebuilds;
    let passes = sim.profile(steps)?.unwrap_or_default();
    let rebuilds_per_step = (sim.counters.rebuilds - r0) as f64 / steps as f64;
    let counts = sim.neighbor_counts()?;
    let contacts = got[0].last().map(|s| s.get(crate::observe::field::CONTACTS)).unwrap_or(0.0);
    Ok(Profile {
        passes,
        step_s,
        spheres: sim.n,
        grains: sim.n_grains,
        neighbours_per_sphere: counts.iter().sum::<u32>() as f64 / counts.len() as f64,
        contacts_per_grain: 2.0 * contacts / sim.n_grains as f64,
        gpu_bytes: sim.gpu_bytes(),
        rebuilds_per_step,
    })
}

pub fn profile_table(name: &str, p: &Profile) -> String {
    let sum: f64 = p.passes.iter().map(|x| x.1).sum();
    let mut s = format!(
        "{name}: {} spheres ({} grains), {:.2} neighbours per sphere, {:.2} contacts per grain, {:.0} B of GPU memory per sphere\n",
        p.spheres,
        p.grains,
        p.neighbours_per_sphere,
        p.contacts_per_grain,
        p.gpu_bytes as f64 / p.spheres as f64
    );
    s += &format!(
        "  step: {:.1} us ({:.3e} particle-steps/s); passes timed alone sum to {:.1} us; a rebuild every {:.0} steps\n",
        p.step_s * 1e6,
        p.spheres as f64 / p.step_s,
        sum * 1e6,
        1.0 / p.rebuilds_per_step.max(1e-9)
    );
    for (label, t) in &p.passes {
        s += &format!("  {label:<24} {:>9.1} us {:>6.1}%\n", t * 1e6, 100.0 * t / sum.max(1e-30));
    }
    s
}
