// Grain-grain contacts, gathered per sphere (no float atomics: deterministic sums); then the
// binning of neighbor.wgsl if a rebuild was triggered and the next level is a build level, which
// also sets the workgroups of that level's neighbor.build_lists (an indirect dispatch, empty
// otherwise). The walls follow in
// contact.wall_forces (contact_walls.wgsl), over the grains that may touch one. On a SIMD CPU
// adapter code that a lane skips still runs under its mask, so the list build and the walls
// are kernels of their own rather than branches of this one.
//
// Every pair is evaluated by both of its spheres, always in the canonical orientation
// a = lower index, b = higher index, from the same inputs with the same instructions: both
// copies of the history and both forces are bitwise equal, so f_b = -f_a exactly (Newton's third
// law) and the history is antisymmetric by construction (stored as s_ab in both lists).
//
// Two loops per 32 partners: the first tests the distance to each and keeps a bit per touching
// one (the histories of contacts that ended are then erased by their bits), the second evaluates
// the contact model over the set bits, in list order. On a SIMD adapter the expensive loop then runs as many times
// as the busiest lane has contacts, not partners. Writes force/torque (s_force, s_torque: overwriting
// the previous step's) and per-sphere observables.

// Separation a - b (m) of a pair in canonical orientation (a = lower index) from the lattice
// (integer) and fractional parts of the two positions.
fn pair_separation(own_int: vec3<i32>, own_frac: vec3<f32>, part_int: vec3<i32>, part_frac: vec3<f32>,
              i_is_a: bool) -> vec3<f32> {
    let a_int = select(part_int, own_int, i_is_a);
    let b_int = select(own_int, part_int, i_is_a);
    let a_frac = select(part_frac, own_frac, i_is_a);
    let b_frac = select(own_frac, part_frac, i_is_a);
    return vec3<f32>(a_int - b_int) * sim.unit_m + (a_frac - b_frac);
}

// Sphere g goes into the grid in this pass: a rebuild was triggered at this level and the next
// level dispatches neighbor.build_lists (or the pass only bins), and its lists are not the ones
// built at the last build level. (The uniform tests first: the per-sphere load only in a step
// that bins.) `triggered`: this level's trigger word, read at the top of the kernel (common.wgsl:
// uniform loads).
fn bins_now(g: u32, triggered: bool) -> bool {
    let due = builds_at(imm.step + 1u) && triggered;
    return (has_flag(IMM_BIN_ONLY) || due) && build_state[g].x == STAGE_IDLE;
}

