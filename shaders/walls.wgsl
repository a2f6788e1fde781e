// Grain-wall contacts (LAMMPS fix wall/gran hertz/history, PHYSICS.md §1): the contact law of a
// grain against a sphere of infinite mass, m_eff = m_i; R_eff = R_i for a plane and a cone,
// R_i R_c / (R_c + R_i) with R_c = -2 R_w inside a cylinder of radius R_w (as LAMMPS does);
// the wall's velocity enters the relative velocity; one history vector per grain per wall.
// Distances are exact: the cone is measured in the grain's meridian plane, to its surface line
// or to the apex where the foot of the perpendicular falls beyond it.
// The contact law is contact_model.wgsl's. Called by contact.pair_forces for its grain; with
// N_WALLS = 0 the loop is compiled out.

// disp: displacement from the rest position w.point (m); vel: wall velocity (m/s).
struct WallState { disp: vec3<f32>, vel: vec3<f32> }

fn wall_state(w: Wall, step: u32) -> WallState {
    if (w.amplitude_m == 0.0) { return WallState(vec3<f32>(0.0), vec3<f32>(0.0)); }
    // phase in [0, 1) cycles from exact integer arithmetic (wrapping u32 product)
    let cycles = f32(w.phase0 + step * w.phase_inc) * 2.3283064365386963e-10;
    let phase = 6.283185307179586 * cycles;
    let disp = w.amplitude_m * sin(phase);
    let speed = w.amplitude_m * w.omega_rad_s * cos(phase);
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

// Adds the forces and torques of every wall of the grain's replica to *f and *tau, and the
// contacts' energy terms to *wk. Returns the number of contacts with wall 0 (the floor, by
// convention the first wall) that began this step: the grain-floor collision count.
fn wall_contacts(g: u32, r: u32, f: ptr<function, vec3<f32>>, tau: ptr<function, vec3<f32>>, wk: ptr<function, vec4<f32>>) -> f32 {
    var new_floor = 0.0;
    let update = imm.update_history != 0u;
    let ri = radius(g);
    let ti = grain_type(g);
    for (var w = 0u; w < N_WALLS; w++) {
        let wall = walls[r * N_WALLS + w];
        let slot = g * N_WALLS + w;
        let ws = wall_state(wall, imm.step);
        // offset from the rest point with the integer part exact and the small displacement kept
        // apart, so a wall far from the origin does not round the overlap
        let gap = wall_gap(wall, offset_from(g, wall.point_int.xyz, wall.point.xyz) - ws.disp, ri);
        let xi = ri - gap.h;
        if (xi <= 0.0) {
            wall_hist[slot] = vec4<f32>(0.0);
            wall_obs[slot] = vec4<f32>(0.0);
            continue;
        }
        if (w == 0u && update && wall_obs[slot].w == 0.0) { new_floor += 1.0; }
        // the wall is a sphere of infinite radius (R_eff from the wall's shape) and mass
        var c: Contact;
        c.n = gap.n;
        c.xi = xi;
        c.r_eff = gap.r_eff;
        c.m_eff = props[g].y;
        c.vr = vel[g].xyz - ws.vel;
        c.w_sum = vec3<f32>(0.0);
        if (ROTATION) { c.w_sum = ri * omega[g].xyz; }
        let pp = pair_params(r, ti, wall.material);
        var s = vec3<f32>(0.0);
        if (FRICTION) { s = wall_hist[slot].xyz; }
        let cf = contact_force(pp, c, &s, update);
        if (FRICTION) {
            wall_hist[slot] = vec4<f32>(s, 0.0);
            *tau = *tau - ri * cross(c.n, cf.ft);
        }
        // power the moving wall puts into the grain, and what the contact dissipates
        *wk += energy_terms(cf, dot(cf.f, ws.vel));
        *f = *f + cf.f;
        wall_obs[slot] = vec4<f32>(cf.f, cf.energy_j);
        if (xi > sim.max_overlap_ratio * ri) { flag(FLAG_OVERLAP, g); }
    }
    return new_floor;
}
