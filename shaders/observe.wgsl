// Sampled observables: one workgroup per replica reduces its grains in a fixed order (strided
// per-thread sums, then a fixed tree), so a sample is bitwise reproducible run after run.
// Record layout (must match src/observe/mod.rs): FIELDS_BASE scalars, then per wall the
// force the grains exert on it (N, xyz), then per body its z (m), v_z (m/s), omega_z (rad/s),
// the z force (N) and the z torque (N m) of its contacts, then per tracer grain x and y, each as
// hi + lo (m). Energies, momenta and spins are of the free grains.

const RED: u32 = 256u;
const FIELDS_BASE: u32 = 18u;
var<workgroup> red: array<f32, 256>;

fn stride() -> u32 { return FIELDS_BASE + 3u * N_WALLS + 5u * N_BODIES + 4u * N_TRACERS; }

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
    var acc: array<f32, 18>;
    for (var i = lid; i < N_PER_REPLICA; i += RED) {
        let g = base + i;
        let m = props[g].x;
        let v = vel[g].xyz;
        let w = omega[g].xyz;
        let inv_i = props[g].z;
        let po = pair_obs[g];
        acc[8] += po.x;
        acc[9] = max(acc[9], po.y);
        acc[10] += po.z;
        acc[17] += po.w;
        pair_obs[g].w = 0.0;
        let wk = work[g];
        work[g] = vec4<f32>(0.0);
        acc[13] += wk.x;
        acc[14] += wk.y;
        acc[15] += wk.z;
        acc[16] += wk.w;
        if (is_member(g)) { continue; }
        acc[0] += 0.5 * m * dot(v, v);
        if (inv_i > 0.0) { acc[1] += 0.5 * dot(w, w) / inv_i; }
        acc[2] += m * v.x;
        acc[3] += m * v.y;
        acc[4] += m * v.z;
        if (inv_i > 0.0) {
            acc[5] += w.x / inv_i;
            acc[6] += w.y / inv_i;
            acc[7] += w.z / inv_i;
        }
        if (GRAVITY) { acc[11] -= m * dot(grav, position(g)); }
        for (var k = 0u; k < N_WALLS; k++) {
            let wo = wall_obs[g * N_WALLS + k];
            acc[10] += wo.w;
            if (wo.w > 0.0 || any(wo.xyz != vec3<f32>(0.0))) { acc[12] += 1.0; }
        }
    }
    let out = (imm.sample * N_REPLICAS + r) * stride();
    for (var k = 0u; k < FIELDS_BASE; k++) {
        var v: f32;
        if (k == 9u) { v = reduce_max(lid, acc[k]); } else { v = reduce_sum(lid, acc[k]); }
        if (lid == 0u) { series[out + k] = v; }
    }
    if (lid == 0u) {
        for (var b = 0u; b < N_BODIES; b++) {
            let bd = bodies[r * N_BODIES + b];
            series[out + 13u] += bd.drive_work_j;      // a driving torque injects energy too
            bodies[r * N_BODIES + b].drive_work_j = 0.0;
            let o = out + FIELDS_BASE + 3u * N_WALLS + 5u * b;
            series[o] = f32(bd.pos_int.z) * sim.unit_m + bd.pos_frac.z;
            series[o + 1u] = body_vz(bd);
            series[o + 2u] = body_omega(bd);
            series[o + 3u] = bd.force.z;
            series[o + 4u] = bd.force.w;
        }
        // tracers: x and y as hi + lo (the integer part split exactly), so the host recovers
        // displacements far below an f32 ulp of the coordinate
        for (var t = 0u; t < N_TRACERS; t++) {
            let g = base + tracers[r * N_TRACERS + t];
            let o = out + FIELDS_BASE + 3u * N_WALLS + 5u * N_BODIES + 4u * t;
            for (var c = 0u; c < 2u; c++) {
                let q = pos_int[g][c];
                let qh = i32(f32(q));
                let hi = f32(qh) * sim.unit_m;
                let lo = f32(q - qh) * sim.unit_m + pos_frac[g][c];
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
