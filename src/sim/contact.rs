//! Grain-grain contacts (shaders/contact.wgsl with the contact model of contact_model.wgsl and
//! its sub-models contact_normal_hertz, contact_damping_viscous, contact_tangential_history);
//! the same pass bins the spheres when a list rebuild is due (neighbor.wgsl; the lists are
//! built by neighbor.build_lists, a kernel of its own). Then contact.wall_forces
//! (shaders/contact_walls.wgsl, the geometry of walls.wgsl) adds the walls' forces for the grains
//! the last rebuild found near one.

use anyhow::Result;

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates, PairParams};
use crate::gpu::pipeline::{Bound, KernelDef, Resources, Specialisation, R, RW};
use crate::gpu::Gpu;
use crate::scenario::Scene;

/// The contact model and its sub-models, in the order they build on each other.
pub const MODEL: [&str; 4] = [wgsl::NORMAL_HERTZ, wgsl::DAMPING_VISCOUS, wgsl::TANGENTIAL_HISTORY, wgsl::CONTACT_MODEL];

pub const PAIR_FORCES: KernelDef = KernelDef {
    name: "contact.pair_forces",
    modules: with_contact_model!(wgsl::NEIGHBOR, wgsl::CONTACT),
    entry: "pair_forces",
    uses: &[
        (SIM, R),
        (PAIR_OBS, RW),
        (NBR_COUNT, R),
        (S_HIST, RW),
        (TOUCH, RW),
        (CELL_HEAD, RW),
        (CELL_NEXT, RW),
        (STATUS, RW),
        (S_WORK, RW),
        (BUILD_STATE, RW),
        (BUILD_ARGS, RW),
        (WALL_ARGS, RW),
        (T_POS_INT, R),
        (T_POS_FRAC, R),
        (T_VEL, R),
        (T_OMEGA, R),
        (T_PROPS, R),
        (T_PAIRS, R),
        (S_FORCE, RW),
        (S_TORQUE, RW),
        (S_XBUILD, RW),
        (T_NBR, R),
    ],
};

pub const WALL_FORCES: KernelDef = KernelDef {
    name: "contact.wall_forces",
    modules: with_contact_model!(),
    entry: "wall_forces",
    uses: &[
        (SIM, R),
        (PAIR_OBS, RW),
        (WALL_OBS, RW),
        (WALL_HIST, RW),
        (STATUS, RW),
        (S_WORK, RW),
        (WALL_MASK, R),
        (WALL_NOW, R),
        (WALL_LIST, R),
        (T_POS_INT, R),
        (T_POS_FRAC, R),
        (T_VEL, R),
        (T_OMEGA, R),
        (T_PROPS, R),
        (T_WALLS, R),
        (T_PAIRS, R),
        (S_FORCE, RW),
        (S_TORQUE, RW),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&PAIR_FORCES, &WALL_FORCES];

/// The pair table of each replica, [r * T * T + a * T + b].
pub fn pack_pairs(scenes: &[Scene]) -> Vec<PairParams> {
    let mut out = Vec::new();
    for s in scenes {
        for pc in &s.pairs {
            out.push(PairParams {
                k_n: pc.k_n as f32,
                k_t: pc.k_t as f32,
                gamma_n: pc.gamma_n as f32,
                gamma_t: pc.gamma_t as f32,
                mu: pc.mu as f32,
                _p0: 0.0,
                _p1: 0.0,
                _p2: 0.0,
            });
        }
    }
    out
}

pub struct ContactPass {
    pair_forces: Bound,
    /// absent in a scene without walls
    wall_forces: Option<Bound>,
}

impl ContactPass {
    pub fn new(gpu: &Gpu, spec: &Specialisation, res: &Resources) -> Result<Self> {
        let wall_forces = if spec.n_walls > 0 { Some(Bound::new(gpu, &WALL_FORCES, spec, res)?) } else { None };
        Ok(ContactPass { pair_forces: Bound::new(gpu, &PAIR_FORCES, spec, res)?, wall_forces })
    }

    pub fn pair_forces(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, groups: [u32; 2]) {
        self.pair_forces.dispatch(pass, imm, groups);
    }

    /// One invocation per grain of wall_list, as many workgroups as `args` (wall_args) holds.
    pub fn wall_forces(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, args: &wgpu::Buffer) {
        if let Some(k) = &self.wall_forces {
            k.dispatch_indirect(pass, imm, args);
        }
    }
}
