//! The kernel interface, written once.
//!
//! Every kernel's WGSL starts with the header that [`header`] generates from this module: the
//! structs (from their Rust mirrors below), the constants (status words, flags, wall kinds,
//! sample-record fields), the override constants and every binding. A kernel then declares which
//! bindings it uses and whether it writes them (`src/gpu/pipeline.rs`); the pipeline builder
//! checks that declaration against what naga finds the entry point touching, and gives the
//! pipeline exactly those bindings, read-only where the kernel only reads. The unit tests check
//! every struct's size and field offsets against naga's layout of the generated WGSL.

use bytemuck::{Pod, Zeroable};

/// A struct shared by the host and the kernels.
pub trait GpuStruct: Pod {
    const NAME: &'static str;
    /// Its WGSL declaration.
    const WGSL: &'static str;
    /// (field, byte offset, byte size) of the Rust layout.
    fn fields() -> Vec<(&'static str, usize, usize)>;
}

/// Declares a `#[repr(C)]` Pod struct and its WGSL twin from one field list
/// (`name: RustType => "WgslType"`); doc comments become WGSL comments.
macro_rules! gpu_struct {
    ($(#[doc = $sd:literal])* $name:ident { $( $(#[doc = $d:literal])* $f:ident : $rt:ty => $wt:literal ),* $(,)? }) => {
        $(#[doc = $sd])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
        pub struct $name { $( $(#[doc = $d])* pub $f: $rt ),* }
        impl GpuStruct for $name {
            const NAME: &'static str = stringify!($name);
            const WGSL: &'static str = concat!(
                "struct ", stringify!($name), " {\n",
                $( "    ", stringify!($f), ": ", $wt, ",", $(" //", $d,)* "\n", )*
                "}\n");
            fn fields() -> Vec<(&'static str, usize, usize)> {
                vec![ $( (stringify!($f), std::mem::offset_of!($name, $f), std::mem::size_of::<$rt>()) ),* ]
            }
        }
    };
}

gpu_struct! {
    /// Constants of a run (uniform).
    SimParams {
        /// xyz: lower corner of the cell grid (m)
        grid_lo: [f32; 4] => "vec4<f32>",
        /// xyz: a grain outside [domain_lo, domain_hi] stops the run (m)
        domain_lo: [f32; 4] => "vec4<f32>",
        domain_hi: [f32; 4] => "vec4<f32>",
        /// xyz: cell counts; w: cells per replica
        grid_dims: [u32; 4] => "vec4<u32>",
        cell_size_m: f32 => "f32",
        skin_m: f32 => "f32",
        dt_s: f32 => "f32",
        /// xi / min(R_i, R_j) above this stops the run
        max_overlap_ratio: f32 => "f32",
        /// length of one integer position unit (a power of two, m)
        unit_m: f32 => "f32",
        /// a grain this far from where the lists were built triggers a rebuild (m): 3/4 of
        /// half the skin, so the old lists stay exact while the new ones are built
        trigger_m: f32 => "f32",
        _p1: f32 => "f32",
        _p2: f32 => "f32",
    }
}

gpu_struct! {
    /// Contact parameters of one ordered pair of material types (a symmetric table per replica).
    PairParams {
        /// Pa
        k_n: f32 => "f32",
        /// Pa
        k_t: f32 => "f32",
        /// 1/(m s)
        gamma_n: f32 => "f32",
        /// 1/(m s)
        gamma_t: f32 => "f32",
        mu: f32 => "f32",
        _p0: f32 => "f32",
        _p1: f32 => "f32",
        _p2: f32 => "f32",
    }
}

gpu_struct! {
    /// Per-replica constants.
    ReplicaParams {
        /// m/s^2
        gravity: [f32; 4] => "vec4<f32>",
    }
}

gpu_struct! {
    /// A wall of one replica, moving rigidly by axis * amplitude_m * sin(phase), with
    /// phase = 2 pi (phase0 + step * phase_inc) / 2^32: an exact integer phase, so long runs keep
    /// their phase to 1e-9 of a cycle (see crate::drive).
    Wall {
        /// rest point, integer position units
        point_int: [i32; 4] => "vec4<i32>",
        /// rest point, remainder (m)
        point: [f32; 4] => "vec4<f32>",
        /// plane: unit normal into the grains' side; cylinder, cone: unit axis
        normal: [f32; 4] => "vec4<f32>",
        /// unit direction of the prescribed motion
        axis: [f32; 4] => "vec4<f32>",
        /// cylinder: (radius_m, ..); cone: (sin b, cos b, +1 apex up / -1 down, ..), b = slope
        shape: [f32; 4] => "vec4<f32>",
        /// WALL_PLANE, WALL_CYLINDER, WALL_CONE
        kind: u32 => "u32",
        material: u32 => "u32",
        phase0: u32 => "u32",
        phase_inc: u32 => "u32",
        amplitude_m: f32 => "f32",
        /// 2 pi f
        omega_rad_s: f32 => "f32",
        _p0: f32 => "f32",
        _p1: f32 => "f32",
    }
}

gpu_struct! {
    /// A rigid body of glued spheres (rigid.wgsl): its members are the spheres
    /// [first, first + count) of each replica; their positions and velocities follow the body.
    Body {
        /// reference point, fixed point like grain positions
        pos_int: [i32; 4] => "vec4<i32>",
        pos_frac: [f32; 4] => "vec4<f32>",
        /// xyz: total force of the members' contacts (N); w: their torque about +z (N m)
        force: [f32; 4] => "vec4<f32>",
        mass_kg: f32 => "f32",
        inertia_kg_m2: f32 => "f32",
        drive_torque_n_m: f32 => "f32",
        /// v_z = vz_int * VZ_UNIT + vz_frac (m/s): accumulated without rounding loss
        vz_int: i32 => "i32",
        vz_frac: f32 => "f32",
        /// omega_z = omega_int * OMEGA_UNIT + omega_frac (rad/s)
        omega_int: i32 => "i32",
        omega_frac: f32 => "f32",
        /// rotation about +z in units of 2^-32 turn (exact, wrapping)
        angle_turns: u32 => "u32",
        /// remainder (turns)
        angle_frac_turns: f32 => "f32",
        /// DOF_Z, DOF_RZ or 0 (held)
        dof: u32 => "u32",
        first: u32 => "u32",
        count: u32 => "u32",
        /// work of the driving torque since the last sample (J)
        drive_work_j: f32 => "f32",
        /// sin and cos of the body's angle, computed once per step by body_step (rigid.wgsl
        /// sincos_turns) for every member's placement
        rot_sin: f32 => "f32",
        rot_cos: f32 => "f32",
        _p3: u32 => "u32",
        _p4: u32 => "u32",
        _p5: u32 => "u32",
        _p6: u32 => "u32",
        _p7: u32 => "u32",
    }
}

gpu_struct! {
    /// Immediate data of every dispatch.
    Immediates {
        /// time level of the positions being acted on: t = step * dt
        step: u32 => "u32",
        /// slot in the series buffer for observe.reduce
        sample: u32 => "u32",
        /// IMM_* bits
        flags: u32 => "u32",
        _p0: u32 => "u32",
    }
}

/// Bytes of immediate data every pipeline layout reserves.
pub const IMMEDIATE_BYTES: u32 = std::mem::size_of::<Immediates>() as u32;

/// Declares `u32` constants on both sides: Rust `pub const` and WGSL `const NAME: u32 = Vu;`.
macro_rules! gpu_consts {
    ($table:ident; $( $(#[doc = $d:literal])* $name:ident = $v:expr; )*) => {
        $( $(#[doc = $d])* pub const $name: u32 = $v; )*
        const $table: &[(&str, u32)] = &[ $( (stringify!($name), $name) ),* ];
    };
}

gpu_consts! { IMM_CONSTS;
    /// Immediates.flags: update histories and energy accounts (0 while priming forces)
    IMM_UPDATE = 1;
    /// Immediates.flags: rebuild the lists as soon as the pipeline allows, whatever the motion
    IMM_FORCE_REBUILD = 2;
    /// Immediates.flags: integrate the second half-kick (of the step that just got its forces)
    IMM_SECOND = 4;
    /// Immediates.flags: integrate the first half-kick and the drift of the next step
    IMM_FIRST = 8;
    /// Immediates.flags: the wall motion of level `step` is computed (also done with IMM_FIRST)
    IMM_WALLS = 16;
    /// Immediates.flags: contact.pair_forces only bins its sphere (priming)
    IMM_BIN_ONLY = 32;
    /// Immediates.flags: contact.pair_forces stores its per-sphere observables (pair_obs xyz),
    /// which only observe.reduce reads: set on the sampled levels, the last level of each
    /// submission (Simulation::sample_now) and when priming; other steps skip the store
    IMM_OBSERVED = 64;
}

gpu_consts! { STATUS_CONSTS;
    /// status word: OR of the FLAG_* bits raised
    ST_FLAGS = 0;
    /// status word: smallest global sphere index that raised a flag
    ST_FIRST_BAD = 1;
    /// status words ST_TRIGGER + (level % 2): a grain of that level moved beyond trigger_m
    ST_TRIGGER = 2;
    ST_N_REBUILDS = 4;
    /// status word: the longest neighbour list built
    ST_MAX_NBR_SEEN = 5;
    /// status word: the most candidates one list build visited (spheres in its 27 cells)
    ST_MAX_CANDIDATES = 6;
    /// status word: smallest step at which a flag was raised
    ST_BAD_STEP = 7;
    /// status word: grains in wall_list, as contact.wall_forces reads it
    ST_WALL_GRAINS = 8;
    /// status word: grains the list build in progress has put into wall_list
    ST_WALL_COUNTING = 9;
    /// status word: neighbor.build_lists ran since the last contact pass (which moves it to ST_RELEASE)
    ST_BUILT = 10;
    /// status word: the lists were built before the last contact pass, so the next integrate.step
    /// and rigid.place_members empty the spheres' cells (without it they load nothing per sphere)
    ST_RELEASE = 11;
    STATUS_WORDS = 12;
    /// a grain left the domain
    FLAG_DOMAIN = 1;
    FLAG_OVERLAP = 2;
    FLAG_NBR_OVERFLOW = 4;
    /// a list build met more than MAX_CANDIDATES spheres in its 27 cells (the build stops there:
    /// lavapipe silently ends an invocation's loops after 65,535 iterations)
    FLAG_CROWDED = 8;
    MAX_CANDIDATES = 8192;
    /// a grain moved more than half the skin before its lists were rebuilt (contacts could be missed)
    FLAG_STALE = 16;
    /// a sphere had more than CARRY_CAP touching contacts at a list rebuild (their histories
    /// wait in a private array of that size while the new list is built)
    FLAG_CARRY_OVERFLOW = 32;
    CARRY_CAP = 64;
    /// the list build sorts a list in a private array of this many entries (neighbor.wgsl: no
    /// texel read back after its own write): run.max_neighbors is at most this
    LIST_CAP = 128;
    /// a position or velocity became non-finite (NaN or infinite), told from its bits
    FLAG_NONFINITE = 64;
}

gpu_consts! { BUILD_CONSTS;
    /// build_state[g].x: the lists are current
    STAGE_IDLE = 0;
    /// the sphere was binned into the grid by the last contact pass; the next one builds
    STAGE_BINNED = 1;
    /// its lists were built from the grid; the next integrate pass empties its cell
    STAGE_BUILT = 2;
    /// cell_head / cell_next: no (further) sphere in the cell
    CELL_EMPTY = 0xffff_ffff;
    /// neighbor.build_lists is dispatched at the levels that are multiples of this (a power of
    /// two), and a triggered rebuild bins at the contact pass just before one: most steps go
    /// without the dispatch (on lavapipe an empty indirect one costs 4-6 us, and 40-50 us with
    /// wgpu's indirect validation, which gpu::Gpu turns off: benches/dispatch.rs)
    BUILD_PERIOD = 4;
}

gpu_consts! { SHAPE_CONSTS;
    WALL_PLANE = 0;
    /// the inside of a cylinder
    WALL_CYLINDER = 1;
    /// the upper side of a cone (a conical floor)
    WALL_CONE = 2;
    /// a body free along z
    DOF_Z = 1;
    /// a body turning about z
    DOF_RZ = 2;
    /// body_of[] of a free grain
    NO_BODY = 0xffff_ffff;
}

gpu_consts! { RECORD_CONSTS;
    F_K = 0;
    F_K_ROT = 1;
    F_PX = 2;
    F_PY = 3;
    F_PZ = 4;
    F_SPIN_X = 5;
    F_SPIN_Y = 6;
    F_SPIN_Z = 7;
    F_CONTACTS = 8;
    F_MAX_OVERLAP = 9;
    F_U_ELASTIC = 10;
    F_U_GRAV = 11;
    F_WALL_CONTACTS = 12;
    F_E_IN = 13;
    F_E_DAMP_N = 14;
    F_E_TANGENTIAL = 15;
    F_E_SLIDING = 16;
    F_FLOOR_COLLISIONS = 17;
    /// scalars of every record; then 3 per wall, BODY_FIELDS per body, TRACER_FIELDS per tracer
    FIELDS_BASE = 18;
    BODY_FIELDS = 5;
    TRACER_FIELDS = 4;
}

/// Units of the bodies' fixed-point v_z (m/s) and omega_z (rad/s), and of a body's angle (turns):
/// powers of two, so that renormalising the remainder is exact.
pub const VZ_UNIT: f64 = 5.960_464_477_539_063e-8; // 2^-24
pub const OMEGA_UNIT: f64 = 1.525_878_906_25e-5; // 2^-16
pub const TURN_UNIT: f64 = 2.328_306_436_538_696_3e-10; // 2^-32
const F32_CONSTS: &[(&str, f64)] = &[("VZ_UNIT", VZ_UNIT), ("OMEGA_UNIT", OMEGA_UNIT), ("TURN_UNIT", TURN_UNIT)];

/// The override constants every kernel sees (values per run: `pipeline::Specialisation`).
/// (name, WGSL type, default, meaning)
pub const OVERRIDES: &[(&str, &str, &str, &str)] = &[
    ("ROTATION", "bool", "true", "integrate angular velocity, apply torques"),
    ("FRICTION", "bool", "true", "tangential spring with history + Coulomb limit"),
    ("GRAVITY", "bool", "true", "body force g"),
    ("COMPENSATED", "bool", "true", "positions as integer units + f32 remainder (integrate.wgsl)"),
    ("ENERGY", "bool", "true", "energy accounting: work of moving walls and torques, contact losses"),
    ("FLOOR_COUNT", "bool", "true", "count new grain-floor (wall 0) contacts"),
    ("N_PER_REPLICA", "u32", "1u", "spheres per replica (grains, then body members)"),
    ("N_REPLICAS", "u32", "1u", ""),
    ("N_GRAINS", "u32", "1u", "free grains per replica: spheres [0, N_GRAINS) of each, the rest body members"),
    ("N_TYPES", "u32", "1u", "material types"),
    ("N_WALLS", "u32", "0u", "walls per replica"),
    ("N_BODIES", "u32", "0u", "rigid bodies (clumps) per replica"),
    ("N_TRACERS", "u32", "0u", "grains whose xy positions every sample records (MSD)"),
    ("MAX_NBR", "u32", "32u", "neighbour-list capacity per sphere"),
    ("MASK_WORDS", "u32", "1u", "u32 words of touch bits per sphere: ceil(MAX_NBR / 32)"),
    ("WG", "u32", "64u", "workgroup size of the per-sphere kernels"),
    ("TEXEL_SHIFT", "u32", "12u", "mirror textures: texel of entry g is (g % 2^TEXEL_SHIFT, g >> TEXEL_SHIFT)"),
    ("NBR_SHIFT", "u32", "8u", "list texture: rows of 2^NBR_SHIFT slots"),
    ("NBR_ROWS", "u32", "1u", "list texture: rows per layer"),
    ("NBR_LAYERS", "u32", "1u", "list texture: layers (the history texture holds one such stack per component)"),
    (
        "SLOT_MAJOR",
        "bool",
        "false",
        "list slots k * N_total + g (GPUs), else g * MAX_NBR + k (CPU adapters): neighbor::slot",
    ),
];

/// One binding of group 0.
pub struct Binding {
    pub slot: u32,
    pub name: &'static str,
    /// WGSL type of the variable
    pub ty: &'static str,
    pub doc: &'static str,
}

impl Binding {
    /// A texture view (read-only or read-write storage), not a buffer.
    pub fn is_texture(&self) -> bool {
        self.ty.starts_with("texture")
    }
    pub fn is_storage_texture(&self) -> bool {
        self.ty.starts_with("texture_storage")
    }
    /// The entry of MIRRORS this texture slot (read-only or read-write) belongs to.
    pub fn mirror(&self) -> Option<usize> {
        MIRRORS.iter().position(|m| m.0 == self.slot || m.1 == Some(self.slot))
    }
    pub fn is_uniform(&self) -> bool {
        self.slot == slot::SIM
    }
    /// Atomic arrays must be bound read-write whatever a kernel does with them.
    pub fn is_atomic(&self) -> bool {
        self.ty.contains("atomic")
    }
}

/// Declares the binding slots (`slot::NAME`) and the table [`BINDINGS`] in slot order.
macro_rules! bindings {
    ($( $slot:ident = $n:literal, $name:literal, $ty:literal, $doc:literal; )*) => {
        /// Binding numbers of group 0.
        pub mod slot { $( pub const $slot: u32 = $n; )* }
        pub const BINDINGS: &[Binding] = &[ $( Binding { slot: $n, name: $name, ty: $ty, doc: $doc } ),* ];
    };
}

bindings! {
    SIM = 0, "sim", "SimParams", "";
    PAIR_OBS = 1, "pair_obs", "array<vec4<f32>>", "x: contacts with higher partners, y: largest overlap (m), z: half the pairs' elastic energy (J), \
        w: new floor contacts since the last sample";
    WALL_OBS = 2, "wall_obs", "array<vec4<f32>>", "[g * N_WALLS + w]: xyz force of the wall on the grain (N), w: elastic energy (J)";
    NBR_COUNT = 3, "nbr_count", "array<u32>", "";
    TOUCH = 4, "touch", "array<u32>", "[g * MASK_WORDS + k / 32], bit k % 32: the history of slot k may be non-zero";
    WALL_HIST = 5, "wall_hist", "array<array<f32, 3>>", "[g * N_WALLS + w]: tangential history (m)";
    CELL_HEAD = 6, "cell_head", "array<atomic<u32>>", "per cell: the last sphere binned into it (local index), or CELL_EMPTY";
    CELL_NEXT = 7, "cell_next", "array<u32>", "per sphere: the sphere binned before it into its cell (local index), or CELL_EMPTY";
    PAIRS = 8, "pairs", "array<PairParams>", "[r * N_TYPES^2 + a * N_TYPES + b]";
    WALLS = 9, "walls", "array<Wall>", "[r * N_WALLS + w]";
    REPLICAS = 10, "replicas", "array<ReplicaParams>", "";
    STATUS = 11, "status", "array<atomic<u32>>", "ST_* words";
    WALL_MASK = 12, "wall_mask", "array<u32>", "per grain: bit w set when wall w may be touched before the next rebuild";
    SERIES = 13, "series", "array<f32>", "sampled records, (sample * N_REPLICAS + r) * stride";
    BODY_OF = 14, "body_of", "array<u32>", "per member (member_slot): its body's index in its replica";
    LOCAL = 15, "local", "array<vec4<f32>>", "per member (member_slot): offset from its body's point at angle 0 (m)";
    BODIES = 16, "bodies", "array<Body>", "[r * N_BODIES + b]";
    TRACERS = 17, "tracers", "array<u32>", "local indices of the tracer grains";
    WALL_NOW = 18, "wall_now", "array<vec4<f32>>", "[2 (r * N_WALLS + w)]: the wall's displacement (m), then its velocity (m/s), at this level";
    BUILD_STATE = 19, "build_state", "array<vec2<u32>>", "per sphere: STAGE_*, and the cell it was binned into";
    BUILD_ARGS = 20, "build_args", "array<u32>", "workgroups (x, y, z) of the next neighbor.build_lists, an indirect dispatch: \
        the contact pass that bins sets them, any other sets x = 0";
    WALL_LIST = 21, "wall_list", "array<u32>", "the grains that may touch a wall before the next rebuild (ST_WALL_GRAINS of them, \
        in no particular order): contact.wall_forces runs one invocation each";
    WALL_ARGS = 22, "wall_args", "array<u32>", "workgroups (x, y, z) of contact.wall_forces, an indirect dispatch: set by every contact pass";
    T_POS_INT = 23, "t_pos_int", "texture_storage_2d<rgba32sint, read>", "texel(g), xyz: position in integer units of sim.unit_m (see MIRRORS)";
    T_POS_FRAC = 24, "t_pos_frac", "texture_storage_2d<rgba32float, read>", "xyz: position remainder (m), w: radius (m); position = pos_int * unit_m + pos_frac.xyz";
    T_VEL = 25, "t_vel", "texture_storage_2d<rgba32float, read>", "velocity (m/s)";
    T_OMEGA = 26, "t_omega", "texture_storage_2d<rgba32float, read>", "spin (rad/s)";
    T_PROPS = 27, "t_props", "texture_storage_2d<rgba32float, read>", "x: mass (kg), y: mass in m_eff (kg; the body's for a member), z: 1/I (1/(kg m^2)), w: type (bits); a texture only (MIRRORS)";
    S_POS_INT = 28, "s_pos_int", "texture_storage_2d<rgba32sint, read_write>", "t_pos_int's storage view: the writers' (integrate.step, rigid.place_members)";
    S_POS_FRAC = 29, "s_pos_frac", "texture_storage_2d<rgba32float, read_write>", "";
    S_VEL = 30, "s_vel", "texture_storage_2d<rgba32float, read_write>", "";
    S_OMEGA = 31, "s_omega", "texture_storage_2d<rgba32float, read_write>", "";
    T_WALLS = 32, "t_walls", "texture_storage_2d<rgba32uint, read>", "walls as a texture: WALL_TEXELS texels (bits) per wall, see wall_at";
    T_PAIRS = 33, "t_pairs", "texture_storage_2d<rgba32uint, read>", "pairs as a texture: PAIR_TEXELS texels (bits) per entry, see pair_params";
    T_FORCE = 34, "t_force", "texture_storage_2d<rgba32float, read>", "N: the force on each sphere, a texture only (MIRRORS), written through s_force";
    T_TORQUE = 35, "t_torque", "texture_storage_2d<rgba32float, read>", "N m, a texture only, written through s_torque";
    S_FORCE = 36, "s_force", "texture_storage_2d<rgba32float, read_write>", "";
    S_TORQUE = 37, "s_torque", "texture_storage_2d<rgba32float, read_write>", "";
    T_XBUILD = 38, "t_xbuild", "texture_storage_2d<rgba32float, read>", "xyz: position at the last list build (m); a texture only, written through s_xbuild by the binning";
    S_XBUILD = 39, "s_xbuild", "texture_storage_2d<rgba32float, read_write>", "";
    T_WORK = 40, "t_work", "texture_storage_2d<rgba32float, read>", "per grain, J since the last sample: x injected by moving walls, \
        y normal damping, z tangential forces, w of which Coulomb sliding; a texture only, written through s_work";
    S_WORK = 41, "s_work", "texture_storage_2d<rgba32float, read_write>", "";
    T_NBR = 42, "t_nbr", "texture_storage_2d_array<r32uint, read>", "list slot s = slot_of(g, k) at nbr_texel(s), x: its partner (local index); \
        the lists sorted by partner. A texture only (ListTexture), written through s_nbr";
    S_NBR = 43, "s_nbr", "texture_storage_2d_array<r32uint, read_write>", "";
    S_HIST = 44, "s_hist", "texture_storage_2d_array<r32uint, read_write>", "list slot s's tangential history (bits of s, m, f32, \
        of the (lower, higher) pair): component c at nbr_texel(s) with c * NBR_LAYERS added to the layer (a stack of the list \
        texture's layers per component; a texture only, ListTexture)";
}

/// The per-sphere state and the tables every grain reads are held as textures (texel
/// (g % 2^TEXEL_SHIFT, g >> TEXEL_SHIFT)): on a SIMD CPU adapter (lavapipe) a storage-buffer
/// load is a loop over the lanes with a bounds check per lane and component, a texel load one
/// gather (benches/loads.rs: a vec4 from a buffer 13.6-17.8 ns per lane, from a texture
/// 1.0-2.8 ns), and on a GPU texel loads go through the texture cache. Every kernel reads them
/// through read-only storage views (T_*), not sampled ones: a load from a storage image has no
/// mip level, where lavapipe looks a sampled fetch's level up per lane (benches/loads.rs
/// hash_rtex 1.0 ns against hash_tex 1.9, with the index's 0.5). Positions, velocities, spins,
/// forces, torques, the positions at the last list build and the energy accounts (t_work) live
/// in textures only (as do the lists' partners and histories: neighbor::ListTexture): the kernels
/// that write them do so through the read-write storage views (S_*), which they also read their
/// own sphere back from; the host reads, writes and checkpoints the textures. The tables every
/// grain reads per wall and per contact (walls, pairs) are constant during a run and are
/// textures copied from their buffers (the buffers are what checkpoints hold); the spheres'
/// properties (t_props, constant too) are filled by the host at set-up. (texture slot,
/// storage-texture slot or none for constant data, buffer slot or none)
pub const MIRRORS: &[(u32, Option<u32>, Option<u32>)] = &[
    (slot::T_POS_INT, Some(slot::S_POS_INT), None),
    (slot::T_POS_FRAC, Some(slot::S_POS_FRAC), None),
    (slot::T_VEL, Some(slot::S_VEL), None),
    (slot::T_OMEGA, Some(slot::S_OMEGA), None),
    (slot::T_PROPS, None, None),
    (slot::T_WALLS, None, Some(slot::WALLS)),
    (slot::T_PAIRS, None, Some(slot::PAIRS)),
    (slot::T_FORCE, Some(slot::S_FORCE), None),
    (slot::T_TORQUE, Some(slot::S_TORQUE), None),
    (slot::T_XBUILD, Some(slot::S_XBUILD), None),
    (slot::T_WORK, Some(slot::S_WORK), None),
];

/// 16-byte texels per Wall and per PairParams in their textures.
pub const WALL_TEXELS: u32 = (std::mem::size_of::<Wall>() / 16) as u32;
pub const PAIR_TEXELS: u32 = (std::mem::size_of::<PairParams>() / 16) as u32;

/// Slots below this are buffers, the rest texture views.
pub const BUFFER_SLOTS: u32 = slot::T_POS_INT;

/// Rows of the mirror textures hold 2^TEXEL_SHIFT texels (an override, per run): the narrowest
/// row of at least 2^MIN_TEXEL_SHIFT whose rows fit the adapter's texture height, so that the
/// last, partly used row wastes little.
pub const MIN_TEXEL_SHIFT: u32 = 8;

/// The WGSL every kernel starts with.
pub fn header() -> String {
    use std::fmt::Write;
    let mut s = String::from("// Generated by src/gpu/abi.rs: the kernel interface. Do not edit in a shader.\n\n");
    for (name, ty, default, doc) in OVERRIDES {
        let _ = writeln!(
            s,
            "override {name}: {ty} = {default};{}",
            if doc.is_empty() { String::new() } else { format!(" // {doc}") }
        );
    }
    s.push('\n');
    for table in [IMM_CONSTS, STATUS_CONSTS, BUILD_CONSTS, SHAPE_CONSTS, RECORD_CONSTS] {
        for (name, v) in table {
            let _ = writeln!(s, "const {name}: u32 = {v}u;");
        }
    }
    for (name, v) in F32_CONSTS {
        let _ = writeln!(s, "const {name}: f32 = {v:e};");
    }
    s.push('\n');
    for w in [SimParams::WGSL, PairParams::WGSL, ReplicaParams::WGSL, Wall::WGSL, Body::WGSL, Immediates::WGSL] {
        s.push_str(w);
        s.push('\n');
    }
    let _ = writeln!(s, "const WALL_TEXELS: u32 = {WALL_TEXELS}u;");
    let _ = writeln!(s, "const PAIR_TEXELS: u32 = {PAIR_TEXELS}u;");
    s.push('\n');
    for b in BINDINGS {
        let space = if b.is_texture() {
            ""
        } else if b.is_uniform() {
            "<uniform>"
        } else {
            "<storage, read_write>"
        };
        let doc = if b.doc.is_empty() { String::new() } else { format!(" // {}", b.doc) };
        let _ = writeln!(s, "@group(0) @binding({}) var{space} {}: {};{doc}", b.slot, b.name, b.ty);
    }
    s.push_str("var<immediate> imm: Immediates;\n");
    s
}

pub fn binding(slot: u32) -> &'static Binding {
    &BINDINGS[slot as usize]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout_of<T: GpuStruct>(module: &naga::Module) -> (u32, Vec<(String, u32)>) {
        let (_, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(T::NAME)).expect("struct in header");
        match &ty.inner {
            naga::TypeInner::Struct { members, span } => {
                (*span, members.iter().map(|m| (m.name.clone().unwrap(), m.offset)).collect())
            }
            _ => panic!("{} is not a struct", T::NAME),
        }
    }

    fn check<T: GpuStruct>(module: &naga::Module) {
        let (span, members) = layout_of::<T>(module);
        assert_eq!(span as usize, std::mem::size_of::<T>(), "size of {}", T::NAME);
        let rust = T::fields();
        assert_eq!(members.len(), rust.len(), "fields of {}", T::NAME);
        for ((wn, wo), (rn, ro, _)) in members.iter().zip(&rust) {
            assert_eq!(wn, rn, "field order of {}", T::NAME);
            assert_eq!(*wo as usize, *ro, "offset of {}.{}", T::NAME, rn);
        }
    }

    #[test]
    fn every_struct_matches_its_wgsl_layout() {
        let src = header();
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        check::<SimParams>(&module);
        check::<PairParams>(&module);
        check::<ReplicaParams>(&module);
        check::<Wall>(&module);
        check::<Body>(&module);
        check::<Immediates>(&module);
    }

    #[test]
    fn bindings_are_numbered_in_order_and_named_once() {
        for (k, b) in BINDINGS.iter().enumerate() {
            assert_eq!(b.slot as usize, k, "{}", b.name);
        }
        let mut names: Vec<&str> = BINDINGS.iter().map(|b| b.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), BINDINGS.len());
    }

    #[test]
    fn f32_constants_are_exact_powers_of_two() {
        for (name, v) in F32_CONSTS {
            assert_eq!(v.log2().fract(), 0.0, "{name}");
            assert_eq!((*v as f32) as f64, *v, "{name}");
            let text: f64 = format!("{v:e}").parse().unwrap();
            assert_eq!(text, *v, "{name} is written exactly");
        }
    }
}
