// Neighbour search: a uniform cell grid (a linked list per cell: cell_head, cell_next; no
// capacity per cell) and Verlet lists with a skin, rebuilt on the GPU: the host never learns
// when. When a grain of a level has moved beyond trigger_m since the last build (integrate.step
// or rigid.place_members raise the level's trigger word), the rebuild runs through the next passes
// of the step:
//   the contact pass of the first level before a build level (the multiples of BUILD_PERIOD, 4):
//     every sphere bins itself into the grid (pushed onto its cell's list by an atomic exchange)
//     and records where (s_xbuild) -- the forces of that level still use the old, exact lists;
//     it sets the workgroups of the next build_lists (build_args);
//   build_lists, before the contact pass of the build level: every sphere builds its sorted list
//     from the grid, carries each contact's history over by partner, and finds the walls within
//     reach (the grains that have any go into wall_list, for contact.wall_forces). Dispatched
//     indirectly at every build level, with zero workgroups unless a binning preceded it (on
//     lavapipe an empty indirect dispatch cost 45 us with wgpu's indirect validation, 5 us
//     without, which the host asks for: benches/dispatch.rs; hence not every step);
//   integrate (or rigid) pass after that contact pass: the sphere's cell is emptied for the next
//     binning.
// The old lists stay exact throughout: the trigger is 3/4 of half the skin, reached early by the
// distance the grain covers at its speed in the BUILD_PERIOD - 1 steps a binning may wait for a
// build level, and a grain moving more than half the skin from where its lists were built stops
// the run (FLAG_STALE).
//
// Lists are full (i sees j and j sees i) and sorted by partner. Sorting makes the force sum
// order independent of binning order (atomics) and of when rebuilds happen, and lets the
// tangential history be carried to the new list by a merge of two sorted lists.

fn cell_coord(x: vec3<f32>) -> vec3<i32> {
    let c = vec3<i32>(floor((x - sim.grid_lo.xyz) / sim.cell_size_m));
    return clamp(c, vec3<i32>(0), vec3<i32>(sim.grid_dims.xyz) - vec3<i32>(1));
}

fn cell_index(r: u32, c: vec3<i32>) -> u32 {
    let d = sim.grid_dims;
    return r * d.w + (u32(c.z) * d.y + u32(c.y)) * d.x + u32(c.x);
}

// Puts sphere g into the grid at its present position and marks it for the next build.
fn bin_sphere(g: u32, r: u32) {
    let x = position(g);
    textureStore(s_xbuild, texel(g), vec4<f32>(x, 0.0));
    let c = cell_index(r, cell_coord(x));
    cell_next[g] = atomicExchange(&cell_head[c], g - r * N_PER_REPLICA);
    build_state[g] = vec2<u32>(STAGE_BINNED, c);
}

