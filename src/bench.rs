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
    let mut s = table_header(gpu);
    for r in rows {
        s += &table_line(r, base);
    }
    s
}

/// The table's first lines: the adapter and the column names.
pub fn table_header(gpu: &Gpu) -> String {
    format!(
        "adapter: {}\n{:<52} {:>8} {:>8} {:>10} {:>16} {:>8}\n",
        gpu.describe(),
        "scene",
        "spheres",
        "replicas",
        "steps/s",
        "particle-steps/s",
        "ratio"
    )
}

/// One row of the table; `base`: the particle-steps/s its ratio is taken against.
pub fn table_line(r: &Row, base: f64) -> String {
    format!(
        "{:<52} {:>8} {:>8} {:>10.0} {:>16.3e} {:>8.2}\n",
        r.name,
        r.spheres,
        r.replicas,
        r.steps_per_s,
        r.particle_steps_per_s,
        r.particle_steps_per_s / base
    )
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
    /// every buffer and texture with its bytes, largest first
    pub memory: Vec<(&'static str, u64)>,
    /// neighbour-list rebuilds per profiled step
    pub rebuilds_per_step: f64,
    /// the longest list built, and the capacity
    pub longest_list: u32,
    pub list_capacity: u32,
    /// grains within reach of a wall (the wall pass's work)
    pub wall_grains: u32,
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
        memory: sim.memory(),
        rebuilds_per_step,
        longest_list: sim.counters.max_neighbors_seen,
        list_capacity: sim.spec.max_nbr,
        wall_grains: sim.counters.wall_grains,
    })
}

pub fn profile_table(name: &str, p: &Profile) -> String {
    let sum: f64 = p.passes.iter().map(|x| x.1).sum();
    let mut s = format!(
        "{name}: {} spheres ({} grains), {:.2} neighbours per sphere (longest list {} of {}), {:.2} contacts per grain, {} grains near a wall, {:.0} B of GPU memory per sphere\n",
        p.spheres,
        p.grains,
        p.neighbours_per_sphere,
        p.longest_list,
        p.list_capacity,
        p.contacts_per_grain,
        p.wall_grains,
        p.gpu_bytes as f64 / p.spheres as f64
    );
    s += &format!(
        "  step: {:.1} us ({:.3e} particle-steps/s); passes timed alone sum to {:.1} us; {}\n",
        p.step_s * 1e6,
        p.spheres as f64 / p.step_s,
        sum * 1e6,
        if p.rebuilds_per_step > 0.0 {
            format!("a rebuild every {:.0} steps", 1.0 / p.rebuilds_per_step)
        } else {
            "no rebuild in the profiled steps".to_string()
        }
    );
    for (label, t) in &p.passes {
        s += &format!("  {label:<24} {:>9.1} us {:>6.1}%\n", t * 1e6, 100.0 * t / sum.max(1e-30));
    }
    s += "  GPU memory per sphere:";
    let per = |b: u64| b as f64 / p.spheres as f64;
    let (big, small): (Vec<_>, Vec<_>) = p.memory.iter().partition(|m| per(m.1) >= 4.0);
    for (name, b) in &big {
        s += &format!(" {name} {:.0},", per(*b));
    }
    s += &format!(" the other {} {:.1} B\n", small.len(), per(small.iter().map(|m| m.1).sum()));
    s
}

/// A bed of `n` frictionless grains on a cubic lattice (spacing 2.25 R, so no two touch at the
/// start), falling under gravity onto a floor: the largest beds an adapter holds, and the size
/// past the 65,535-workgroup limit of a one-dimensional dispatch.
pub fn lattice_bed(n: usize) -> Result<Scene> {
    let r = 2e-3;
    let spacing = 2.25 * r;
    let side = (n as f64).cbrt().ceil() as usize;
    let ext = side as f64 * spacing;
    let text = format!(
        "name = \"lattice bed of {n} grains\"\n[domain]\nlo_m = [0.0, 0.0, -0.001]\nhi_m = [{e}, {e}, {e}]\n\
         [run]\ndt_s = 2.7e-6\nsteps = 10\nmax_neighbors = 4\nimpact_speed_m_s = 0.5\n\
         [materials.grain]\nk_n = 6.1e7\ngamma_n = 2.9e7\n\
         [[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nmaterial = \"grain\"\n\
         [[particles.list]]\nmaterial = \"grain\"\nx_m = [0.0, 0.0, 0.01]\nradius_m = {r}\nmass_kg = 2.7e-4\n",
        e = ext + 0.002
    );
    let mut s = scenario::load_str(&text, "<lattice bed>", std::path::Path::new("."), &[])?;
    let p0 = s.particles[0].clone();
    s.particles = (0..n)
        .map(|k| {
            let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
            let c = |q: usize| (q as f64 + 0.5) * spacing;
            scenario::Particle { id: k as u64 + 1, x_m: [c(i), c(j), c(l)], ..p0.clone() }
        })
        .collect();
    s.expected_grains = Some(n);
    Ok(s)
}

