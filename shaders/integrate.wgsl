// Velocity Verlet for translation and rotation (LAMMPS fix nve/sphere, PHYSICS.md §2), for the
// free grains; body members are placed from their body, which rigid.body_step has just moved,
// by rigid.place_members (rigid.wgsl).
//
// One pass does what the step needs between two contact passes: the second half-kick of the step
// whose forces were just computed (IMM_SECOND), and the first half-kick and drift of the next
// (IMM_FIRST). Fused, the two kicks use the same force and give bitwise the values of two
// separate passes; they are split only where a sample needs the velocities at a full step.
//
// Precision of positions: a step moves a grain by ~1e-8 m, a few f32 ulps of a coordinate
// in a 0.1 m container, so x += v dt in plain f32 would round every step by several percent.
// With COMPENSATED, a position is an i32 count of units (unit_m, a power of two ~1e-10 m chosen
// from the domain) plus an f32 remainder of at most half a unit. The step adds dx to the
// remainder (rounding at ~1e-15 m) and moves whole units into the integer: the renormalisation
// is exact, and integer arithmetic cannot be re-associated by a driver's optimiser (float
// compensated sums like TwoSum can be, and Mesa's NIR does fold them away: measured).
// Without COMPENSATED the integer part stays 0 and the remainder is a plain f32 position.

// g0: replicas[0].gravity, read at the top of the kernel (common.wgsl: uniform loads)
fn acceleration(g: u32, r: u32, mass_kg: f32, g0: vec3<f32>) -> vec3<f32> {
    var a = textureLoad(t_force, texel(g)).xyz / mass_kg;
    if (GRAVITY) {
        if (N_REPLICAS == 1u) { a = a + g0; } else { a = a + replicas[r].gravity.xyz; }
    }
    return a;
}

// The walls' motion at level imm.step, computed once for the contact pass (walls.wgsl).
fn store_wall_motion(k: u32) {
    let ws = wall_state(walls[k], imm.step);
    wall_now[2u * k] = vec4<f32>(ws.disp, 0.0);
    wall_now[2u * k + 1u] = vec4<f32>(ws.vel, 0.0);
}

// The grain invocation q advances: the free grains of each replica in turn. Body members are
// placed by rigid.place_members, so that neither pass runs the other's code under its mask (on
// a SIMD CPU adapter code that no lane takes still costs).
fn grain_of(q: u32) -> u32 {
    if (N_BODIES == 0u) { return q; }
    let n = max(N_GRAINS, 1u);   // a scene of bodies alone: never reached, but must compile
    return (q / n) * N_PER_REPLICA + q % n;
}

@compute @workgroup_size(WG)
fn step(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) lid: u32) {
    // uniform loads first, before any branch (common.wgsl)
    let release = cells_to_release();
    let g0 = replicas[0].gravity.xyz;
    let q = sphere_index(wid, nwg, lid);
    if (N_WALLS > 0u && q < N_REPLICAS * N_WALLS && (has_flag(IMM_FIRST) || has_flag(IMM_WALLS))) { store_wall_motion(q); }
    if (q >= N_GRAINS * N_REPLICAS) { return; }
    let g = grain_of(q);
    release_cell(g, release);
    let r = replica_of(g);
    let half_dt = 0.5 * sim.dt_s;
    let second = has_flag(IMM_SECOND);
    let first = has_flag(IMM_FIRST);
    if (!second && !first) { return; }
    let pr = textureLoad(t_props, texel(g));   // constant: x mass, z 1/I
    let a = acceleration(g, r, pr.x, g0);
    var v = own_vel(g).xyz;
    var x = vec3<f32>(0.0);
    if (second) { v = v + half_dt * a; }
    if (first) {
        v = v + half_dt * a;
        let pf = own_pos_frac(g);
        var pi = own_pos_int(g).xyz;
        var fr = pf.xyz + sim.dt_s * v;
        if (COMPENSATED) {
            let q = round(fr / sim.unit_m);   // whole units; unit_m is a power of two: exact
            pi = pi + vec3<i32>(q);
            put_pos_int(g, vec4<i32>(pi, 0));
            fr = fr - q * sim.unit_m;          // exact: |result| <= unit/2 is a multiple of ulp(fr)
        }
        put_pos_frac(g, vec4<f32>(fr, pf.w));
        x = vec3<f32>(pi) * sim.unit_m + fr;   // position(g), from the values just stored
    }
    put_vel(g, vec4<f32>(v, 0.0));
    if (ROTATION) {
        let dw = half_dt * textureLoad(t_torque, texel(g)).xyz * pr.z;
        var w = own_omega(g).xyz;
        if (second) { w = w + dw; }
        if (first) { w = w + dw; }
        put_omega(g, vec4<f32>(w, 0.0));
    }
    if (first) { check_displacement(g, check_domain_at(g, x), length(v)); }
}
