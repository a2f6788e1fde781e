//! Observables sampled on the GPU (shaders/observe.wgsl), their names, and their reductions.

pub mod analysis;

use crate::gpu::abi;

/// Names of the scalars of every sample record (the series' columns), at the indices of the
/// abi::F_* constants that observe.wgsl writes.
pub const BASE_FIELDS: [(u32, &str); abi::FIELDS_BASE as usize] = [
    (abi::F_K, "K_J"),         // translational kinetic energy, sum m v^2 / 2
    (abi::F_K_ROT, "K_rot_J"), // rotational kinetic energy, sum I w^2 / 2
    (abi::F_PX, "px_kg_m_s"),
    (abi::F_PY, "py_kg_m_s"),
    (abi::F_PZ, "pz_kg_m_s"),
    (abi::F_SPIN_X, "spin_x_kg_m2_s"), // sum I w (spin angular momentum)
    (abi::F_SPIN_Y, "spin_y_kg_m2_s"),
    (abi::F_SPIN_Z, "spin_z_kg_m2_s"),
    (abi::F_CONTACTS, "contacts"), // grain-grain pairs in contact
    (abi::F_MAX_OVERLAP, "max_overlap_m"),
    (abi::F_U_ELASTIC, "U_elastic_J"), // Hertz energy stored in grain-grain and grain-wall contacts
    (abi::F_U_GRAV, "U_grav_J"),       // -sum m g.x
    (abi::F_WALL_CONTACTS, "wall_contacts"),
    // energy since the previous sample (J): what moving walls and driving torques put in, and
    // what contacts take out (normal damping; tangential forces, of which Coulomb sliding)
    (abi::F_E_IN, "E_in_J"),
    (abi::F_E_DAMP_N, "E_damp_n_J"),
    (abi::F_E_TANGENTIAL, "E_tangential_J"),
    (abi::F_E_SLIDING, "E_sliding_J"),
    (abi::F_FLOOR_COLLISIONS, "floor_collisions"), // grain-floor (wall 0) contacts begun since the previous sample
];
const _: () = {
    let mut k = 0;
    while k < BASE_FIELDS.len() {
        assert!(BASE_FIELDS[k].0 as usize == k, "BASE_FIELDS out of order");
        k += 1;
    }
};

/// Record indices as `usize`, for the host's reductions.
pub mod field {
    use crate::gpu::abi;
    pub const K: usize = abi::F_K as usize;
    pub const K_ROT: usize = abi::F_K_ROT as usize;
    pub const PX: usize = abi::F_PX as usize;
    pub const SPIN_X: usize = abi::F_SPIN_X as usize;
    pub const CONTACTS: usize = abi::F_CONTACTS as usize;
    pub const MAX_OVERLAP: usize = abi::F_MAX_OVERLAP as usize;
    pub const U_ELASTIC: usize = abi::F_U_ELASTIC as usize;
    pub const U_GRAV: usize = abi::F_U_GRAV as usize;
    pub const WALL_CONTACTS: usize = abi::F_WALL_CONTACTS as usize;
    pub const E_IN: usize = abi::F_E_IN as usize;
    pub const E_DAMP_N: usize = abi::F_E_DAMP_N as usize;
    pub const E_TANGENTIAL: usize = abi::F_E_TANGENTIAL as usize;
    pub const E_SLIDING: usize = abi::F_E_SLIDING as usize;
    pub const FLOOR_COLLISIONS: usize = abi::F_FLOOR_COLLISIONS as usize;
    const BASE: usize = abi::FIELDS_BASE as usize;
    const PER_BODY: usize = abi::BODY_FIELDS as usize;
    const PER_TRACER: usize = abi::TRACER_FIELDS as usize;
    /// x_hi of tracer `t` (then x_lo, y_hi, y_lo).
    pub fn tracer(n_walls: usize, n_bodies: usize, t: usize) -> usize {
        BASE + 3 * n_walls + PER_BODY * n_bodies + PER_TRACER * t
    }
    /// First of the three components of the force the grains exert on wall `w` (N).
    pub fn wall_force(w: usize) -> usize {
        BASE + 3 * w
    }
    /// Field `k` (0: z, 1: v_z, 2: omega_z, 3: contact force z, 4: contact torque z) of body `b`.
    pub fn body(n_walls: usize, b: usize, k: usize) -> usize {
        BASE + 3 * n_walls + PER_BODY * b + k
    }
}

pub fn stride(n_walls: usize, n_bodies: usize, n_tracers: usize) -> usize {
    field::tracer(n_walls, n_bodies, n_tracers)
}

/// Per-body fields, after the walls': z of the reference point, v_z, omega_z, and the z force
/// and z torque (about the body's axis) of the members' contacts.
pub const BODY_FIELDS: [&str; abi::BODY_FIELDS as usize] = ["z_m", "vz_m_s", "omega_z_rad_s", "fz_N", "tz_N_m"];

pub fn field_names(n_walls: usize, bodies: &[String], n_tracers: usize) -> Vec<String> {
    let mut v: Vec<String> = BASE_FIELDS.iter().map(|f| f.1.to_string()).collect();
    for w in 0..n_walls {
        for c in ["x", "y", "z"] {
            v.push(format!("wall{w}_f{c}_N"));
        }
    }
    for b in bodies {
        for f in BODY_FIELDS {
            v.push(format!("{b}_{f}"));
        }
    }
    for t in 0..n_tracers {
        for f in ["x_hi_m", "x_lo_m", "y_hi_m", "y_lo_m"] {
            v.push(format!("tracer{t}_{f}"));
        }
    }
    v
}

/// One sampled record of one replica.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub step: u64,
    pub t_s: f64,
    pub values: Vec<f64>,
}

impl Sample {
    pub fn get(&self, field: usize) -> f64 {
        self.values[field]
    }
    /// Total mechanical energy K + K_rot + U_elastic + U_grav (J).
    pub fn energy(&self) -> f64 {
        self.get(field::K) + self.get(field::K_ROT) + self.get(field::U_ELASTIC) + self.get(field::U_GRAV)
    }
}