/// Seconds to set up and seconds per step of `steps` steps of the lattice bed, and its GPU bytes
/// per sphere.
pub fn large_bed(gpu: &Gpu, n: usize, steps: u64) -> Result<(f64, f64, f64)> {
    let s = lattice_bed(n)?;
    let t = Instant::now();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s))?;
    let setup = t.elapsed().as_secs_f64();
    let t = Instant::now();
    sim.advance(steps, steps)?;
    Ok((setup, t.elapsed().as_secs_f64() / steps as f64, sim.gpu_bytes() as f64 / n as f64))
}

/// A dense frictional bed of `n` grains: a face-centred cubic packing (spacing 2.02 R: the
/// partners of a grain all within the skin, none touching) in a box with a floor vibrated at
/// A = 0.026 mm, 200 Hz, under gravity; the paper's contact law and time step. The load of a
/// settled bed (about 12 partners per grain) without the minutes of pouring one. `set`: scenario
/// overrides (`--set`).
pub fn dense_bed(n: usize, set: &[String]) -> Result<Scene> {
    let r = 2e-3;
    let a = 2.02 * r * 2f64.sqrt(); // cubic cell of the fcc lattice
    let cells = ((n as f64 / 4.0).cbrt()).ceil() as usize;
    let (nx, nz) = (cells, (n as f64 / (4.0 * (cells * cells) as f64)).ceil() as usize);
    let ext = nx as f64 * a;
    let height = nz as f64 * a;
    let text = format!(
        "name = \"dense bed of {n} grains\"\n[domain]\nlo_m = [-0.001, -0.001, -0.001]\nhi_m = [{x}, {x}, {z}]\n\
         [run]\ndt_s = 2.7e-6\nsteps = 10\nmax_neighbors = 24\nimpact_speed_m_s = 0.5\n\
         [materials.grain]\nk_n = 6.1e7\nk_t = 1.3e8\ngamma_n = 2.9e7\ngamma_t = 2.3e5\nmu = 0.5\n\
         [[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nmaterial = \"grain\"\n\
         motion = {{ amplitude_m = 2.6e-5, frequency_hz = 200.0 }}\n\
         [[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\nmaterial = \"grain\"\n\
         [[walls]]\nkind = \"plane\"\npoint_m = [{e}, 0.0, 0.0]\nnormal = [-1.0, 0.0, 0.0]\nmaterial = \"grain\"\n\
         [[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nmaterial = \"grain\"\n\
         [[walls]]\nkind = \"plane\"\npoint_m = [0.0, {e}, 0.0]\nnormal = [0.0, -1.0, 0.0]\nmaterial = \"grain\"\n\
         [[particles.list]]\nmaterial = \"grain\"\nx_m = [0.01, 0.01, 0.01]\nradius_m = {r}\nmass_kg = 2.7e-4\n",
        x = ext + 0.001,
        z = height + 0.02,
        e = ext
    );
    let mut s = scenario::load_str(&text, "<dense bed>", std::path::Path::new("."), set)?;
    let p0 = s.particles[0].clone();
    let basis = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]];
    let mut v = Vec::with_capacity(n);
    'fill: for l in 0..nz {
        for j in 0..nx {
            for i in 0..nx {
                for b in basis {
                    if v.len() == n {
                        break 'fill;
                    }
                    let x = [(i as f64 + b[0]) * a + r, (j as f64 + b[1]) * a + r, (l as f64 + b[2]) * a + r];
                    if x[0] > ext - r || x[1] > ext - r {
                        continue;
                    }
                    v.push(scenario::Particle { id: v.len() as u64 + 1, x_m: x, ..p0.clone() });
                }
            }
        }
    }
    // listed in random order, as a poured bed's grains are (their ids follow the list): laying
    // them out in space order is the engine's job (src/sim/order.rs; run.grain_order)
    let mut rng = scenario::insert::Rng::new(n as u64);
    for i in (1..v.len()).rev() {
        v.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
    for (k, p) in v.iter_mut().enumerate() {
        p.id = k as u64 + 1;
    }
    s.particles = v;
    Ok(s)
}

