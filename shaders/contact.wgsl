// Grain-grain contacts, gathered per grain (no float atomics: deterministic sums).
//
// Every pair is evaluated by both of its grains, always in the canonical orientation
// a = lower index, b = higher index, from the same inputs with the same instructions: both
// copies of the history and both forces are bitwise equal, so f_b = -f_a exactly (Newton's third
// law) and the history is antisymmetric by construction (stored as s_ab in both lists).
//
// The walls (walls.wgsl) are added in the same pass, for the same grain.
// Writes force/torque (overwriting the previous step's), and per-grain observables.

@compute @workgroup_size(WG)
fn pair_forces(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = gid.x;
    if (g >= n_total()) { return; }
    let r = g / N_PER_REPLICA;
    let base = r * N_PER_REPLICA;
    let i = g - base;
    let update = imm.update_history != 0u;
    var f = vec3<f32>(0.0);
    var tau = vec3<f32>(0.0);
    var n_upper = 0.0;
    var max_xi = 0.0;
    var energy = 0.0;
    var wk = vec4<f32>(0.0);
    let list = g * MAX_NBR;
    let count = nbr_count[g];
    for (var k = 0u; k < count; k++) {
        let j = nbr[list + k];
        let gj = base + j;
        let i_is_a = i < j;
        let ga = select(gj, g, i_is_a);
        let gb = select(g, gj, i_is_a);
        let d = separation(ga, gb);
        let ra = radius(ga);
        let rb = radius(gb);
        let rsum = ra + rb;
        let rsq = dot(d, d);
        if (rsq >= rsum * rsum) {
            hist[list + k] = vec4<f32>(0.0);   // contact over: history erased
            continue;
        }
        let dist = sqrt(rsq);
        let ma = props[ga].y;
        let mb = props[gb].y;
        var c: Contact;
        c.n = d / dist;
        c.xi = rsum - dist;
        c.r_eff = ra * rb / rsum;
        c.m_eff = ma * mb / (ma + mb);
        c.vr = vel[ga].xyz - vel[gb].xyz;
        c.w_sum = vec3<f32>(0.0);
        if (ROTATION) { c.w_sum = ra * omega[ga].xyz + rb * omega[gb].xyz; }
        let pp = pair_params(r, grain_type(ga), grain_type(gb));
        var s = vec3<f32>(0.0);
        if (FRICTION) { s = hist[list + k].xyz; }
        let cf = contact_force(pp, c, &s, update);
        if (FRICTION) { hist[list + k] = vec4<f32>(s, 0.0); }
        if (i_is_a && update) { wk += energy_terms(cf, 0.0); }
        // torque on a: -R_a n x F_t; on b: -R_b n x F_t (same sign, PHYSICS.md §1)
        let nxft = cross(c.n, cf.ft);
        if (i_is_a) {
            f = f + cf.f;
            tau = tau - ra * nxft;
            n_upper = n_upper + 1.0;
        } else {
            f = f - cf.f;
            tau = tau - rb * nxft;
        }
        max_xi = max(max_xi, c.xi);
        energy = energy + 0.5 * cf.energy_j;
        if (c.xi > sim.max_overlap_ratio * min(ra, rb)) { flag(FLAG_OVERLAP, g); }
    }
    var new_floor = 0.0;
    if (N_WALLS > 0u && !is_member(g)) { new_floor = wall_contacts(g, r, &f, &tau, &wk); }   // walls act on free grains
    if (update) { work[g] = work[g] + wk; }
    force[g] = vec4<f32>(f, 0.0);
    torque[g] = vec4<f32>(tau, 0.0);
    pair_obs[g] = vec4<f32>(n_upper, max_xi, energy, pair_obs[g].w + new_floor);   // w: cleared by observe
}
