// Grain-wall contacts (LAMMPS fix wall/gran hertz/history, PHYSICS.md §1): the contact law of a
// grain against a sphere of infinite mass, m_eff = m_i; R_eff = R_i for a plane and a cone,
// R_i R_c / (R_c + R_i) with R_c = -2 R_w inside a cylinder of radius R_w (as LAMMPS does);
// the wall's velocity enters the relative velocity; one history vector per grain per wall.
// The contact law is contact_model.wgsl's, the geometry walls.wgsl's. The kernel wall_forces
// runs after contact.pair_forces, one invocation per grain of wall_list (those the last rebuild
// found within reach of a wall), for the walls of its wall_mask, and adds their forces to the
// grain's pair forces in wall order; a scene without walls does not dispatch it. The walls'
// motion is computed once per step (integrate.step stores it in wall_now).

// The motion of wall k (of all replicas) at this level, as integrate.step stored it.
fn wall_motion(k: u32) -> WallState {
    return WallState(wall_now[2u * k].xyz, wall_now[2u * k + 1u].xyz);
}

// Walls up to which a run of one replica reads every wall's motion at the top of wall_forces.
const FEW_WALLS: u32 = 4u;
fn preloads_walls() -> bool { return N_REPLICAS == 1u && N_WALLS <= FEW_WALLS; }

// The motion of every wall of a run of one replica with at most FEW_WALLS, read before any
// branch of the kernel (common.wgsl: uniform loads): inside the loop over a grain's walls each
// wall_now load would be a loop over the lanes.
fn load_wall_motions() -> array<WallState, FEW_WALLS> {
    var m: array<WallState, FEW_WALLS>;
    if (preloads_walls()) {
        for (var w = 0u; w < N_WALLS; w++) { m[w] = wall_motion(w); }
    }
    return m;
}

// The tangential history of a grain-wall contact (m; 12 B a record).
fn wall_hist_at(slot: u32) -> vec3<f32> { let h = wall_hist[slot]; return vec3<f32>(h[0], h[1], h[2]); }
fn set_wall_hist(slot: u32, s: vec3<f32>) { wall_hist[slot] = array<f32, 3>(s.x, s.y, s.z); }

// A grain's own data, as the contact pass read it.
struct Own { pos_int: vec3<i32>, pos_frac: vec3<f32>, r: f32, m_eff: f32, ty: u32, v: vec3<f32>, w: vec3<f32> }

// The walls grain g may touch before its lists are rebuilt: those within the skin plus twice the
// wall's amplitude of touching now (until the next rebuild a grain moves at most half the skin
// from where its lists were built, which is within half the skin of here; a wall moves 2 A).
// The others' histories and forces are cleared: they are not touching.
fn wall_candidates(g: u32, r: u32) -> u32 {
    var mask = 0u;
    let ri = radius(g);
    for (var w = 0u; w < N_WALLS; w++) {
        let k = r * N_WALLS + w;
        let wall = wall_at(k);
        let gap = wall_gap(wall, offset_from(g, wall.point_int.xyz, wall.point.xyz) - wall_motion(k).disp, ri);
        if (gap.h < ri + sim.skin_m + 2.0 * abs(wall.amplitude_m)) {
            mask |= 1u << w;
        } else {
            if (FRICTION) { set_wall_hist(g * N_WALLS + w, vec3<f32>(0.0)); }
            wall_obs[g * N_WALLS + w] = vec4<f32>(0.0);
        }
    }
    return mask;
}

