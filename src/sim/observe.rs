//! Sampled observables (shaders/observe.wgsl): one workgroup per replica reduces its spheres in a
//! fixed order into one record of the series buffer. Field names: crate::observe.

use anyhow::Result;

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates};
use crate::gpu::pipeline::{Bound, KernelDef, Resources, Specialisation, R, RW};
use crate::gpu::Gpu;

pub const REDUCE: KernelDef = KernelDef {
    name: "observe.reduce",
    modules: &[wgsl::COMMON, wgsl::RIGID, wgsl::OBSERVE],
    entry: "reduce",
    uses: &[
        (SIM, R),
        (T_PROPS, R),
        (T_POS_INT, R),
        (T_POS_FRAC, R),
        (T_VEL, R),
        (T_OMEGA, R),
        (PAIR_OBS, RW),
        (WALL_OBS, R),
        (REPLICAS, R),
        (SERIES, RW),
        (BODIES, RW),
        (S_WORK, RW),
        (TRACERS, R),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&REDUCE];

pub struct Observe {
    reduce: Bound,
    replicas: u32,
}

impl Observe {
    pub fn new(gpu: &Gpu, spec: &Specialisation, res: &Resources) -> Result<Self> {
        Ok(Observe { reduce: Bound::new(gpu, &REDUCE, spec, res)?, replicas: spec.n_replicas })
    }

    /// Writes the record of every replica into slot `imm.sample`; clears the per-interval
    /// accumulators (energy terms, floor collisions).
    pub fn reduce(&self, pass: &mut wgpu::ComputePass, imm: &Immediates) {
        self.reduce.dispatch(pass, imm, [self.replicas, 1]);
    }
}
