//! Velocity Verlet for the free grains (shaders/integrate.wgsl): the second half-kick of a step
//! and the first half-kick and drift of the next, fused into one pass, with the fixed-point
//! position update, the health checks, the rebuild trigger and the walls' motion of the level.

use anyhow::Result;

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates};
use crate::gpu::pipeline::{Bound, KernelDef, Resources, Specialisation, R, RW};
use crate::gpu::Gpu;

pub const STEP: KernelDef = KernelDef {
    name: "integrate.step",
    modules: &[wgsl::COMMON, wgsl::WALLS, wgsl::INTEGRATE],
    entry: "step",
    uses: &[
        (SIM, R),
        (CELL_HEAD, RW),
        (WALLS, R),
        (REPLICAS, R),
        (STATUS, RW),
        (WALL_NOW, RW),
        (BUILD_STATE, RW),
        (T_PROPS, R),
        (T_XBUILD, R),
        (S_POS_INT, RW),
        (S_POS_FRAC, RW),
        (S_VEL, RW),
        (S_OMEGA, RW),
        (T_FORCE, R),
        (T_TORQUE, R),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&STEP];

pub struct Integrate {
    step: Bound,
}

impl Integrate {
    pub fn new(gpu: &Gpu, spec: &Specialisation, res: &Resources) -> Result<Self> {
        Ok(Integrate { step: Bound::new(gpu, &STEP, spec, res)? })
    }

    /// One invocation per free grain: what `imm.flags` asks (IMM_SECOND, IMM_FIRST, IMM_WALLS).
    pub fn step(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, groups: [u32; 2]) {
        self.step.dispatch(pass, imm, groups);
    }
}
