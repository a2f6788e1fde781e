//! The TOML schema of a scenario file. Every table denies unknown keys; units are in the names.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::keys;

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub description: Option<String>,
    pub run: RunSection,
    pub domain: DomainSection,
    #[serde(default)]
    pub effects: EffectsSection,
    /// Contact parameters for pairs of like materials, keyed by material name.
    pub materials: BTreeMap<String, ContactSection>,
    /// Unlike pairs, keyed "a:b" (either order). Every unlike pair that can touch must be given.
    #[serde(default)]
    pub pairs: BTreeMap<String, ContactSection>,
    #[serde(default)]
    pub walls: Vec<WallSection>,
    #[serde(default)]
    pub bodies: Vec<BodySection>,
    pub particles: ParticlesSection,
    #[serde(default)]
    pub prepare: Option<PrepareSection>,
    #[serde(default)]
    pub sweep: Option<SweepSection>,
}

/// `vibrodem prepare`: pour, settle with the container at rest and driving torques off, save.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PrepareSection {
    /// Time step while settling (s); default run.dt_s
    #[serde(default)]
    pub dt_s: Option<f64>,
    #[serde(default)]
    pub max_steps: Option<u64>,
    /// Steps between checks of the kinetic energy
    #[serde(default)]
    pub check_every: Option<u64>,
    /// Settled once grains + bodies hold less kinetic energy than this (J); default 1e-9 J per grain
    #[serde(default)]
    pub settled_ke_j: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    pub dt_s: f64,
    pub steps: u64,
    #[serde(default = "default_sample_every")]
    pub sample_every: u64,
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Verlet skin (m); default 0.1 of the largest diameter.
    #[serde(default)]
    pub skin_m: Option<f64>,
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [f64; 3],
    /// Largest overlap allowed, as a fraction of the smaller radius, before the run stops.
    #[serde(default = "default_max_overlap")]
    pub max_overlap_ratio: f64,
    /// "compensated" (integer units + f32 remainder, default) or "plain" (one f32).
    #[serde(default)]
    pub positions: PositionsKey,
    #[serde(default)]
    pub max_neighbors: Option<u32>,
    /// Fastest impact speed the stability check should assume (m/s); estimated if absent.
    #[serde(default)]
    pub impact_speed_m_s: Option<f64>,
    /// Warn instead of refusing a dt the stability check finds too large.
    #[serde(default)]
    pub allow_large_dt: bool,
    /// Rebuild the neighbour lists as often as they can be: at every build level, every
    /// BUILD_PERIOD (4) steps (a check of history carrying; slow).
    #[serde(default)]
    pub rebuild_every_step: bool,
    /// The order of the grains in GPU memory (src/sim/order.rs); outputs are in input order either way.
    #[serde(default)]
    pub grain_order: GrainOrderKey,
}

// the defaults are the reference's (keys.rs), which docs/scenarios.md prints
fn default_sample_every() -> u64 {
    keys::DEFAULT_SAMPLE_EVERY
}
fn default_seed() -> u64 {
    keys::DEFAULT_SEED
}
fn default_gravity() -> [f64; 3] {
    keys::DEFAULT_GRAVITY_M_S2
}
fn default_max_overlap() -> f64 {
    keys::DEFAULT_MAX_OVERLAP_RATIO
}
/// The order of the grains in GPU memory: by grid cell along a Morton curve (neighbours close in
/// memory), as listed, or (auto) by cell from src/sim/order.rs's CELL_ORDER_FROM grains.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GrainOrderKey {
    #[default]
    Auto,
    Cells,
    Input,
}

/// How positions are stored on the GPU (src/sim/fixed.rs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PositionsKey {
    #[default]
    Compensated,
    Plain,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    pub lo_m: [f64; 3],
    pub hi_m: [f64; 3],
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EffectsSection {
    /// Default: on when any pair has friction.
    #[serde(default)]
    pub rotation: Option<bool>,
    /// Tangential spring with history; default: on when any pair has mu > 0 and k_t > 0.
    #[serde(default)]
    pub tangential_history: Option<bool>,
    /// Energy accounting (E_in, E_damp_n, E_tangential, E_sliding in the series); default on.
    /// Off, its bookkeeping is compiled out of the step and those columns are zero.
    #[serde(default)]
    pub energy_budget: Option<bool>,
    /// The grain-floor collision counter (floor_collisions); default on.
    #[serde(default)]
    pub floor_collisions: Option<bool>,
}

