// Velocity Verlet for translation and rotation (LAMMPS fix nve/sphere, PHYSICS.md §2).
//
// Precision of positions: a step moves a grain by ~1e-8 m, a few f32 ulps of a coordinate
// in a 0.1 m container, so x += v dt in plain f32 would round every step by several percent.
// With COMPENSATED, a position is the unevaluated sum hi + lo of two f32 (|lo| <= ulp(hi)/2),
// and the update is an error-free TwoSum (Knuth): no rounding is lost, ~48 significant bits.
// TwoSum needs strict IEEE evaluation; WGSL/SPIR-V forbid reassociation, and the test
// `position_precision` measures the result on the adapter in use.

fn two_sum(a: vec3<f32>, b: vec3<f32>) -> array<vec3<f32>, 2> {
    let s = a + b;
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    return array<vec3<f32>, 2>(s, err);
}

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
    let v = vel[g].xyz + half_dt * acceleration(g, r);
    vel[g] = vec4<f32>(v, 0.0);
    let dx = sim.dt_s * v;
    var x: vec3<f32>;
    if (COMPENSATED) {
        // hi + (lo + dx): lo + dx is tiny and exact enough; renormalise so hi carries the bulk.
        let t = two_sum(pos_hi[g].xyz, pos_lo[g].xyz + dx);
        pos_hi[g] = vec4<f32>(t[0], pos_hi[g].w);
        pos_lo[g] = vec4<f32>(t[1], 0.0);
        x = t[0] + t[1];
    } else {
        x = pos_hi[g].xyz + dx;
        pos_hi[g] = vec4<f32>(x, pos_hi[g].w);
    }
    if (ROTATION) {
        omega[g] = vec4<f32>(omega[g].xyz + half_dt * torque[g].xyz * props[g].z, 0.0);
    }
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
    vel[g] = vec4<f32>(vel[g].xyz + half_dt * acceleration(g, r), 0.0);
    if (ROTATION) {
        omega[g] = vec4<f32>(omega[g].xyz + half_dt * torque[g].xyz * props[g].z, 0.0);
    }
}
