//! Velocity Verlet halves (shaders/integrate.wgsl): the first half-kick and the drift, with the
//! fixed-point position update, the health flags and the rebuild trigger; the second half-kick.

use anyhow::Result;

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates};
use crate::gpu::pipeline::{Bound, KernelDef, Specialisation, R, RW};
use crate::gpu::Gpu;

pub const FIRST_HALF: KernelDef = KernelDef {
    name: "integrate.first_half",
    modules: &[wgsl::COMMON, wgsl::RIGID, wgsl::INTEGRATE],
    entry: "first_half",
    uses: &[
        (SIM, R),
        (POS_FRAC, RW),
        (POS_INT, RW),
        (VEL, RW),
        (OMEGA, RW),
        (PROPS, R),
        (FORCE, R),
        (TORQUE, R),
        (X_BUILD, R),
        (REPLICAS, R),
        (STATUS, RW),
        (BODY_OF, R),
        (LOCAL, R),
        (BODIES, R),
    ],
};

pub const SECOND_HALF: KernelDef = KernelDef {
    name: "integrate.second_half",
    modules: &[wgsl::COMMON, wgsl::RIGID, wgsl::INTEGRATE],
    entry: "second_half",
    uses: &[
        (SIM, R),
        (VEL, RW),
        (OMEGA, RW),
        (PROPS, R),
        (FORCE, R),
        (TORQUE, R),
        (REPLICAS, R),
        (BODY_OF, R),
        (LOCAL, R),
        (BODIES, R),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&FIRST_HALF, &SECOND_HALF];

pub struct Integrate {
    first_half: Bound,
    second_half: Bound,
}

impl Integrate {
    pub fn new(gpu: &Gpu, spec: &Specialisation, buffers: &[wgpu::Buffer]) -> Result<Self> {
        Ok(Integrate {
            first_half: Bound::new(gpu, &FIRST_HALF, spec, buffers)?,
            second_half: Bound::new(gpu, &SECOND_HALF, spec, buffers)?,
        })
    }

    pub fn first_half(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, groups: u32) {
        self.first_half.dispatch(pass, imm, groups);
    }

    pub fn second_half(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, groups: u32) {
        self.second_half.dispatch(pass, imm, groups);
    }
}