/// One row of the GPU table: steps per second of `scenes` (replicas), timed over `steps` steps
/// after a warm-up, each replica continuing `state` if given.
pub fn time_row(
    gpu: &Gpu,
    name: &str,
    scenes: &[Scene],
    state: Option<&crate::state::State>,
    steps: u64,
) -> Result<Row> {
    let states: Vec<&crate::state::State> = state.map(|s| vec![s; scenes.len()]).unwrap_or_default();
    let mut sim = Simulation::with_states(gpu, scenes, &states)?;
    sim.advance((steps / 5).max(1), steps)?;
    let t = Instant::now();
    sim.advance(steps, steps)?;
    let sps = steps as f64 / t.elapsed().as_secs_f64();
    let n = sim.n;
    Ok(Row {
        name: format!("{name} ({:.0} B/sphere)", sim.gpu_bytes() as f64 / (n * scenes.len()) as f64),
        spheres: n,
        replicas: scenes.len(),
        steps_per_s: sps,
        particle_steps_per_s: sps * (n * scenes.len()) as f64,
    })
}

/// The GPU suite: dense beds of `sizes` grains, and the paper bed with lid (from `paper_state`)
/// batched as `replicas` replicas; `set` overrides the dense beds' keys (the caller's paper bed
/// has them already). Each row is printed as soon as it is measured (ratios to the first row), so
/// that a run stopped at a time limit keeps what it measured; a row that fails is reported on
/// stderr and the suite goes on.
pub fn suite(
    gpu: &Gpu,
    sizes: &[usize],
    paper: Option<(&Scene, &crate::state::State)>,
    replicas: &[usize],
    steps: u64,
    set: &[String],
) -> Result<Vec<Row>> {
    use std::io::Write;
    let mut rows: Vec<Row> = Vec::new();
    let mut out = std::io::stdout();
    write!(out, "{}", table_header(gpu))?;
    out.flush()?;
    let mut emit = |row: Result<Row>, what: &str, rows: &mut Vec<Row>| -> Result<()> {
        match row {
            Ok(r) => {
                let base = rows.first().map(|f| f.particle_steps_per_s).unwrap_or(r.particle_steps_per_s);
                write!(out, "{}", table_line(&r, base))?;
                out.flush()?;
                rows.push(r);
            }
            Err(e) => eprintln!("{what}: {e:#}"),
        }
        Ok(())
    };
    for &n in sizes {
        // a bad scenario key stops the suite; a bed that fails to run (memory, limits) is one row lost
        let s = dense_bed(n, set)?;
        let row = time_row(gpu, &format!("dense bed, {n} grains"), std::slice::from_ref(&s), None, steps);
        emit(row, &format!("dense bed of {n} grains"), &mut rows)?;
    }
    if let Some((scene, st)) = paper {
        for &r in replicas {
            let scenes = vec![scene.clone(); r];
            let row = time_row(gpu, &format!("paper bed + lid x {r}"), &scenes, Some(st), steps);
            emit(row, &format!("paper bed x {r}"), &mut rows)?;
        }
    }
    Ok(rows)
}