// Builds the sorted list of sphere g from the grid (positions as binned), carries the
// histories of the old list over by partner, and sets the touch bits of the carried histories.
//
// No texel this invocation writes is read back by it: the old list and its histories are read
// first, the new list is sorted in private memory (lst), and each slot is stored once at the
// end. Vulkan and DX12 order an invocation's read of a storage texel after its own write; Metal
// needs a texture fence there, which naga does not emit, and WGSL's textureBarrier is a
// workgroup control barrier that cannot sit in this data-dependent loop. Private memory needs no
// fence on any backend. (The cost: LIST_CAP + 4 CARRY_CAP words of private memory per
// invocation, touched only at a rebuild; the scenario loader keeps run.max_neighbors within
// LIST_CAP.)
fn build_list(g: u32, r: u32) {
    let base = r * N_PER_REPLICA;
    let i = g - base;
    let ri = radius(g);
    var my_body = NO_BODY;
    if (N_BODIES > 0u) { my_body = body_of_sphere(g); }
    let xi = build_point(g);
    let c0 = cell_coord(xi);
    let dims = vec3<i32>(sim.grid_dims.xyz);
    // the old list's non-zero histories (its touching pairs) and their partners, in list order
    // (sorted by partner)
    let old_n = nbr_count[g];
    var carry: array<u32, CARRY_CAP>;
    var carry_h: array<vec3<u32>, CARRY_CAP>;
    var n_carry = 0u;
    if (FRICTION) {
        for (var k = 0u; k < old_n; k++) {
            let h = hist_at(slot_of(g, k));
            if (any(h != vec3<u32>(0u))) {
                if (n_carry < CARRY_CAP) {
                    carry[n_carry] = list_at(slot_of(g, k));
                    carry_h[n_carry] = h;
                }
                n_carry++;
            }
        }
        if (n_carry > CARRY_CAP) {
            flag(FLAG_CARRY_OVERFLOW, g);
            n_carry = CARRY_CAP;
        }
    }
    var lst: array<u32, LIST_CAP>;
    var count = 0u;
    var seen = 0u;   // candidates visited: bounded, for lavapipe's loop cap
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let c = c0 + vec3<i32>(dx, dy, dz);
                if (any(c < vec3<i32>(0)) || any(c >= dims)) { continue; }
                // the cell's spheres in the order binned (atomics): the sorted insertion below
                // makes the list independent of it
                var next = atomicLoad(&cell_head[cell_index(r, c)]);
                while (next != CELL_EMPTY && seen < MAX_CANDIDATES) {
                    let j = next;
                    next = cell_next[base + j];
                    seen++;
                    if (j == i) { continue; }
                    let gj = base + j;
                    if (N_BODIES > 0u && my_body != NO_BODY && body_of_sphere(gj) == my_body) { continue; }   // glued: no contact
                    let cut = ri + radius(gj) + sim.skin_m;
                    let d = xi - build_point(gj);
                    if (dot(d, d) < cut * cut) {
                        if (count < MAX_NBR) {
                            // insertion into the sorted list (MAX_NBR <= LIST_CAP: the loader)
                            var p = count;
                            while (p > 0u && lst[p - 1u] > j) {
                                lst[p] = lst[p - 1u];
                                p--;
                            }
                            lst[p] = j;
                        }
                        count++;
                    }
                }
            }
        }
    }
    atomicMax(&status[ST_MAX_NBR_SEEN], count);
    atomicMax(&status[ST_MAX_CANDIDATES], seen);
    if (seen >= MAX_CANDIDATES) { flag(FLAG_CROWDED, g); }
    if (count > MAX_NBR) {
        flag(FLAG_NBR_OVERFLOW, g);
        count = MAX_NBR;
    }
    // each slot stored once: its partner, and (friction) the history carried over by partner, a
    // merge of two sorted lists (zero where the partner had none), with its touch bit
    if (FRICTION) {
        for (var w = 0u; w < MASK_WORDS; w++) { touch[g * MASK_WORDS + w] = 0u; }
    }
    var o = 0u;
    for (var k = 0u; k < count; k++) {
        let j = lst[k];
        set_list(slot_of(g, k), j);
        if (FRICTION) {
            while (o < n_carry && carry[o] < j) { o++; }
            if (o < n_carry && carry[o] == j) {
                set_hist(slot_of(g, k), carry_h[o]);
                touch[g * MASK_WORDS + k / 32u] |= 1u << (k % 32u);
            } else {
                set_hist(slot_of(g, k), vec3<u32>(0u));
            }
        }
    }
    nbr_count[g] = count;
}

// The rebuild's second stage (see the top): one invocation per sphere, all of them binned.
@compute @workgroup_size(WG)
fn build_lists(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_index) lid: u32) {
    let g = sphere_index(wid, nwg, lid);
    if (g >= n_total() || build_state[g].x != STAGE_BINNED) { return; }
    let r = g / N_PER_REPLICA;
    build_list(g, r);
    if (N_WALLS > 0u && !is_member(g)) {
        let mask = wall_candidates(g, r);
        wall_mask[g] = mask;
        // the grains contact.wall_forces visits until the next rebuild
        if (mask != 0u) { wall_list[atomicAdd(&status[ST_WALL_COUNTING], 1u)] = g; }
    }
    build_state[g].x = STAGE_BUILT;
    if (g == 0u) {
        atomicAdd(&status[ST_N_REBUILDS], 1u);
        atomicStore(&status[ST_BUILT], 1u);
    }
}
