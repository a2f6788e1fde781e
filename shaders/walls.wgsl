// Grain-wall contacts (LAMMPS fix wall/gran hertz/history, PHYSICS.md §1): the contact law of a
// grain against a sphere of infinite radius and mass, R_eff = R_i, m_eff = m_i; the wall's
// velocity enters the relative velocity; one history vector per grain per wall.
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

// Adds the forces and torques of every wall of the grain's replica to *f and *tau.
fn wall_contacts(g: u32, r: u32, f: ptr<function, vec3<f32>>, tau: ptr<function, vec3<f32>>) {
    let update = imm.update_history != 0u;
    let ri = radius(g);
    let mi = props[g].y;
    let ti = grain_type(g);
    for (var w = 0u; w < N_WALLS; w++) {
        let wall = walls[r * N_WALLS + w];
        let slot = g * N_WALLS + w;
        let ws = wall_state(wall, imm.step);
        let n = wall.normal.xyz;
        // distance to the plane from the rest point, the low part and the small displacement kept
        // apart so a wall far from the origin does not round the overlap
        let h = dot(offset_from(g, wall.point_int.xyz, wall.point.xyz) - ws.disp, n);
        let xi = ri - h;
        if (xi <= 0.0) {
            wall_hist[slot] = vec4<f32>(0.0);
            wall_obs[slot] = vec4<f32>(0.0);
            continue;
        }
        let pp = pair_params(r, ti, wall.material);
        let p = sqrt(ri * xi);
        let vr = vel[g].xyz - ws.vel;
        let vn = dot(vr, n);
        let fn_mag = hertz_normal(pp, xi, p, mi, vn);
        var fw = fn_mag * n;
        if (FRICTION) {
            var vt = vr - vn * n;
            if (ROTATION) { vt = vt - cross(ri * omega[g].xyz, n); }
            var s = wall_hist[slot].xyz;
            let ft = tangential_history(pp, p, mi, abs(fn_mag), vt, n, &s, update);
            wall_hist[slot] = vec4<f32>(s, 0.0);
            fw = fw + ft;
            *tau = *tau - ri * cross(n, ft);
        }
        *f = *f + fw;
        wall_obs[slot] = vec4<f32>(fw, hertz_energy(pp, xi, p));
        if (xi > sim.max_overlap_ratio * ri) { flag(FLAG_OVERLAP, g); }
    }
}
