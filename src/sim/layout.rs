//! Host mirrors of the structs in shaders/common.wgsl (same field order, bytemuck::Pod).

use bytemuck::{Pod, Zeroable};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
pub struct SimParams {
    pub grid_lo: [f32; 4],
    pub domain_lo: [f32; 4],
    pub domain_hi: [f32; 4],
    pub grid_dims: [u32; 4],
    pub cell_size_m: f32,
    pub skin_m: f32,
    pub dt_s: f32,
    pub max_overlap_ratio: f32,
    pub unit_m: f32,
    pub _pad: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
pub struct PairParams {
    pub k_n: f32,
    pub k_t: f32,
    pub gamma_n: f32,
    pub gamma_t: f32,
    pub mu: f32,
    pub _pad: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
pub struct ReplicaParams {
    pub gravity: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
pub struct Wall {
    pub point_int: [i32; 4],
    pub point: [f32; 4],
    pub normal: [f32; 4],
    pub axis: [f32; 4],
    pub shape: [f32; 4],
    pub kind: u32,
    pub material: u32,
    pub phase0: u32,
    pub phase_inc: u32,
    pub amplitude_m: f32,
    pub omega_rad_s: f32,
    pub _pad: [f32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
pub struct Body {
    pub pos_int: [i32; 4],
    pub pos_frac: [f32; 4],
    pub force: [f32; 4],
    pub mass_kg: f32,
    pub inertia_kg_m2: f32,
    pub drive_torque_n_m: f32,
    pub vz_int: i32,
    pub vz_frac: f32,
    pub omega_int: i32,
    pub omega_frac: f32,
    pub angle_turns: u32,
    pub angle_frac_turns: f32,
    pub dof: u32,
    pub first: u32,
    pub count: u32,
    pub drive_work_j: f32,
    pub _pad: [u32; 7],
}
pub const DOF_Z: u32 = 1;
pub const DOF_RZ: u32 = 2;
pub const NO_BODY: u32 = 0xffff_ffff;
/// Units of the bodies' fixed-point v_z and omega_z (shaders/common.wgsl).
pub const VZ_UNIT: f64 = 5.960464477539063e-8;
pub const OMEGA_UNIT: f64 = 1.52587890625e-5;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
pub struct Immediates {
    pub step: u32,
    pub sample: u32,
    pub force_rebuild: u32,
    pub update_history: u32,
}

// status word indices and flags (shaders/common.wgsl)
pub const ST_FLAGS: usize = 0;
pub const ST_FIRST_BAD: usize = 1;
pub const ST_N_REBUILDS: usize = 3;
pub const ST_MAX_NBR_SEEN: usize = 4;
pub const ST_MAX_CELL_SEEN: usize = 5;
pub const ST_BAD_STEP: usize = 6;
pub const STATUS_WORDS: usize = 8;
pub const FLAG_DOMAIN: u32 = 1;
pub const FLAG_OVERLAP: u32 = 2;
pub const FLAG_NBR_OVERFLOW: u32 = 4;
pub const FLAG_CELL_OVERFLOW: u32 = 8;

/// The drive phase as a fraction of a cycle in units of 2^-32, advanced by an exact integer
/// increment per step; the GPU and the f64 reference share it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrivePhase {
    pub phase0: u32,
    pub phase_inc: u32,
}

impl DrivePhase {
    pub fn new(frequency_hz: f64, phase_rad: f64, dt_s: f64) -> Self {
        let two32 = 4294967296.0_f64;
        let c0 = (phase_rad / (2.0 * std::f64::consts::PI)).rem_euclid(1.0);
        let inc = (frequency_hz * dt_s).rem_euclid(1.0);
        DrivePhase { phase0: ((c0 * two32).round() as u64 % (1 << 32)) as u32, phase_inc: ((inc * two32).round() as u64 % (1 << 32)) as u32 }
    }
    /// Phase (rad) at time level `step`.
    pub fn phase_at(&self, step: u64) -> f64 {
        let c = self.phase0.wrapping_add((step as u32).wrapping_mul(self.phase_inc));
        2.0 * std::f64::consts::PI * (c as f64 / 4294967296.0)
    }
}

/// Fixed-point position: integer units of `unit_m` plus an f32 remainder (shaders/integrate.wgsl).
/// `unit_m` is the power of two that keeps the largest coordinate of the domain below 2^30 units.
pub fn position_unit(domain_lo: [f64; 3], domain_hi: [f64; 3]) -> f64 {
    let m = domain_lo.iter().chain(&domain_hi).map(|x| x.abs()).fold(1e-6, f64::max);
    2f64.powi((m / (1u64 << 30) as f64).log2().ceil() as i32)
}

/// Splits x into (units, remainder); `compensated = false` keeps everything in the remainder.
pub fn split_position(x: [f64; 3], unit_m: f64, compensated: bool) -> ([i32; 3], [f32; 3]) {
    if !compensated {
        return ([0; 3], x.map(|v| v as f32));
    }
    let q = x.map(|v| (v / unit_m).round());
    ([q[0] as i32, q[1] as i32, q[2] as i32], [0, 1, 2].map(|a| (x[a] - q[a] * unit_m) as f32))
}
const _: () = assert!(std::mem::size_of::<Body>() == 128);
