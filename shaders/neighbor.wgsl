// Neighbour search: uniform cell grid + Verlet list with a skin, all on the GPU.
//
// Each step `grid_bin` reads the rebuild flag raised by integrate (a grain moved more than skin/2
// since the last build) and returns at once when it is clear; its first invocation writes the
// indirect dispatch sizes of `build` and `commit`: zero workgroups when there is nothing to do.
// `commit` also clears the cell counts for the next rebuild and lowers the flag. So a step
// without a rebuild costs one empty direct dispatch and two empty indirect ones.
//
// Lists are full (i sees j and j sees i) and sorted by partner id. Sorting makes the force sum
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

@compute @workgroup_size(WG)
fn grid_bin(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = gid.x;
    let need = atomicLoad(&status[ST_REBUILD]) != 0u || imm.force_rebuild != 0u;
    if (g == 0u) {
        let n_commit = max(n_total(), sim.grid_dims.w * N_REPLICAS);
        indirect[0] = select(0u, (n_total() + WG - 1u) / WG, need);
        indirect[1] = 1u;
        indirect[2] = 1u;
        indirect[3] = select(0u, (n_commit + WG - 1u) / WG, need);
        indirect[4] = 1u;
        indirect[5] = 1u;
        if (need) { atomicAdd(&status[ST_N_REBUILDS], 1u); }
    }
    if (!need || g >= n_total()) { return; }
    let r = g / N_PER_REPLICA;
    let x = position(g);
    x_build[g] = vec4<f32>(x, 0.0);
    let c = cell_index(r, cell_coord(x));
    let slot = atomicAdd(&cell_count[c], 1u);
    if (slot < CELL_CAP) {
        cell_items[c * CELL_CAP + slot] = g - r * N_PER_REPLICA;
    } else {
        atomicMax(&status[ST_MAX_CELL_SEEN], slot + 1u);
        flag(FLAG_CELL_OVERFLOW, g);
    }
}

@compute @workgroup_size(WG)
fn build(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = gid.x;
    if (g >= n_total()) { return; }
    let r = g / N_PER_REPLICA;
    let base = r * N_PER_REPLICA;
    let i = g - base;
    let ri = radius(g);
    var my_body = NO_BODY;
    if (N_BODIES > 0u) { my_body = body_of[g]; }
    let c0 = cell_coord(position(g));
    let dims = vec3<i32>(sim.grid_dims.xyz);
    let out = g * MAX_NBR;
    var count = 0u;
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let c = c0 + vec3<i32>(dx, dy, dz);
                if (any(c < vec3<i32>(0)) || any(c >= dims)) { continue; }
                let ci = cell_index(r, c);
                let m = min(atomicLoad(&cell_count[ci]), CELL_CAP);
                for (var k = 0u; k < m; k++) {
                    let j = cell_items[ci * CELL_CAP + k];
                    if (j == i) { continue; }
                    let gj = base + j;
                    if (my_body != NO_BODY && body_of[gj] == my_body) { continue; }   // glued: no contact
                    let cut = ri + radius(gj) + sim.skin_m;
                    let d = separation(g, gj);
                    if (dot(d, d) < cut * cut) {
                        if (count < MAX_NBR) {
                            // insertion into the sorted list
                            var p = count;
                            while (p > 0u && nbr_tmp[out + p - 1u] > j) {
                                nbr_tmp[out + p] = nbr_tmp[out + p - 1u];
                                p--;
                            }
                            nbr_tmp[out + p] = j;
                        }
                        count++;
                    }
                }
            }
        }
    }
    if (count > MAX_NBR) {
        atomicMax(&status[ST_MAX_NBR_SEEN], count);
        flag(FLAG_NBR_OVERFLOW, g);
        count = MAX_NBR;
    }
    nbr_count_tmp[g] = count;
    // carry the history: merge the new sorted list with the old sorted list
    let old_n = nbr_count[g];
    var o = 0u;
    for (var k = 0u; k < count; k++) {
        let j = nbr_tmp[out + k];
        while (o < old_n && nbr[out + o] < j) { o++; }
        var s = vec4<f32>(0.0);
        if (FRICTION && o < old_n && nbr[out + o] == j) { s = hist[out + o]; }
        hist_tmp[out + k] = s;
    }
}

@compute @workgroup_size(WG)
fn commit(@builtin(global_invocation_id) gid: vec3<u32>) {
    let g = gid.x;
    if (g == 0u) { atomicStore(&status[ST_REBUILD], 0u); }
    if (g < sim.grid_dims.w * N_REPLICAS) { atomicStore(&cell_count[g], 0u); }
    if (g >= n_total()) { return; }
    let count = nbr_count_tmp[g];
    nbr_count[g] = count;
    let base = g * MAX_NBR;
    for (var k = 0u; k < count; k++) {
        nbr[base + k] = nbr_tmp[base + k];
        hist[base + k] = hist_tmp[base + k];
    }
}
