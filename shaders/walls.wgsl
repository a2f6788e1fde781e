// Walls: a plane, the inside of a cylinder, the upper side of a cone, each moving rigidly with its
// own prescribed motion. Distances are exact: the cone is measured in the grain's meridian
// plane, to its surface line or to the apex where the foot of the perpendicular falls beyond it.
// The contacts with them are contact_walls.wgsl's.

// disp: displacement from the rest position w.point (m); vel: wall velocity (m/s).
struct WallState { disp: vec3<f32>, vel: vec3<f32> }

fn wall_state(w: Wall, step: u32) -> WallState {
    if (w.amplitude_m == 0.0) { return WallState(vec3<f32>(0.0), vec3<f32>(0.0)); }
    // the phase in units of 2^-32 cycle, exact (wrapping u32 product), reduced exactly before
    // its sine and cosine (common.wgsl sincos_turns; computed once per wall and level by
    // integrate.step, which stores the motion for the contact pass)
    let sc = sincos_turns(w.phase0 + step * w.phase_inc, 0.0);
    let disp = w.amplitude_m * sc.x;
    let speed = w.amplitude_m * w.omega_rad_s * sc.y;
    return WallState(disp * w.axis.xyz, speed * w.axis.xyz);
}

// Gap h between the grain centre and the wall surface (the overlap is R - h), the unit normal
// from the wall towards the grain, and R_eff. `rel` = centre - wall rest point - displacement.
struct WallGap { h: f32, n: vec3<f32>, r_eff: f32 }

fn wall_gap(wall: Wall, rel: vec3<f32>, ri: f32) -> WallGap {
    let a = wall.normal.xyz;
    if (wall.kind == WALL_PLANE) { return WallGap(dot(rel, a), a, ri); }
    let z = dot(rel, a);
    let rho_v = rel - z * a;
    let rho = length(rho_v);
    var rho_hat = vec3<f32>(0.0);
    if (rho > 0.0) { rho_hat = rho_v / rho; }
    if (wall.kind == WALL_CYLINDER) {
        let rw = wall.shape.x;
        let rc = -2.0 * rw;
        return WallGap(rw - rho, -rho_hat, ri * rc / (rc + ri));
    }
    // cone: surface line through the apex at slope b (up: falling outwards, down: rising)
    let sb = wall.shape.x;
    let cb = wall.shape.y;
    let o = wall.shape.z;
    let t = rho * cb - o * z * sb;           // foot of the perpendicular along the surface line
    if (t < 0.0) {
        let d = length(rel);
        return WallGap(d, rel / max(d, 1e-30), ri);
    }
    return WallGap(o * rho * sb + z * cb, normalize(o * sb * rho_hat + cb * a), ri);
}