/// What one effect costs in the step of `scene` (continuing `state`): the scene as given, then
/// with one effect taken out at a time (the state adjusted to match), timed side by side with
/// the scene's own sampling; the full scene comes first and last (their difference is the drift
/// of the measurement).
pub fn effects(gpu: &Gpu, scene: &Scene, state: &crate::state::State, steps: u64) -> Result<Vec<Row>> {
    let mut variants: Vec<(String, Scene, crate::state::State)> = Vec::new();
    let base = scene.clone();
    let mut with = |name: &str, f: &dyn Fn(&mut Scene, &mut crate::state::State) -> Result<()>| -> Result<()> {
        let (mut s, mut st) = (base.clone(), state.clone());
        f(&mut s, &mut st)?;
        variants.push((name.to_string(), s, st));
        Ok(())
    };
    let desc = format!(
        "{}: {} grains, {} walls, {} bodies, {} tracers, sampled every {} steps",
        scene.name,
        scene.particles.len(),
        scene.walls.len(),
        scene.bodies.len(),
        scene.tracers.len(),
        scene.sample_every
    );
    with(&desc, &|_, _| Ok(()))?;
    with("  - rotation (grains do not spin)", &|s, _| {
        s.effects.rotation = false;
        Ok(())
    })?;
    with("  - tangential history (no tangential force)", &|s, _| {
        s.effects.friction = false;
        Ok(())
    })?;
    with("  - gravity", &|s, _| {
        s.effects.gravity = false;
        s.gravity_m_s2 = [0.0; 3];
        Ok(())
    })?;
    for (w, wall) in scene.walls.iter().enumerate().rev() {
        let kind = format!("{:?}", wall.kind).split([' ', '{', '(']).next().unwrap_or("").to_lowercase();
        with(&format!("  - wall {w} ({kind})"), &|s, st| {
            s.walls.remove(w);
            *st = st.without_wall(w);
            Ok(())
        })?;
    }
    for b in &scene.bodies {
        let name = b.name.clone();
        with(&format!("  - body {name:?} ({} spheres)", b.members.len()), &|s, st| {
            s.bodies.retain(|x| x.name != name);
            *st = st.without_body(&name)?;
            Ok(())
        })?;
    }
    with("  - energy accounting", &|s, _| {
        s.effects.energy = false;
        Ok(())
    })?;
    with("  - floor-collision counter", &|s, _| {
        s.effects.floor_count = false;
        Ok(())
    })?;
    if !scene.tracers.is_empty() {
        with("  - tracers", &|s, _| {
            s.tracers.clear();
            Ok(())
        })?;
    }
    with("  - sampling (one sample per timed block)", &|s, _| {
        s.sample_every = u64::MAX / 4;
        Ok(())
    })?;
    with("  + sampling every step", &|s, _| {
        s.sample_every = 1;
        Ok(())
    })?;
    with("  - everything optional (no rotation, energy, counter, tracers, sampling)", &|s, _| {
        s.effects.rotation = false;
        s.effects.energy = false;
        s.effects.floor_count = false;
        s.tracers.clear();
        s.sample_every = u64::MAX / 4;
        Ok(())
    })?;
    let first = variants[0].clone();
    variants.push(("  (full scene again: the drift of the measurement)".into(), first.1, first.2));
    // all simulations first, then ROUNDS round-robin timings of each, keeping its fastest: a
    // slow spell of the machine then costs one round of one row, not the table
    const ROUNDS: usize = 5;
    let mut sims = Vec::new();
    for (_, s, st) in &variants {
        let mut sim = Simulation::with_states(gpu, std::slice::from_ref(s), &[st])?;
        sim.advance((steps / 5).max(1), s.sample_every.min(steps))?;
        sims.push(sim);
    }
    let mut best = vec![f64::INFINITY; sims.len()];
    for _ in 0..ROUNDS {
        for (k, sim) in sims.iter_mut().enumerate() {
            let t = Instant::now();
            sim.advance(steps, variants[k].1.sample_every.min(steps))?;
            best[k] = best[k].min(t.elapsed().as_secs_f64() / steps as f64);
        }
    }
    Ok(variants
        .iter()
        .zip(&sims)
        .zip(&best)
        .map(|(((name, _, _), sim), &t)| Row {
            name: name.clone(),
            spheres: sim.n,
            replicas: 1,
            steps_per_s: 1.0 / t,
            particle_steps_per_s: sim.n as f64 / t,
        })
        .collect())
}

/// The effects table: each row's step time and its difference from the full scene's.
pub fn effects_table(gpu: &Gpu, rows: &[Row]) -> String {
    let full = 1.0 / rows.first().map(|r| r.steps_per_s).unwrap_or(1.0);
    let again = 1.0 / rows.last().map(|r| r.steps_per_s).unwrap_or(1.0);
    let mut s = format!("adapter: {}\n", gpu.describe());
    s += &format!("{:<76} {:>8} {:>12} {:>12}\n", "scene", "spheres", "us/step", "vs full");
    for r in rows {
        let t = 1.0 / r.steps_per_s;
        s += &format!("{:<76} {:>8} {:>12.1} {:>+11.1}%\n", r.name, r.spheres, t * 1e6, (t / full - 1.0) * 100.0);
    }
    s += &format!(
        "the full scene measured first and last differs by {:+.1}%: smaller differences are noise\n",
        (again / full - 1.0) * 100.0
    );
    s
}
