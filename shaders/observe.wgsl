// Sampled observables: one workgroup per replica reduces its grains in a fixed order (strided
// per-thread sums, then a fixed tree), so a sample is bitwise reproducible run after run.
// Record layout (the F_* constants of src/gpu/abi.rs; names in src/observe/mod.rs):
// FIELDS_BASE scalars, then per wall the force the grains exert on it (N, xyz), then per body
// its z (m), v_z (m/s), omega_z (rad/s), the z force (N) and the z torque (N m) of its contacts,
// then per tracer grain x and y, each as hi + lo (m). Energies, momenta and spins are of the free
// grains.

const RED: u32 = 256u;
var<workgroup> red: array<f32, 256>;

fn stride() -> u32 { return FIELDS_BASE + 3u * N_WALLS + BODY_FIELDS * N_BODIES + TRACER_FIELDS * N_TRACERS; }

// Reduce one value per thread to red[0]; every thread must call it (barriers inside).
fn reduce_sum(lid: u32, v: f32) -> f32 {
    red[lid] = v;
    workgroupBarrier();
    for (var s = RED / 2u; s > 0u; s = s / 2u) {
        if (lid < s) { red[lid] = red[lid] + red[lid + s]; }
        workgroupBarrier();
    }
    let out = red[0];
    workgroupBarrier();
    return out;
}

fn reduce_max(lid: u32, v: f32) -> f32 {
    red[lid] = v;
    workgroupBarrier();
    for (var s = RED / 2u; s > 0u; s = s / 2u) {
        if (lid < s) { red[lid] = max(red[lid], red[lid + s]); }
        workgroupBarrier();
    }
    let out = red[0];
    workgroupBarrier();
    return out;
}

@compute @workgroup_size(256)
fn reduce(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let lid = lid3.x;
    let r = wid.x;
    let base = r * N_PER_REPLICA;
    let grav = replicas[r].gravity.xyz;
    var acc: array<f32, FIELDS_BASE>;
    for (var i = lid; i < N_PER_REPLICA; i += RED) {
        let g = base + i;
        let pr = textureLoad(t_props, texel(g));
        let m = pr.x;
        let v = textureLoad(t_vel, texel(g)).xyz;
        let w = textureLoad(t_omega, texel(g)).xyz;
        let inv_i = pr.z;
        let po = pair_obs[g];
        acc[F_CONTACTS] += po.x;
        acc[F_MAX_OVERLAP] = max(acc[F_MAX_OVERLAP], po.y);
        acc[F_U_ELASTIC] += po.z;
        acc[F_FLOOR_COLLISIONS] += po.w;
        pair_obs[g].w = 0.0;
        if (ENERGY) {
            let wk = textureLoad(s_work, texel(g));
            textureStore(s_work, texel(g), vec4<f32>(0.0));
            acc[F_E_IN] += wk.x;
            acc[F_E_DAMP_N] += wk.y;
            acc[F_E_TANGENTIAL] += wk.z;
            acc[F_E_SLIDING] += wk.w;
        }
        if (is_member(g)) { continue; }
        acc[F_K] += 0.5 * m * dot(v, v);
        if (inv_i > 0.0) { acc[F_K_ROT] += 0.5 * dot(w, w) / inv_i; }
        acc[F_PX] += m * v.x;
        acc[F_PY] += m * v.y;
        acc[F_PZ] += m * v.z;
        if (inv_i > 0.0) {
            acc[F_SPIN_X] += w.x / inv_i;
            acc[F_SPIN_Y] += w.y / inv_i;
            acc[F_SPIN_Z] += w.z / inv_i;
        }
        if (GRAVITY) { acc[F_U_GRAV] -= m * dot(grav, position(g)); }
        for (var k = 0u; k < N_WALLS; k++) {
            let wo = wall_obs[g * N_WALLS + k];
            acc[F_U_ELASTIC] += wo.w;
            if (wo.w > 0.0 || any(wo.xyz != vec3<f32>(0.0))) { acc[F_WALL_CONTACTS] += 1.0; }
        }
    }
    let out = (imm.sample * N_REPLICAS + r) * stride();
    for (var k = 0u; k < FIELDS_BASE; k++) {
        var v: f32;
        if (k == F_MAX_OVERLAP) { v = reduce_max(lid, acc[k]); } else { v = reduce_sum(lid, acc[k]); }
        if (lid == 0u) { series[out + k] = v; }
    }
    if (lid == 0u) {
        for (var b = 0u; N_BODIES > 0u && b < N_BODIES; b++) {   // N_BODIES first: folds away when 0
            let bd = bodies[r * N_BODIES + b];
            if (ENERGY) {
                series[out + F_E_IN] += bd.drive_work_j;      // a driving torque injects energy too
                bodies[r * N_BODIES + b].drive_work_j = 0.0;
            }
            let o = out + FIELDS_BASE + 3u * N_WALLS + BODY_FIELDS * b;
            series[o] = f32(bd.pos_int.z) * sim.unit_m + bd.pos_frac.z;
            series[o + 1u] = body_vz(bd);
            series[o + 2u] = body_omega(bd);
            series[o + 3u] = bd.force.z;
            series[o + 4u] = bd.force.w;
        }
        // tracers: x and y as hi + lo (the integer part split exactly), so the host recovers
        // displacements far below an f32 ulp of the coordinate
        for (var t = 0u; N_TRACERS > 0u && t < N_TRACERS; t++) {   // (likewise)
            let g = base + tracers[r * N_TRACERS + t];
            let o = out + FIELDS_BASE + 3u * N_WALLS + BODY_FIELDS * N_BODIES + TRACER_FIELDS * t;
            let pi = textureLoad(t_pos_int, texel(g));
            let pf = textureLoad(t_pos_frac, texel(g));
            for (var c = 0u; c < 2u; c++) {
                let q = pi[c];
                let qh = i32(f32(q));
                let hi = f32(qh) * sim.unit_m;
                let lo = f32(q - qh) * sim.unit_m + pf[c];
                series[o + 2u * c] = hi;
                series[o + 2u * c + 1u] = lo;
            }
        }
    }
    for (var w = 0u; w < N_WALLS; w++) {
        var fw = vec3<f32>(0.0);
        for (var i = lid; i < N_PER_REPLICA; i += RED) {
            fw -= wall_obs[(base + i) * N_WALLS + w].xyz;   // reaction: force on the wall
        }
        for (var c = 0u; c < 3u; c++) {
            let v = reduce_sum(lid, fw[c]);
            if (lid == 0u) { series[out + FIELDS_BASE + 3u * w + c] = v; }
        }
    }
}
