// Velocity Verlet for translation and rotation (LAMMPS fix nve/sphere, PHYSICS.md §2).
//
// Precision of positions: a step moves a grain by ~1e-8 m, a few f32 ulps of a coordinate
// in a 0.1 m container, so x += v dt in plain f32 would round every step by several percent.
// With COMPENSATED, a position is an i32 count of units (unit_m, a power of two ~1e-10 m chosen
// from the domain) plus an f32 remainder of at most half a unit. The step adds dx to the
// remainder (rounding at ~1e-15 m) and moves whole units into the integer: the renormalisation
// is exact, and integer arithmetic cannot be re-associated by a driver's optimiser (float
// compensated sums like TwoSum can be, and Mesa's NIR does fold them away: measured).
// Without COMPENSATED the integer part stays 0 and the remainder is a plain f32 position.

fn acceleration(g: u32, r: u32) -> vec3<f32> {
    var a = force[g].xyz / props[g].x;
    if (GRAVITY) { a = a + replicas[r].gravity.xyz; }
    return a;
}

@compute @workgroup_size(WG)
fn first_half(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = gid.x;
    if (g >= n_total()) { return; }
    let r = g / N_PER_REPLICA;
    let half_dt = 0.5 * sim.dt_s;
    if (is_member(g)) {
        place_member(g, r);
    } else {
        let v = vel[g].xyz + half_dt * acceleration(g, r);
        vel[g] = vec4<f32>(v, 0.0);
        var fr = pos_frac[g].xyz + sim.dt_s * v;
        if (COMPENSATED) {
            let q = round(fr / sim.unit_m);   // whole units; unit_m is a power of two: exact
            pos_int[g] = vec4<i32>(pos_int[g].xyz + vec3<i32>(q), 0);
            fr = fr - q * sim.unit_m;          // exact: |result| <= unit/2 is a multiple of ulp(fr)
        }
        pos_frac[g] = vec4<f32>(fr, pos_frac[g].w);
        if (ROTATION) {
            omega[g] = vec4<f32>(omega[g].xyz + half_dt * torque[g].xyz * props[g].z, 0.0);
        }
    }
    let x = position(g);
    // NaN fails every comparison, so a non-finite position is caught here as well.
    let inside = all(x >= sim.domain_lo.xyz) && all(x <= sim.domain_hi.xyz);
    if (!inside) { flag(FLAG_DOMAIN, g); }
    let d = x - x_build[g].xyz;
    let half_skin = 0.5 * sim.skin_m;
    if (dot(d, d) > half_skin * half_skin) { atomicOr(&status[ST_REBUILD], 1u); }
}

@compute @workgroup_size(WG)
fn second_half(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = gid.x;
    if (g >= n_total()) { return; }
    let r = g / N_PER_REPLICA;
    let half_dt = 0.5 * sim.dt_s;
    if (is_member(g)) {
        member_velocity(g, r);
        return;
    }
    vel[g] = vec4<f32>(vel[g].xyz + half_dt * acceleration(g, r), 0.0);
    if (ROTATION) {
        omega[g] = vec4<f32>(omega[g].xyz + half_dt * torque[g].xyz * props[g].z, 0.0);
    }
}
