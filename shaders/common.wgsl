// Shared declarations for every vibrodem kernel. The pipeline builder (src/gpu/kernels.rs)
// prepends this file to each kernel module. Units: SI throughout (m, kg, s, N, rad).
//
// Layout: every per-grain array is indexed g = replica * N_PER_REPLICA + i, so one dispatch
// advances every replica of a sweep. Grain ids inside a replica (i, j) are local.

// ---- effects: the scene decides; disabled branches are removed by the driver's compiler ----
override ROTATION: bool = true;      // integrate angular velocity, apply torques
override FRICTION: bool = true;      // tangential spring with history + Coulomb limit
override GRAVITY: bool = true;       // body force g
override COMPENSATED: bool = true;   // positions as integer units + f32 remainder (see integrate.wgsl)

// ---- sizes fixed for a run ----
override N_PER_REPLICA: u32 = 1u;
override N_REPLICAS: u32 = 1u;
override N_TYPES: u32 = 1u;
override N_WALLS: u32 = 0u;          // walls per replica
override N_BODIES: u32 = 0u;         // rigid bodies (clumps) per replica
override N_TRACERS: u32 = 0u;        // grains whose xy positions every sample records (MSD)
override MAX_NBR: u32 = 32u;         // neighbour-list capacity per grain
override CELL_CAP: u32 = 16u;        // grains per grid cell
override WG: u32 = 64u;

struct SimParams {
    grid_lo: vec4<f32>,        // xyz: lower corner of the cell grid (m)
    domain_lo: vec4<f32>,      // xyz: a grain outside [domain_lo, domain_hi] stops the run
    domain_hi: vec4<f32>,
    grid_dims: vec4<u32>,      // xyz cell counts, w = cells per replica
    cell_size_m: f32,
    skin_m: f32,
    dt_s: f32,
    max_overlap_ratio: f32,    // xi / min(R_i, R_j) above this stops the run
    unit_m: f32,               // length of one integer position unit (a power of two, m)
    _p0: f32, _p1: f32, _p2: f32,
}

// Contact parameters of one ordered pair of material types (symmetric table).
struct PairParams {
    k_n: f32,       // Pa
    k_t: f32,       // Pa
    gamma_n: f32,   // 1/(m s)
    gamma_t: f32,   // 1/(m s)
    mu: f32,
    _p0: f32, _p1: f32, _p2: f32,
}

struct ReplicaParams {
    gravity: vec4<f32>,        // m/s^2
}

// A wall of one replica, moving rigidly by
// axis * amplitude_m * sin(phase), phase = 2 pi * (phase0 + step * phase_inc) / 2^32 (exact
// integer phase, so long runs keep their phase to 1e-9 of a cycle).
struct Wall {
    point_int: vec4<i32>,      // rest point, integer units (as positions)
    point: vec4<f32>,          // rest point, remainder (m)
    normal: vec4<f32>,         // plane: unit normal into the grains' side; cylinder, cone: unit axis
    axis: vec4<f32>,           // unit direction of the prescribed motion
    shape: vec4<f32>,          // cylinder: (radius_m, ..); cone: (sin b, cos b, +1 apex up / -1 down, ..), b = slope
    kind: u32,                 // WALL_PLANE, WALL_CYLINDER, WALL_CONE
    material: u32,
    phase0: u32,
    phase_inc: u32,
    amplitude_m: f32,
    omega_rad_s: f32,          // 2 pi f
    _p0: f32, _p1: f32,
}

const WALL_PLANE: u32 = 0u;
const WALL_CYLINDER: u32 = 1u;   // inside of a cylinder
const WALL_CONE: u32 = 2u;       // the upper side of a cone (a conical floor)