/// Hertz/Mindlin parameters of LAMMPS gran/hertz/history (PHYSICS.md §1).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// Pa
    pub k_n: f64,
    /// Pa
    #[serde(default)]
    pub k_t: f64,
    /// 1/(m s)
    #[serde(default)]
    pub gamma_n: f64,
    /// 1/(m s)
    #[serde(default)]
    pub gamma_t: f64,
    #[serde(default)]
    pub mu: f64,
}

/// A wall; `kind` selects the shape, and each shape takes only its own keys.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum WallSection {
    Plane {
        /// a point on the plane (m)
        point_m: [f64; 3],
        /// normal pointing into the grains' side (normalised on load)
        normal: [f64; 3],
        material: String,
        #[serde(default)]
        motion: Option<MotionSection>,
    },
    /// the inside of a cylinder
    Cylinder {
        /// a point on the axis (m)
        point_m: [f64; 3],
        /// direction of the axis (default [0, 0, 1])
        #[serde(default)]
        axis: Option<[f64; 3]>,
        /// inner radius (m)
        radius_m: f64,
        material: String,
        #[serde(default)]
        motion: Option<MotionSection>,
    },
    /// the upper side of a cone: a conical floor
    Cone {
        /// the apex (m)
        point_m: [f64; 3],
        /// direction of the axis, pointing up (default [0, 0, 1])
        #[serde(default)]
        axis: Option<[f64; 3]>,
        /// angle between the axis and the surface (deg), in (0, 90]; 90 is a flat floor
        half_angle_deg: f64,
        /// true (default) for a floor highest at the apex, false for a funnel lowest there
        #[serde(default)]
        apex_up: Option<bool>,
        material: String,
        #[serde(default)]
        motion: Option<MotionSection>,
    },
}

impl WallSection {
    pub fn material(&self) -> &str {
        match self {
            WallSection::Plane { material, .. }
            | WallSection::Cylinder { material, .. }
            | WallSection::Cone { material, .. } => material,
        }
    }
    pub fn motion(&self) -> Option<&MotionSection> {
        match self {
            WallSection::Plane { motion, .. }
            | WallSection::Cylinder { motion, .. }
            | WallSection::Cone { motion, .. } => motion.as_ref(),
        }
    }
    pub fn point_m(&self) -> [f64; 3] {
        match self {
            WallSection::Plane { point_m, .. }
            | WallSection::Cylinder { point_m, .. }
            | WallSection::Cone { point_m, .. } => *point_m,
        }
    }
}

/// Prescribed motion x(t) = x0 + axis * amplitude_m * sin(2 pi frequency_hz t + phase_rad).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSection {
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    #[serde(default)]
    pub phase_rad: f64,
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
}

