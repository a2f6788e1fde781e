//! Observables sampled on the GPU (shaders/observe.wgsl), their names, and their reductions.

pub mod analysis;

/// Scalars of every sample record, in the order observe.wgsl writes them.
pub const BASE_FIELDS: [&str; 18] = [
    "K_J",            // translational kinetic energy, sum m v^2 / 2
    "K_rot_J",        // rotational kinetic energy, sum I w^2 / 2
    "px_kg_m_s",
    "py_kg_m_s",
    "pz_kg_m_s",
    "spin_x_kg_m2_s", // sum I w (spin angular momentum)
    "spin_y_kg_m2_s",
    "spin_z_kg_m2_s",
    "contacts",       // grain-grain pairs in contact
    "max_overlap_m",
    "U_elastic_J",    // Hertz energy stored in grain-grain and grain-wall contacts
    "U_grav_J",       // -sum m g.x
    "wall_contacts",
    // energy since the previous sample (J): what moving walls and driving torques put in, and
    // what contacts take out (normal damping; tangential forces, of which Coulomb sliding)
    "E_in_J",
    "E_damp_n_J",
    "E_tangential_J",
    "E_sliding_J",
    "floor_collisions", // grain-floor (wall 0) contacts begun since the previous sample
];

pub mod field {
    pub const K: usize = 0;
    pub const K_ROT: usize = 1;
    pub const PX: usize = 2;
    pub const SPIN_X: usize = 5;
    pub const CONTACTS: usize = 8;
    pub const MAX_OVERLAP: usize = 9;
    pub const U_ELASTIC: usize = 10;
    pub const U_GRAV: usize = 11;
    pub const WALL_CONTACTS: usize = 12;
    pub const E_IN: usize = 13;
    pub const E_DAMP_N: usize = 14;
    pub const E_TANGENTIAL: usize = 15;
    pub const E_SLIDING: usize = 16;
    pub const FLOOR_COLLISIONS: usize = 17;
    /// x_hi of tracer `t` (then x_lo, y_hi, y_lo).
    pub fn tracer(n_walls: usize, n_bodies: usize, t: usize) -> usize {
        super::BASE_FIELDS.len() + 3 * n_walls + 5 * n_bodies + 4 * t
    }
    /// First of the three components of the force the grains exert on wall `w` (N).
    pub fn wall_force(w: usize) -> usize {
        super::BASE_FIELDS.len() + 3 * w
    }
    /// Field `k` (0: z, 1: v_z, 2: omega_z, 3: contact force z, 4: contact torque z) of body `b`.
    pub fn body(n_walls: usize, b: usize, k: usize) -> usize {
        super::BASE_FIELDS.len() + 3 * n_walls + 5 * b + k
    }
}

pub fn stride(n_walls: usize, n_bodies: usize, n_tracers: usize) -> usize {
    BASE_FIELDS.len() + 3 * n_walls + 5 * n_bodies + 4 * n_tracers
}

/// Per-body fields, after the walls': z of the reference point, v_z, omega_z, and the z force
/// and z torque (about the body's axis) of the members' contacts.
pub const BODY_FIELDS: [&str; 5] = ["z_m", "vz_m_s", "omega_z_rad_s", "fz_N", "tz_N_m"];

pub fn field_names(n_walls: usize, bodies: &[String], n_tracers: usize) -> Vec<String> {
    let mut v: Vec<String> = BASE_FIELDS.iter().map(|s| s.to_string()).collect();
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