// A rigid body of glued spheres (rigid.wgsl). Its members are grains [first, first + count) of
// each replica; their positions and velocities follow the body.
struct Body {
    pos_int: vec4<i32>,        // reference point, fixed point like grain positions
    pos_frac: vec4<f32>,
    force: vec4<f32>,          // xyz: total force of the members' contacts (N), w: their torque about +z (N m)
    mass_kg: f32,
    inertia_kg_m2: f32,
    drive_torque_n_m: f32,
    vz_int: i32,               // v_z = vz_int * VZ_UNIT + vz_frac (m/s): accumulated without rounding loss
    vz_frac: f32,
    omega_int: i32,            // omega_z = omega_int * OMEGA_UNIT + omega_frac (rad/s)
    omega_frac: f32,
    angle_turns: u32,          // rotation about +z in units of 2^-32 turn (exact, wrapping)
    angle_frac_turns: f32,     // remainder (turns)
    dof: u32,                  // DOF_Z or DOF_RZ
    first: u32,
    count: u32,
    drive_work_j: f32,         // work of the driving torque since the last sample (J)
    _p1: u32, _p2: u32, _p3: u32, _p4: u32, _p5: u32, _p6: u32, _p7: u32,
}
// Units of the bodies' fixed-point velocities (powers of two: exact renormalisation).
const VZ_UNIT: f32 = 5.9604644775390625e-8;      // 2^-24 m/s
const OMEGA_UNIT: f32 = 1.52587890625e-5;        // 2^-16 rad/s
const DOF_Z: u32 = 1u;
const DOF_RZ: u32 = 2u;
const NO_BODY: u32 = 0xffffffffu;

struct Immediates {
    step: u32,                 // time level of the positions being acted on: t = step * dt
    sample: u32,               // slot in the series buffer for the observe kernel
    force_rebuild: u32,        // 1: rebuild the neighbour list this step regardless of motion
    update_history: u32,       // 0 while priming forces (LAMMPS setup: no history update)
}

// status word indices
const ST_FLAGS: u32 = 0u;
const ST_FIRST_BAD: u32 = 1u;      // smallest global grain index that raised a flag
const ST_REBUILD: u32 = 2u;        // set by integrate when a grain moved > skin/2
const ST_N_REBUILDS: u32 = 3u;
const ST_MAX_NBR_SEEN: u32 = 4u;
const ST_MAX_CELL_SEEN: u32 = 5u;
const ST_BAD_STEP: u32 = 6u;       // smallest step at which a flag was raised
// flag bits
const FLAG_DOMAIN: u32 = 1u;       // left the domain, or a non-finite position
const FLAG_OVERLAP: u32 = 2u;
const FLAG_NBR_OVERFLOW: u32 = 4u;
const FLAG_CELL_OVERFLOW: u32 = 8u;

@group(0) @binding(0) var<uniform> sim: SimParams;
// position = pos_int * sim.unit_m + pos_frac.xyz (see integrate.wgsl)
@group(0) @binding(1) var<storage, read_write> pos_frac: array<vec4<f32>>; // xyz remainder (m), w = radius (m)
@group(0) @binding(2) var<storage, read_write> pos_int: array<vec4<i32>>;  // xyz integer units
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;      // m/s
@group(0) @binding(4) var<storage, read_write> omega: array<vec4<f32>>;    // rad/s
// x: mass (kg), y: mass used in m_eff (kg; a body's mass for a clump member), z: 1/I (1/(kg m^2)), w: type
@group(0) @binding(5) var<storage, read_write> props: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> force: array<vec4<f32>>;    // N
@group(0) @binding(7) var<storage, read_write> torque: array<vec4<f32>>;   // N m
@group(0) @binding(8) var<storage, read_write> x_build: array<vec4<f32>>;  // position at last list build
// per grain: x = contacts with higher-id partners, y = max overlap (m), z = half the pair elastic energy (J),
// w = new contacts with the floor (wall 0) since the last sample
@group(0) @binding(9) var<storage, read_write> pair_obs: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> wall_obs: array<vec4<f32>>; // [g*N_WALLS+w]: force on grain (N), w = elastic energy (J)
@group(0) @binding(11) var<storage, read_write> nbr: array<u32>;            // [g*MAX_NBR+k], sorted by partner id
@group(0) @binding(12) var<storage, read_write> nbr_count: array<u32>;
@group(0) @binding(13) var<storage, read_write> hist: array<vec4<f32>>;     // tangential history s of the (lower id, higher id) pair (m)
@group(0) @binding(14) var<storage, read_write> nbr_tmp: array<u32>;
@group(0) @binding(15) var<storage, read_write> nbr_count_tmp: array<u32>;
@group(0) @binding(16) var<storage, read_write> hist_tmp: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read_write> wall_hist: array<vec4<f32>>;// [g*N_WALLS+w]
@group(0) @binding(18) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(19) var<storage, read_write> cell_items: array<u32>;
@group(0) @binding(20) var<storage, read_write> pairs: array<PairParams>;   // [r*T*T + a*T + b]
@group(0) @binding(21) var<storage, read_write> walls: array<Wall>;         // [r*N_WALLS + w]
@group(0) @binding(22) var<storage, read_write> replicas: array<ReplicaParams>;
@group(0) @binding(23) var<storage, read_write> status: array<atomic<u32>>;
@group(0) @binding(24) var<storage, read_write> indirect: array<u32>;       // [0..3]: grain dispatch, [3..6]: cell dispatch
@group(0) @binding(25) var<storage, read_write> series: array<f32>;