fn default_axis() -> [f64; 3] {
    keys::DEFAULT_AXIS
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSection {
    /// CSV with header id,type,x,y,z,vx,vy,vz,wx,wy,wz,radius,mass (SI); path relative to the scenario.
    #[serde(default)]
    pub file: Option<String>,
    #[serde(default)]
    pub list: Option<Vec<ParticleRow>>,
    #[serde(default)]
    pub random: Option<RandomSection>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleRow {
    #[serde(default)]
    pub id: Option<u64>,
    pub material: String,
    pub x_m: [f64; 3],
    #[serde(default)]
    pub v_m_s: [f64; 3],
    #[serde(default)]
    pub w_rad_s: [f64; 3],
    pub radius_m: f64,
    pub mass_kg: f64,
}

/// Seeded random insertion of non-overlapping spheres in a box.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSection {
    pub count: u64,
    pub material: String,
    pub radius_m: f64,
    /// Radii uniform in [radius_m, radius_max_m] if given.
    #[serde(default)]
    pub radius_max_m: Option<f64>,
    #[serde(default)]
    pub mass_kg: Option<f64>,
    #[serde(default)]
    pub density_kg_m3: Option<f64>,
    pub box_lo_m: [f64; 3],
    pub box_hi_m: [f64; 3],
    /// Initial speed, random directions (m/s).
    #[serde(default)]
    pub speed_m_s: f64,
    /// Smallest gap between inserted surfaces (m).
    #[serde(default)]
    pub min_gap_m: f64,
}

/// A rigid body of glued spheres (a clump), integrated as one body on the GPU; `kind` selects
/// the member spheres it is made of, and each kind takes only its own keys.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum BodySection {
    /// one hexagonal layer of spheres filling a disc (a lid)
    Disc {
        name: String,
        /// the disc's centre (m)
        center_m: [f64; 3],
        sphere_radius_m: f64,
        /// radius reached by the outermost spheres' surfaces (m)
        disc_radius_m: f64,
        /// the body's mass (kg); also the mass a member's contacts see (m_eff)
        mass_kg: f64,
        dof: DofKey,
        /// rot_z: moment of inertia about the axis (kg m^2)
        #[serde(default)]
        inertia_kg_m2: Option<f64>,
        /// rot_z: constant driving torque about +z (N m)
        #[serde(default)]
        torque_n_m: f64,
        material: String,
    },
    /// a flat blade of rows x columns spheres overlapping by half a radius, along x
    Vane {
        name: String,
        /// the blade's centre (m)
        center_m: [f64; 3],
        sphere_radius_m: f64,
        /// spheres along the vertical (default 4)
        #[serde(default = "default_rows")]
        rows: u32,
        /// spheres along the blade (default 10)
        #[serde(default = "default_columns")]
        columns: u32,
        mass_kg: f64,
        dof: DofKey,
        #[serde(default)]
        inertia_kg_m2: Option<f64>,
        #[serde(default)]
        torque_n_m: f64,
        material: String,
    },
}

/// The keys every body kind has.
pub struct BodyCommon<'a> {
    pub name: &'a str,
    pub center_m: [f64; 3],
    pub sphere_radius_m: f64,
    pub mass_kg: f64,
    pub dof: DofKey,
    pub inertia_kg_m2: Option<f64>,
    pub torque_n_m: f64,
    pub material: &'a str,
}

impl BodySection {
    pub fn common(&self) -> BodyCommon<'_> {
        match self {
            BodySection::Disc {
                name,
                center_m,
                sphere_radius_m,
                mass_kg,
                dof,
                inertia_kg_m2,
                torque_n_m,
                material,
                ..
            }
            | BodySection::Vane {
                name,
                center_m,
                sphere_radius_m,
                mass_kg,
                dof,
                inertia_kg_m2,
                torque_n_m,
                material,
                ..
            } => BodyCommon {
                name,
                center_m: *center_m,
                sphere_radius_m: *sphere_radius_m,
                mass_kg: *mass_kg,
                dof: *dof,
                inertia_kg_m2: *inertia_kg_m2,
                torque_n_m: *torque_n_m,
                material,
            },
        }
    }
}

fn default_rows() -> u32 {
    keys::DEFAULT_VANE_ROWS
}
fn default_columns() -> u32 {
    keys::DEFAULT_VANE_COLUMNS
}

/// "z": translation along z only (a lid); "rot_z": rotation about the vertical axis through
/// center_m only (a vane)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
pub enum DofKey {
    #[serde(rename = "z")]
    Z,
    #[serde(rename = "rot_z")]
    RotZ,
}

/// `vibrodem sweep`: how each point runs.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSection {
    /// Discarded before averaging (s); default 0.1
    #[serde(default)]
    pub transient_s: Option<f64>,
    /// Averaging window (s); default 0.5
    #[serde(default)]
    pub window_s: Option<f64>,
    /// Grains followed for the MSD; default 20
    #[serde(default)]
    pub tracers: Option<usize>,
    /// Points run side by side as replicas of one simulation; default 16
    #[serde(default)]
    pub batch: Option<usize>,
}