// Adds the forces and torques of the candidate walls of the grain's replica to *f and *tau,
// and the contacts' energy terms to *wk. Returns the number of contacts with wall 0 (the floor,
// by convention the first wall) that began this step: the grain-floor collision count.
fn wall_contacts(g: u32, r: u32, own: Own, mask: u32, motions: array<WallState, FEW_WALLS>, f: ptr<function, vec3<f32>>,
                 tau: ptr<function, vec3<f32>>, wk: ptr<function, vec4<f32>>) -> f32 {
    var new_floor = 0.0;
    var over = false;   // flagged once after the loop, as in contact.pair_forces
    let update = has_flag(IMM_UPDATE);
    let ri = own.r;
    let ti = own.ty;
    for (var w = 0u; w < N_WALLS; w++) {
        if ((mask & (1u << w)) == 0u) { continue; }
        let k = r * N_WALLS + w;
        let wall = wall_at(k);
        let slot = g * N_WALLS + w;
        var ws: WallState;
        if (preloads_walls()) {
            // constant indices only, one line per wall up to FEW_WALLS (a private array at a
            // loop index is indexed per lane: slower than the loads it replaces)
            ws = motions[0];
            if (w == 1u) { ws = motions[1]; }
            if (w == 2u) { ws = motions[2]; }
            if (w == 3u) { ws = motions[3]; }
        } else {
            ws = wall_motion(k);
        }
        // offset from the rest point with the integer part exact and the small displacement kept
        // apart, so a wall far from the origin does not round the overlap
        let rel = vec3<f32>(own.pos_int - wall.point_int.xyz) * sim.unit_m + (own.pos_frac - wall.point.xyz);
        let gap = wall_gap(wall, rel - ws.disp, ri);
        let xi = ri - gap.h;
        if (xi <= 0.0) {
            if (FRICTION) { set_wall_hist(slot, vec3<f32>(0.0)); }
            wall_obs[slot] = vec4<f32>(0.0);
            continue;
        }
        if (FLOOR_COUNT && w == 0u && update && wall_obs[slot].w == 0.0) { new_floor += 1.0; }
        // the wall is a sphere of infinite radius (R_eff from the wall's shape) and mass
        var c: Contact;
        c.n = gap.n;
        c.xi = xi;
        c.r_eff = gap.r_eff;
        c.m_eff = own.m_eff;
        c.vr = own.v - ws.vel;
        c.w_sum = vec3<f32>(0.0);
        if (ROTATION) { c.w_sum = ri * own.w; }
        let pp = pair_params(r, ti, wall.material);
        var s = vec3<f32>(0.0);
        if (FRICTION) { s = wall_hist_at(slot); }
        let cf = contact_force(pp, c, &s, update);
        if (FRICTION) {
            set_wall_hist(slot, s);
            *tau = *tau - ri * cross(c.n, cf.ft);
        }
        // power the moving wall puts into the grain, and what the contact dissipates
        if (ENERGY) { *wk += energy_terms(cf, dot(cf.f, ws.vel)); }
        *f = *f + cf.f;
        wall_obs[slot] = vec4<f32>(cf.f, cf.energy_j);
        over = over || xi > sim.max_overlap_ratio * ri;
    }
    if (over) { flag(FLAG_OVERLAP, g); }
    return new_floor;
}

@compute @workgroup_size(WG)
fn wall_forces(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_index) lid: u32) {
    let motions = load_wall_motions();   // first: see load_wall_motions
    let q = sphere_index(wid, nwg, lid);
    if (q >= atomicLoad(&status[ST_WALL_GRAINS])) { return; }
    let g = wall_list[q];
    let r = g / N_PER_REPLICA;
    let t = texel(g);
    let pf = textureLoad(t_pos_frac, t);
    let props = textureLoad(t_props, t);
    var w = vec3<f32>(0.0);
    if (ROTATION) { w = textureLoad(t_omega, t).xyz; }
    let own = Own(textureLoad(t_pos_int, t).xyz, pf.xyz, pf.w, props.y, bitcast<u32>(props.w),
                  textureLoad(t_vel, t).xyz, w);
    // the grain's pair forces (contact.pair_forces), then each wall's in turn
    // (torques only from friction, and kept where the pair pass keeps them)
    let with_torque = FRICTION && (ROTATION || N_BODIES > 0u);
    var f = textureLoad(s_force, t).xyz;
    var tau = vec3<f32>(0.0);
    if (with_torque) { tau = textureLoad(s_torque, t).xyz; }
    var wk = vec4<f32>(0.0);
    let new_floor = wall_contacts(g, r, own, wall_mask[g], motions, &f, &tau, &wk);
    textureStore(s_force, t, vec4<f32>(f, 0.0));
    if (with_torque) { textureStore(s_torque, t, vec4<f32>(tau, 0.0)); }
    // the accumulators are read and written only where something is added (a grain near a wall
    // but off it adds zeros; the loads of the lanes that skip cost little on a SIMD adapter), which
    // leaves every bit as it was: x + 0 == x, and a cleared +0 plus -0 stays +0
    if (ENERGY && has_flag(IMM_UPDATE) && any(wk != vec4<f32>(0.0))) { textureStore(s_work, t, textureLoad(s_work, t) + wk); }
    if (FLOOR_COUNT && new_floor != 0.0) { let po = pair_obs[g]; pair_obs[g] = vec4<f32>(po.xyz, po.w + new_floor); }
}
