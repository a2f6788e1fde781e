// Rigid bodies made of glued spheres (clumps): a lid free to move along z, a vane turning about
// the vertical axis under a constant torque. body_step runs one workgroup per body, after the
// contact pass, in the same two halves as integrate.step:
//   IMM_SECOND: the members' contact forces reduced in a fixed-order tree to the body's force
//     and torque, then the second half-kick;
//   IMM_FIRST: the first half-kick and the move.
// place_members, the next dispatch, then places every member (member_step, one invocation per
// member, in parallel: on a CPU adapter a workgroup runs on one core) at body point + R(angle)
// offset, with the body's velocity there. Members take part in contacts like grains (m_eff
// uses the body's mass), but not in walls.
// The angle, v_z and omega_z are kept as integer counts of a unit plus an f32 remainder, so a body
// accumulates small kicks without rounding loss (measured: plain f32 omega lost 0.2% in 1e5 steps);
// a member's position is recomputed from it every step, so the clump cannot deform.

// With one body per replica the index is r, and with one replica a constant: every member then
// loads its body at the same address (one load on lavapipe only outside control flow, hence
// load_bodies for runs of one replica).
fn body_index(r: u32, g: u32) -> u32 {
    if (N_BODIES == 1u) { return r; }
    return r * N_BODIES + body_of[member_slot(g)];
}

// Bodies up to which a run of one replica loads them all at the top of place_members (below).
const FEW_BODIES: u32 = 4u;
fn preloads_bodies() -> bool { return N_REPLICAS == 1u && N_BODIES <= FEW_BODIES; }

// The bodies of a run of one replica with at most FEW_BODIES, loaded before any control flow of
// place_members: on lavapipe a storage load at an address that is the same for every lane is one
// scalar load only where no lane can be masked off (outside every branch, loop and early
// return), and inside one a loop over the lanes for each word of the 64-byte struct.
fn load_bodies() -> array<Body, FEW_BODIES> {
    var few: array<Body, FEW_BODIES>;
    if (preloads_bodies()) {
        for (var k = 0u; k < N_BODIES; k++) { few[k] = bodies[k]; }
    }
    return few;
}

// The body of member g of replica r; `few` as load_bodies gave them. Members are laid out body
// after body in body order, so with the bodies at hand a member's is the last that starts at or
// before it.
fn member_body(r: u32, g: u32, few: array<Body, FEW_BODIES>) -> Body {
    if (!preloads_bodies()) { return bodies[body_index(r, g)]; }
    var b = few[0];
    for (var k = 1u; k < N_BODIES; k++) {
        if (g >= few[k].first) { b = few[k]; }
    }
    return b;
}

fn body_vz(b: Body) -> f32 { return f32(b.vz_int) * VZ_UNIT + b.vz_frac; }
fn body_omega(b: Body) -> f32 { return f32(b.omega_int) * OMEGA_UNIT + b.omega_frac; }

// Adds dv to a fixed-point value (integer units + f32 remainder), moving whole units across.
fn kick_vz(b: ptr<function, Body>, dv: f32) {
    let fr = (*b).vz_frac + dv;
    let q = round(fr / VZ_UNIT);
    (*b).vz_int = (*b).vz_int + i32(q);
    (*b).vz_frac = fr - q * VZ_UNIT;
}
fn kick_omega(b: ptr<function, Body>, dw: f32) {
    let fr = (*b).omega_frac + dw;
    let q = round(fr / OMEGA_UNIT);
    (*b).omega_int = (*b).omega_int + i32(q);
    (*b).omega_frac = fr - q * OMEGA_UNIT;
}

// The body's rotation (rot_sin, rot_cos) from its exact fixed-point angle: once per body and
// dispatch of body_step, for all its members (common.wgsl sincos_turns).
fn set_rotation(b: ptr<function, Body>) {
    var sc = vec2<f32>(0.0, 1.0);
    if ((*b).dof == DOF_RZ) { sc = sincos_turns((*b).angle_turns, (*b).angle_frac_turns); }
    (*b).rot_sin = sc.x;
    (*b).rot_cos = sc.y;
}

