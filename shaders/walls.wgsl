// Grain-wall contacts (LAMMPS fix wall/gran hertz/history, PHYSICS.md §1): the contact law of a
// grain against a sphere of infinite mass, m_eff = m_i; R_eff = R_i for a plane and a cone,
// R_i R_c / (R_c + R_i) with R_c = -2 R_w inside a cylinder of radius R_w (as LAMMPS does);
// the wall's velocity enters the relative velocity; one history vector per grain per wall.
// Distances are exact: the cone is measured in the grain's meridian plane, to its surface line
// or to the apex where the foot of the perpendicular falls beyond it.
// Called by contact.pair_forces for its grain; with N_WALLS = 0 the loop is compiled out.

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

// Adds the forces and torques of every wall of the grain's replica to *f and *tau.
// Returns the number of contacts with wall 0 (the floor, by convention the first wall) that
// began this step: the grain-floor collision count.
fn wall_contacts(g: u32, r: u32, f: ptr<function, vec3<f32>>, tau: ptr<function, vec3<f32>>, wk: ptr<function, vec4<f32>>) -> f32 {
    var new_floor = 0.0;
    let update = imm.update_history != 0u;
    let ri = radius(g);
    let mi = props[g].y;
    let ti = grain_type(g);
    for (var w = 0u; w < N_WALLS; w++) {
        let wall = walls[r * N_WALLS + w];
        let slot = g * N_WALLS + w;
        let ws = wall_state(wall, imm.step);
        // offset from the rest point with the integer part exact and the small displacement kept
        // apart, so a wall far from the origin does not round the overlap
        let gap = wall_gap(wall, offset_from(g, wall.point_int.xyz, wall.point.xyz) - ws.disp, ri);
        let n = gap.n;
        let xi = ri - gap.h;
        if (xi <= 0.0) {
            wall_hist[slot] = vec4<f32>(0.0);
            wall_obs[slot] = vec4<f32>(0.0);
            continue;
        }
        if (w == 0u && update && wall_obs[slot].w == 0.0) { new_floor += 1.0; }
        let pp = pair_params(r, ti, wall.material);
        let p = sqrt(gap.r_eff * xi);
        let vr = vel[g].xyz - ws.vel;
        let vn = dot(vr, n);
        let fn_mag = hertz_normal(pp, xi, p, mi, vn);
        var fw = fn_mag * n;
        var pt = 0.0;
        var slide = false;
        if (FRICTION) {
            var vt = vr - vn * n;
            if (ROTATION) { vt = vt - cross(ri * omega[g].xyz, n); }
            var s = wall_hist[slot].xyz;
            let ft = tangential_history(pp, p, mi, abs(fn_mag), vt, n, &s, update, &slide);
            wall_hist[slot] = vec4<f32>(s, 0.0);
            fw = fw + ft;
            *tau = *tau - ri * cross(n, ft);
            pt = -dot(ft, vt);
        }
        // power the moving wall puts into the grain, and what the contact dissipates
        let pn = p * mi * pp.gamma_n * vn * vn;
        *wk += sim.dt_s * vec4<f32>(dot(fw, ws.vel), pn, pt, select(0.0, pt, slide));
        *f = *f + fw;
        wall_obs[slot] = vec4<f32>(fw, hertz_energy(pp, xi, p));
        if (xi > sim.max_overlap_ratio * ri) { flag(FLAG_OVERLAP, g); }
    }
    return new_floor;
}
