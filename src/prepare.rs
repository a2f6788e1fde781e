//! `vibrodem prepare`: pour the scene's grains (with its lid and vane in place), let them settle
//! with the container at rest and driving torques off, and save the state once the kinetic
//! energy of grains and bodies is below the scenario's threshold.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};

use crate::gpu::Gpu;
use crate::observe::field;
use crate::progress::Progress;
use crate::scenario::{Dof, Scene};
use crate::sim::Simulation;

pub struct Prepared {
    pub steps: u64,
    pub wall_time_s: f64,
    pub kinetic_j: f64,
    pub body_z_m: Vec<f64>,
    pub grains: usize,
}

/// The scene with its container at rest and its torques off, stepping at prepare.dt_s.
pub fn settling_scene(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.dt_s = scene.prepare.dt_s;
    for w in &mut s.walls {
        w.motion = None;
    }
    for b in &mut s.bodies {
        b.torque_n_m = 0.0;
    }
    s
}

/// Steps until grains and bodies hold less kinetic energy than prepare.settled_ke_j.
fn settle(
    sim: &mut Simulation,
    s: &Scene,
    bar: &mut Progress,
    phase: &str,
    steps: &mut u64,
) -> Result<(f64, Vec<f64>)> {
    let p = &s.prepare;
    let nw = s.walls.len();
    let start = *steps;
    loop {
        let got = sim.advance(p.check_every, p.check_every)?;
        *steps += p.check_every;
        let smp = got[0].last().expect("one sample per check");
        let mut ke = smp.get(field::K) + smp.get(field::K_ROT);
        for (bi, b) in s.bodies.iter().enumerate() {
            let vz = smp.get(field::body(nw, bi, 1));
            let om = smp.get(field::body(nw, bi, 2));
            ke += 0.5 * b.mass_kg * vz * vz + 0.5 * b.inertia_kg_m2 * om * om;
        }
        bar.update(*steps, &format!("{phase}: kinetic energy {ke:.3e} J (target {:.1e} J)", p.settled_ke_j));
        if ke < p.settled_ke_j && *steps - start >= 2 * p.check_every {
            return Ok((ke, (0..s.bodies.len()).map(|bi| smp.get(field::body(nw, bi, 0))).collect()));
        }
        if *steps >= p.max_steps {
            bail!(
                "{}: the bed did not settle ({phase}) within prepare.max_steps = {} steps: kinetic energy {ke:.3e} J, \
                 target prepare.settled_ke_j = {:.3e} J",
                s.source,
                p.max_steps,
                p.settled_ke_j
            );
        }
    }
}

/// Pours and settles with the bodies held; then lowers each lid to just above the grains and
/// lets it (and the grains under it) settle; saves the state.
pub fn prepare(gpu: &Gpu, scene: &Scene, out: &Path, progress: bool) -> Result<Prepared> {
    let t0 = Instant::now();
    // the state's folder first: a settling of minutes must not end in "cannot create"
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create folder {}", dir.display()))?;
    }
    // the settling step is checked like run.dt_s (a sweep's points need not satisfy it)
    let rep = crate::scenario::stability::check(&settling_scene(scene), scene.prepare.impact_speed_m_s);
    if !rep.ok {
        if scene.prepare.allow_large_dt {
            eprintln!("warning: {}: prepare.dt_s: {}", scene.source, rep.message);
        } else {
            bail!(
                "{}: key `prepare.dt_s` = {} is too large: {} (valid: dt_s <= {:.3e})",
                scene.source,
                scene.prepare.dt_s,
                rep.message,
                rep.dt_max_s
            );
        }
    }
    let mut bar = Progress::new(progress, None, "prepare");
    let mut steps = 0;
    let mut held = settling_scene(scene);
    for b in &mut held.bodies {
        b.dof = Dof::Fixed;
    }
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&held))?;
    let (mut ke, mut body_z) = settle(&mut sim, &held, &mut bar, "pouring", &mut steps)?;
    let mut state = sim.snapshot(&held, 0, "")?;
    drop(sim);
    if scene.bodies.iter().any(|b| b.dof == Dof::TranslateZ) {
        // lower every lid onto the bed: its lowest sphere 0.5 mm above the highest grain
        let top = state.grains.iter().map(|g| g.x_m[2] + g.radius_m).fold(f64::NEG_INFINITY, f64::max);
        for (bs, b) in state.bodies.iter_mut().zip(&scene.bodies) {
            if b.dof == Dof::TranslateZ {
                let low = b.members.iter().map(|(o, r)| o[2] - r).fold(f64::INFINITY, f64::min);
                bs.center_m[2] = top + 5e-4 - low;
            }
        }
        let mut free = settling_scene(scene);
        state.apply(&mut free, "<pouring>")?;
        let mut sim = Simulation::with_states(gpu, std::slice::from_ref(&free), &[&state])?;
        (ke, body_z) = settle(&mut sim, &free, &mut bar, "lowering the lid", &mut steps)?;
        state = sim.snapshot(&free, 0, "")?;
    }
    // a prepared bed is at time level 0 of the runs that start from it (the settling steps are
    // not their time: the container was at rest)
    state.step = 0;
    state.forces.clear();
    state.order.clear();
    state.info = format!(
        "prepared from {} ({}) in {steps} steps of {:e} s; kinetic energy {ke:.3e} J",
        scene.source, scene.name, scene.prepare.dt_s
    );
    crate::state::save(out, &state)?;
    bar.finish();
    Ok(Prepared {
        steps,
        wall_time_s: t0.elapsed().as_secs_f64(),
        kinetic_j: ke,
        body_z_m: body_z,
        grains: scene.particles.len(),
    })
}