// Offset of a member from its body's point, rotated by the body's angle (o: at angle 0, the
// member's `local`).
fn member_offset(o: vec3<f32>, b: Body) -> vec3<f32> {
    if (b.dof != DOF_RZ) { return o; }
    let c = b.rot_cos;
    let s = b.rot_sin;
    return vec3<f32>(c * o.x - s * o.y, s * o.x + c * o.y, o.z);
}

// Places member g of body b (its position and velocity follow the body); returns position(g).
fn place_member(g: u32, b: Body, o: vec3<f32>) -> vec3<f32> {
    let off = member_offset(o, b);
    // split the offset like a position: whole units exact, remainder below half a unit
    let q = round(off / sim.unit_m);
    let pi = b.pos_int.xyz + vec3<i32>(q);
    let pf = b.pos_frac.xyz + (off - q * sim.unit_m);
    put_pos_int(g, vec4<i32>(pi, 0));
    put_pos_frac(g, vec4<f32>(pf, own_pos_frac(g).w));
    member_velocity(g, b, off);
    return vec3<f32>(pi) * sim.unit_m + pf;
}

// rigid.place_members' work for member g of replica r, after body_step moved its body.
fn member_step(g: u32, r: u32, few: array<Body, FEW_BODIES>) {
    let b = member_body(r, g, few);
    let o = local[member_slot(g)].xyz;   // loaded once: the stores between would keep a second load
    if (has_flag(IMM_FIRST)) {
        // the member's speed at most: |v_z| + |omega| |offset| (a rotation keeps the offset's length)
        let speed = abs(body_vz(b)) + abs(body_omega(b)) * length(o);
        check_displacement(g, check_domain_at(g, place_member(g, b, o)), speed);
    } else if (has_flag(IMM_SECOND)) {
        member_velocity(g, b, member_offset(o, b));
    }
}

// The velocity and spin of member g of body b at offset `off` from the body's point.
fn member_velocity(g: u32, b: Body, off: vec3<f32>) {
    let w = vec3<f32>(0.0, 0.0, body_omega(b));
    put_vel(g, vec4<f32>(vec3<f32>(0.0, 0.0, body_vz(b)) + cross(w, off), 0.0));
    put_omega(g, vec4<f32>(w, 0.0));
}

// Second half-kick of a body from the reduced force (and torque) of its members' contacts.
fn body_second_half(b: ptr<function, Body>, r: u32) {
    let half_dt = 0.5 * sim.dt_s;
    if (ENERGY) { (*b).drive_work_j = (*b).drive_work_j + sim.dt_s * (*b).drive_torque_n_m * body_omega(*b); }
    if ((*b).dof == DOF_Z) {
        var az = (*b).force.z / (*b).mass_kg;
        if (GRAVITY) { az = az + replicas[r].gravity.z; }
        kick_vz(b, half_dt * az);
    }
    if ((*b).dof == DOF_RZ) {
        kick_omega(b, half_dt * ((*b).force.w + (*b).drive_torque_n_m) / (*b).inertia_kg_m2);
    }
}

// First half-kick of a body with the last force, and its move.
fn body_first_half(b: ptr<function, Body>, r: u32) {
    let half_dt = 0.5 * sim.dt_s;
    if ((*b).dof == DOF_Z) {
        var az = (*b).force.z / (*b).mass_kg;
        if (GRAVITY) { az = az + replicas[r].gravity.z; }
        kick_vz(b, half_dt * az);
        let fz = (*b).pos_frac.z + sim.dt_s * body_vz(*b);
        let q = round(fz / sim.unit_m);
        (*b).pos_int.z = (*b).pos_int.z + i32(q);
        (*b).pos_frac.z = fz - q * sim.unit_m;
    }
    if ((*b).dof == DOF_RZ) {
        kick_omega(b, half_dt * ((*b).force.w + (*b).drive_torque_n_m) / (*b).inertia_kg_m2);
        let fr = (*b).angle_frac_turns + sim.dt_s * body_omega(*b) * 0.15915494309189535;
        let q = round(fr / TURN_UNIT);
        (*b).angle_turns = (*b).angle_turns + bitcast<u32>(i32(q));
        (*b).angle_frac_turns = fr - q * TURN_UNIT;
    }
}