@compute @workgroup_size(WG)
fn pair_forces(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_index) lid: u32) {
    let triggered = atomicLoad(&status[trigger_word(imm.step)]) != 0u;   // first: common.wgsl
    let g = sphere_index(wid, nwg, lid);
    if (g == 0u) {
        // the trigger word of the next level is raised by the next integrate pass: clear it now
        atomicStore(&status[trigger_word(imm.step + 1u)], 0u);
        // a build before this pass: the passes after it empty the cells (release_cell)
        atomicStore(&status[ST_RELEASE], atomicLoad(&status[ST_BUILT]));
        atomicStore(&status[ST_BUILT], 0u);
        // every sphere is at the same stage: sphere 0 binning now means all build next
        let bins0 = bins_now(0u, triggered);
        build_args[0] = select(0u, nwg.x, bins0);
        build_args[1] = nwg.y;
        build_args[2] = 1u;
        if (N_WALLS > 0u) {
            if (bins0) {
                // the next build counts its grains afresh; the old list serves this step's walls
                atomicStore(&status[ST_WALL_COUNTING], 0u);
            } else {
                // the last build's list: its length and the workgroups covering it (x at most
                // this pass's, which respects the adapter's limit per dimension)
                let n = atomicLoad(&status[ST_WALL_COUNTING]);
                atomicStore(&status[ST_WALL_GRAINS], n);
                let groups = (n + WG - 1u) / WG;
                let x = min(groups, nwg.x);
                wall_args[0] = x;
                wall_args[1] = select(1u, (groups + x - 1u) / max(x, 1u), x > 0u);
                wall_args[2] = 1u;
            }
        }
    }
    if (g >= n_total()) { return; }
    let r = g / N_PER_REPLICA;
    let base = r * N_PER_REPLICA;
    let i = g - base;
    let bins = bins_now(g, triggered);
    if (has_flag(IMM_BIN_ONLY)) {
        if (bins) { bin_sphere(g, r); }
        return;
    }
    let count = nbr_count[g];
    let update = has_flag(IMM_UPDATE);
    // this sphere's data, read once (from the mirror textures, as the partners' below)
    let own_t = texel(g);
    let own_int = textureLoad(t_pos_int, own_t).xyz;
    let own_pf = textureLoad(t_pos_frac, own_t);
    let own_frac = own_pf.xyz;
    let own_r = own_pf.w;
    let own_props = textureLoad(t_props, own_t);
    let own_m = own_props.y;
    let own_type = bitcast<u32>(own_props.w);
    let own_v = textureLoad(t_vel, own_t).xyz;
    var own_w = vec3<f32>(0.0);
    if (ROTATION) { own_w = textureLoad(t_omega, own_t).xyz; }

    // one pair table for all when there is one material
    var pp_one = pair_entry(r * N_TYPES * N_TYPES);
    var f = vec3<f32>(0.0);
    var tau = vec3<f32>(0.0);
    var n_upper = 0.0;
    var max_xi = 0.0;
    var energy = 0.0;
    var wk = vec4<f32>(0.0);
    // an overlap beyond the bound, flagged once after the loops (flag's three atomics are loops
    // over the lanes on lavapipe, run under the mask even where no lane takes them)
    var over = false;
    // the list in chunks of 32 partners (one touch word each). The touching partners are kept as
    // bits, and loop 2 reloads what it needs, rather than in an indexed private array (on
    // lavapipe an access to one at a data-dependent index costs about a buffer load:
    // benches/loads.rs priv_arr) and there is no cap on the contacts of one sphere.
    for (var k0 = 0u; k0 < count; k0 += 32u) {
        let k1 = min(count, k0 + 32u);
        var was = 0u;
        if (FRICTION) { was = touch[g * MASK_WORDS + k0 / 32u]; }
        var now = 0u;
        for (var k = k0; k < k1; k++) {
            let j = partner_at(slot_of(g, k));
            let tj = texel(base + j);
            let i_is_a = i < j;
            let part_frac = textureLoad(t_pos_frac, tj);
            let d = pair_separation(own_int, own_frac, textureLoad(t_pos_int, tj).xyz, part_frac.xyz, i_is_a);
            let rsum = select(part_frac.w, own_r, i_is_a) + select(own_r, part_frac.w, i_is_a);
            now |= select(0u, 1u << (k - k0), dot(d, d) < rsum * rsum);
        }
        if (FRICTION) {
            // the contacts that ended: their histories erased, in a loop of their own (most
            // steps none; inside the loop above the stores ran under the mask for every partner)
            var ended = was & ~now;
            while (ended != 0u) {
                set_hist(slot_of(g, k0 + firstTrailingBit(ended)), vec3<u32>(0u));
                ended &= ended - 1u;
            }
            // (stored only when it changed: most steps no contact begins or ends)
            if (now != was) { touch[g * MASK_WORDS + k0 / 32u] = now; }
        }

        var left = now;
        while (left != 0u) {
            let k = k0 + firstTrailingBit(left);
            left &= left - 1u;
            let j = partner_at(slot_of(g, k));
            let tj = texel(base + j);
            let i_is_a = i < j;
            let part_frac = textureLoad(t_pos_frac, tj);
            // the same expression as in the test above: the same bits
            let d = pair_separation(own_int, own_frac, textureLoad(t_pos_int, tj).xyz, part_frac.xyz, i_is_a);
            let part_r = part_frac.w;
            let ra = select(part_r, own_r, i_is_a);
            let rb = select(own_r, part_r, i_is_a);
            let rsum = ra + rb;
            let dist = sqrt(dot(d, d));
            let part_props = textureLoad(t_props, tj);
            let part_m = part_props.y;
            let ma = select(part_m, own_m, i_is_a);
            let mb = select(own_m, part_m, i_is_a);
            let part_v = textureLoad(t_vel, tj).xyz;
            var c: Contact;
            c.n = d / dist;
            c.xi = pair_overlap(rsum, dist);   // >= 0 for a grazing pair (numerics.wgsl)
            c.r_eff = ra * rb / rsum;
            c.m_eff = ma * mb / (ma + mb);
            c.vr = select(part_v, own_v, i_is_a) - select(own_v, part_v, i_is_a);
            c.w_sum = vec3<f32>(0.0);
            if (ROTATION) {
                let part_w = textureLoad(t_omega, tj).xyz;
                c.w_sum = ra * select(part_w, own_w, i_is_a) + rb * select(own_w, part_w, i_is_a);
            }
            var pp = pp_one;
            if (N_TYPES > 1u) {
                let part_type = bitcast<u32>(part_props.w);
                pp = pair_params(r, select(part_type, own_type, i_is_a), select(own_type, part_type, i_is_a));
            }
            var s = vec3<f32>(0.0);
            if (FRICTION) { s = bitcast<vec3<f32>>(hist_at(slot_of(g, k))); }
            let cf = contact_force(pp, c, &s, update);
            if (FRICTION) { set_hist(slot_of(g, k), bitcast<vec3<u32>>(s)); }
            // (selects rather than branches here: on lavapipe a branch runs both sides under the
            // mask, with the mask's upkeep on top; x + 0 and x + (-y) are bitwise x and x - y)
            if (ENERGY && update) { wk += select(vec4<f32>(0.0), energy_terms(cf, 0.0), i_is_a); }
            // torque on a: -R_a n x F_t; on b: -R_b n x F_t (same sign, PHYSICS.md §1)
            let nxft = cross(c.n, cf.ft);
            f = f + select(-cf.f, cf.f, i_is_a);
            tau = tau - select(rb, ra, i_is_a) * nxft;
            n_upper = n_upper + select(0.0, 1.0, i_is_a);
            max_xi = max(max_xi, c.xi);
            energy = energy + 0.5 * cf.energy_j;
            over = over | (c.xi > sim.max_overlap_ratio * min(ra, rb));
        }
    }
    if (over) { flag(FLAG_OVERLAP, g); }
    if (ENERGY && update) { let tw = texel(g); textureStore(s_work, tw, textureLoad(s_work, tw) + wk); }
    textureStore(s_force, texel(g), vec4<f32>(f, 0.0));
    // bodies take their members' torques even when grains do not spin
    if (ROTATION || N_BODIES > 0u) { textureStore(s_torque, texel(g), vec4<f32>(tau, 0.0)); }
    // only where observe.reduce will read them (w: the walls', cleared by observe)
    if (has_flag(IMM_OBSERVED)) { pair_obs[g] = vec4<f32>(n_upper, max_xi, energy, pair_obs[g].w); }

    // a rebuild was triggered at this level: bin now (the forces above used the exact old lists)
    if (bins) { bin_sphere(g, r); }
}