@group(0) @binding(26) var<storage, read_write> body_of: array<u32>;       // per grain: body index in its replica, or NO_BODY
@group(0) @binding(27) var<storage, read_write> local: array<vec4<f32>>;   // per member: offset from the body's point at angle 0 (m)
@group(0) @binding(28) var<storage, read_write> bodies: array<Body>;        // [r*N_BODIES + b]
// per grain, energy since the last sample (J): x injected by moving walls, y normal damping,
// z tangential force (damping, spring, sliding), w the part of z lost in Coulomb sliding.
// Pairs are counted by their lower-id grain. observe.reduce sums and clears it.
@group(0) @binding(29) var<storage, read_write> work: array<vec4<f32>>;
@group(0) @binding(30) var<storage, read_write> tracers: array<u32>;       // local indices of the tracer grains

var<immediate> imm: Immediates;

fn is_member(g: u32) -> bool {
    if (N_BODIES == 0u) { return false; }
    return body_of[g] != NO_BODY;
}

fn n_total() -> u32 { return N_PER_REPLICA * N_REPLICAS; }

// Position of grain g, rounded to f32 (cell binning, observables: where absolute precision
// no longer matters).
fn position(g: u32) -> vec3<f32> {
    return vec3<f32>(pos_int[g].xyz) * sim.unit_m + pos_frac[g].xyz;
}

// Separation x_a - x_b: the integer difference is exact, so the result keeps the precision of
// the separation itself, not of the absolute coordinates.
fn separation(a: u32, b: u32) -> vec3<f32> {
    return vec3<f32>(pos_int[a].xyz - pos_int[b].xyz) * sim.unit_m + (pos_frac[a].xyz - pos_frac[b].xyz);
}

// x_g - p for a point given like a position (integer units + remainder), e.g. a wall's rest point.
fn offset_from(g: u32, p_int: vec3<i32>, p_frac: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(pos_int[g].xyz - p_int) * sim.unit_m + (pos_frac[g].xyz - p_frac);
}

fn radius(g: u32) -> f32 { return pos_frac[g].w; }

fn flag(bits: u32, g: u32) {
    atomicOr(&status[ST_FLAGS], bits);
    atomicMin(&status[ST_FIRST_BAD], g);
    atomicMin(&status[ST_BAD_STEP], imm.step);
}

fn pair_params(r: u32, a: u32, b: u32) -> PairParams {
    return pairs[r * N_TYPES * N_TYPES + a * N_TYPES + b];
}

fn grain_type(g: u32) -> u32 { return bitcast<u32>(props[g].w); }
