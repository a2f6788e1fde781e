// Grain-grain contacts, gathered per grain (no float atomics: deterministic sums).
//
// Every pair is evaluated by both of its grains, always in the canonical orientation
// a = lower id, b = higher id, from the same inputs with the same instructions: both copies of
// the history and both forces are bitwise equal, so f_b = -f_a exactly (Newton's third law) and
// the history is antisymmetric by construction (stored as s_ab in both lists).
//
// Walls (walls.wgsl) are added in the same pass, for the same grain.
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
        let n = d / dist;
        let xi = rsum - dist;
        let r_eff = ra * rb / rsum;
        let ma = props[ga].y;
        let mb = props[gb].y;
        let m_eff = ma * mb / (ma + mb);
        let pp = pair_params(r, grain_type(ga), grain_type(gb));
        let p = sqrt(r_eff * xi);
        let vr = vel[ga].xyz - vel[gb].xyz;
        let vn = dot(vr, n);
        let fn_mag = hertz_normal(pp, xi, p, m_eff, vn);
        var fab = fn_mag * n;
        var ft = vec3<f32>(0.0);
        var pt = 0.0;
        var slide = false;
        if (FRICTION) {
            var vt = vr - vn * n;
            if (ROTATION) { vt = vt - cross(ra * omega[ga].xyz + rb * omega[gb].xyz, n); }
            var s = hist[list + k].xyz;
            ft = tangential_history(pp, p, m_eff, abs(fn_mag), vt, n, &s, update, &slide);
            hist[list + k] = vec4<f32>(s, 0.0);
            fab = fab + ft;
            pt = -dot(ft, vt);
        }
        if (i_is_a && update) {
            let pn = p * m_eff * pp.gamma_n * vn * vn;
            wk += sim.dt_s * vec4<f32>(0.0, pn, pt, select(0.0, pt, slide));
        }
        // torque on a: -R_a n x F_t; on b: -R_b n x F_t (same sign, PHYSICS.md §1)
        let nxft = cross(n, ft);
        if (i_is_a) {
            f = f + fab;
            tau = tau - ra * nxft;
            n_upper = n_upper + 1.0;
        } else {
            f = f - fab;
            tau = tau - rb * nxft;
        }
        max_xi = max(max_xi, xi);
        energy = energy + 0.5 * hertz_energy(pp, xi, p);
        if (xi > sim.max_overlap_ratio * min(ra, rb)) { flag(FLAG_OVERLAP, g); }
    }
    var new_floor = 0.0;
    if (N_WALLS > 0u && !is_member(g)) { new_floor = wall_contacts(g, r, &f, &tau, &wk); }   // walls act on free grains
    if (update) { work[g] = work[g] + wk; }
    force[g] = vec4<f32>(f, 0.0);
    torque[g] = vec4<f32>(tau, 0.0);
    pair_obs[g] = vec4<f32>(n_upper, max_xi, energy, pair_obs[g].w + new_floor);   // w: cleared by observe
}