// One invocation per member of every replica (after body_step): its place and velocity.
@compute @workgroup_size(WG)
fn place_members(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                 @builtin(local_invocation_index) lid: u32) {
    let few = load_bodies();   // first: see load_bodies
    let release = cells_to_release();
    let q = sphere_index(wid, nwg, lid);
    let m = max(N_PER_REPLICA - N_GRAINS, 1u);   // no members: never dispatched, but must compile
    if (q >= (N_PER_REPLICA - N_GRAINS) * N_REPLICAS) { return; }
    let g = (q / m) * N_PER_REPLICA + N_GRAINS + q % m;
    release_cell(g, release);
    member_step(g, replica_of(g), few);
}

// The reduction of a body's members runs over RED_B lanes in a fixed order (lane v sums members
// v, v + RED_B, ...; then a tree, v += v + s for s = RED_B / 2 ... 1): that order sets the bits of
// the body's force. BODY_WG invocations hold RED_B / BODY_WG = 4 lanes each, v = lid + 64 j, and
// do the tree's first two levels (s = 128, 64) in registers: on lavapipe a workgroup runs on one
// core and every barrier switches between its SIMD batches, so 64 invocations and 7 barriers
// cost less than 256 and 9, for the same sums in the same order.
const RED_B: u32 = 256u;
const BODY_WG: u32 = 64u;
var<workgroup> red_b: array<vec4<f32>, 64>;

// Lane v of the reduction: members v, v + RED_B, ... of body b (force, and torque about +z).
fn member_sum(v: u32, b: Body, base: u32) -> vec4<f32> {
    var acc = vec4<f32>(0.0);
    for (var m = v; m < b.count; m += RED_B) {
        let g = base + b.first + m;
        let f = textureLoad(t_force, texel(g)).xyz;
        let arm = offset_from(g, b.pos_int.xyz, b.pos_frac.xyz);
        acc += vec4<f32>(f, cross(arm, f).z + textureLoad(t_torque, texel(g)).z);
    }
    return acc;
}

@compute @workgroup_size(64)
fn body_step(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let lid = lid3.x;
    let k = wid.x;
    let r = k / max(N_BODIES, 1u);   // N_BODIES = 0: never dispatched, but must compile
    let base = r * N_PER_REPLICA;
    var b = bodies[k];
    if (has_flag(IMM_SECOND) || !has_flag(IMM_FIRST)) {
        // lanes lid, lid + 64, lid + 128, lid + 192; tree levels 128 and 64 in registers
        let a0 = member_sum(lid, b, base);
        let a1 = member_sum(lid + BODY_WG, b, base);
        let a2 = member_sum(lid + 2u * BODY_WG, b, base);
        let a3 = member_sum(lid + 3u * BODY_WG, b, base);
        red_b[lid] = (a0 + a2) + (a1 + a3);
        workgroupBarrier();
        for (var s = BODY_WG / 2u; s > 0u; s = s / 2u) {
            if (lid < s) { red_b[lid] = red_b[lid] + red_b[lid + s]; }
            workgroupBarrier();
        }
        b.force = red_b[0];
        if (has_flag(IMM_SECOND)) { body_second_half(&b, r); }
    }
    if (has_flag(IMM_FIRST)) { body_first_half(&b, r); }
    set_rotation(&b);
    if (lid == 0u) { bodies[k] = b; }
}
