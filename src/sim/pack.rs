//! Scenes (and the states they continue) packed into the GPU's per-sphere arrays: for each
//! replica its grains, then its bodies' member spheres.

use anyhow::{bail, Result};

use super::fixed::split_position;
use super::rigid;
use crate::gpu::abi::Body;
use crate::scenario::Scene;
use crate::state::State;

/// Per-sphere arrays of every replica, [r * N + i].
#[derive(Default)]
pub struct Spheres {
    pub pos_frac: Vec<[f32; 4]>,
    pub pos_int: Vec<[i32; 4]>,
    pub vel: Vec<[f32; 4]>,
    pub omega: Vec<[f32; 4]>,
    /// mass, mass in m_eff, 1/I, material bits
    pub props: Vec<[f32; 4]>,
    /// per member (grains have none)
    pub body_of: Vec<u32>,
    pub local: Vec<[f32; 4]>,
    /// user ids, per replica
    pub ids: Vec<Vec<u64>>,
}

impl Spheres {
    /// Appends one sphere to the current (last) replica.
    pub fn push(&mut self, id: u64, x: ([i32; 3], [f32; 3]), v: [f64; 3], w: [f64; 3], radius: f32, props: [f32; 4]) {
        let (qi, fr) = x;
        self.pos_frac.push([fr[0], fr[1], fr[2], radius]);
        self.pos_int.push([qi[0], qi[1], qi[2], 0]);
        self.vel.push([v[0] as f32, v[1] as f32, v[2] as f32, 0.0]);
        self.omega.push([w[0] as f32, w[1] as f32, w[2] as f32, 0.0]);
        self.props.push(props);
        self.ids.last_mut().expect("a replica").push(id);
    }
}

/// Replicas of one run must share one shape.
pub fn check_same_shape(scenes: &[Scene]) -> Result<()> {
    let s0 = &scenes[0];
    for (k, s) in scenes.iter().enumerate().skip(1) {
        let same = s.particles.len() == s0.particles.len()
            && s.bodies.len() == s0.bodies.len()
            && s.bodies.iter().zip(&s0.bodies).all(|(a, b)| a.members.len() == b.members.len() && a.dof == b.dof)
            && s.n_types() == s0.n_types()
            && s.walls.len() == s0.walls.len()
            && s.effects == s0.effects
            && s.dt_s == s0.dt_s
            && s.positions == s0.positions
            && s.domain_lo_m == s0.domain_lo_m
            && s.domain_hi_m == s0.domain_hi_m
            && s.skin_m == s0.skin_m
            && s.tracers.len() == s0.tracers.len();
        if !same {
            bail!(
                "replica {k} ({}) does not have the shape of replica 0 ({}): N, materials, walls, effects, dt, domain and skin must match",
                s.source,
                s0.source
            );
        }
    }
    Ok(())
}

/// Grains and bodies of every replica. `states` is empty or one per replica.
pub fn pack_spheres(
    scenes: &[Scene],
    states: &[&State],
    unit_m: f64,
    compensated: bool,
    rotation: bool,
) -> (Spheres, Vec<Body>) {
    let mut sp = Spheres::default();
    let mut bodies = Vec::new();
    for (r, s) in scenes.iter().enumerate() {
        sp.ids.push(Vec::new());
        for p in &s.particles {
            let w = if rotation { p.w_rad_s } else { [0.0; 3] };
            let inv_i = if rotation { 1.0 / (0.4 * p.mass_kg * p.radius_m * p.radius_m) } else { 0.0 };
            let props = [p.mass_kg as f32, p.mass_kg as f32, inv_i as f32, f32::from_bits(p.material as u32)];
            sp.push(p.id, split_position(p.x_m, unit_m, compensated), p.v_m_s, w, p.radius_m as f32, props);
        }
        bodies.extend(rigid::pack_bodies(s, states.get(r).copied(), unit_m, compensated, &mut sp));
    }
    (sp, bodies)
}
