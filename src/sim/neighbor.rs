//! Neighbour search (shaders/neighbor.wgsl): the cell grid, sorted Verlet lists rebuilt on the
//! GPU when a grain has moved more than half the skin, and the contact histories carried to the
//! new lists.

use anyhow::{bail, Result};

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates};
use crate::gpu::pipeline::{Bound, KernelDef, Specialisation, R, RW};
use crate::gpu::Gpu;
use crate::scenario::Scene;
use crate::state::State;

pub const GRID_BIN: KernelDef = KernelDef {
    name: "neighbor.grid_bin",
    modules: &[wgsl::COMMON, wgsl::NEIGHBOR],
    entry: "grid_bin",
    uses: &[
        (SIM, R),
        (POS_FRAC, R),
        (POS_INT, R),
        (X_BUILD, RW),
        (CELL_COUNT, RW),
        (CELL_ITEMS, RW),
        (STATUS, RW),
        (INDIRECT, RW),
    ],
};

pub const BUILD: KernelDef = KernelDef {
    name: "neighbor.build",
    modules: &[wgsl::COMMON, wgsl::NEIGHBOR],
    entry: "build",
    uses: &[
        (SIM, R),
        (POS_FRAC, R),
        (POS_INT, R),
        (NBR, R),
        (NBR_COUNT, R),
        (HIST, R),
        (NBR_TMP, RW),
        (NBR_COUNT_TMP, RW),
        (HIST_TMP, RW),
        (CELL_COUNT, RW),
        (CELL_ITEMS, R),
        (STATUS, RW),
        (BODY_OF, R),
    ],
};

pub const COMMIT: KernelDef = KernelDef {
    name: "neighbor.commit",
    modules: &[wgsl::COMMON, wgsl::NEIGHBOR],
    entry: "commit",
    uses: &[
        (SIM, R),
        (NBR, RW),
        (NBR_COUNT, RW),
        (HIST, RW),
        (NBR_TMP, R),
        (NBR_COUNT_TMP, R),
        (HIST_TMP, R),
        (CELL_COUNT, RW),
        (STATUS, RW),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&GRID_BIN, &BUILD, &COMMIT];

/// Byte offsets in the indirect buffer of the rebuild's two dispatches.
pub const INDIRECT_BUILD: u64 = 0;
pub const INDIRECT_COMMIT: u64 = 12;

/// The uniform cell grid of one replica.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub lo: [f64; 3],
    pub dims: [u32; 3],
    pub cell_m: f64,
    pub cell_cap: u32,
}

impl Grid {
    pub fn cells(&self) -> u32 {
        self.dims.iter().product()
    }
}

/// Cells of at least one cut-off (2 R_max + skin) over the domain, coarsened for huge sparse
/// domains to stay within 2^22 cells per replica (the capacity per cell grows to match).
pub fn plan_grid(s: &Scene) -> Grid {
    let mut cell = 2.0 * s.r_max() + s.skin_m;
    let ext: Vec<f64> = (0..3).map(|a| s.domain_hi_m[a] - s.domain_lo_m[a]).collect();
    let mut cap = s.cell_capacity;
    loop {
        let n: f64 = ext.iter().map(|e| (e / cell).ceil().max(1.0)).product();
        if n <= (1u64 << 22) as f64 {
            break;
        }
        cell *= 1.25;
        cap = ((cap as f64) * 1.25f64.powi(3)).ceil() as u32;
    }
    let dims = [0, 1, 2].map(|a| ((ext[a] / cell).ceil() as u32).max(1));
    Grid { lo: s.domain_lo_m, dims, cell_m: cell, cell_cap: cap.min(1024) }
}

/// Neighbour lists (sorted by partner) with their histories, and wall histories: a restored
/// state's contacts enter as the "old" lists, so the first build carries them over by partner
/// like any rebuild.
pub struct Lists {
    pub nbr: Vec<u32>,
    pub count: Vec<u32>,
    pub hist: Vec<[f32; 4]>,
    pub wall_hist: Vec<[f32; 4]>,
}

pub fn restored_lists(states: &[&State], replicas: usize, n: usize, max_nbr: usize, n_walls: usize) -> Result<Lists> {
    let mut l = Lists {
        nbr: vec![0; replicas * n * max_nbr],
        count: vec![0; replicas * n],
        hist: vec![[0.0; 4]; replicas * n * max_nbr],
        wall_hist: vec![[0.0; 4]; replicas * n * n_walls],
    };
    for (ri, st) in states.iter().enumerate() {
        let mut lists: Vec<Vec<(u32, [f32; 3])>> = vec![Vec::new(); n];
        for p in &st.pairs {
            let (a, b) = (p.a as usize, p.b as usize);
            if a >= n || b >= n {
                bail!("restored contact ({a}, {b}) is outside the {n} spheres of the scene");
            }
            lists[a].push((p.b, p.s_m));
            lists[b].push((p.a, p.s_m));
        }
        for (i, list) in lists.iter_mut().enumerate() {
            list.sort_by_key(|e| e.0);
            if list.len() > max_nbr {
                bail!("restored sphere {i} has {} contacts, over run.max_neighbors = {max_nbr}", list.len());
            }
            let g = ri * n + i;
            l.count[g] = list.len() as u32;
            for (k, (j, sv)) in list.iter().enumerate() {
                l.nbr[g * max_nbr + k] = *j;
                l.hist[g * max_nbr + k] = [sv[0], sv[1], sv[2], 0.0];
            }
        }
        for h in &st.walls {
            if h.grain as usize >= n || h.wall as usize >= n_walls {
                bail!("restored wall contact ({}, {}) is outside the scene", h.grain, h.wall);
            }
            l.wall_hist[(ri * n + h.grain as usize) * n_walls + h.wall as usize] = [h.s_m[0], h.s_m[1], h.s_m[2], 0.0];
        }
    }
    Ok(l)
}

pub struct Neighbor {
    grid_bin: Bound,
    build: Bound,
    commit: Bound,
}

impl Neighbor {
    pub fn new(gpu: &Gpu, spec: &Specialisation, buffers: &[wgpu::Buffer]) -> Result<Self> {
        Ok(Neighbor {
            grid_bin: Bound::new(gpu, &GRID_BIN, spec, buffers)?,
            build: Bound::new(gpu, &BUILD, spec, buffers)?,
            commit: Bound::new(gpu, &COMMIT, spec, buffers)?,
        })
    }

    /// Bins the grains when a rebuild is due and writes the sizes of the next two dispatches
    /// (zero when there is nothing to do).
    pub fn grid_bin(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, groups: u32) {
        self.grid_bin.dispatch(pass, imm, groups);
    }

    pub fn build(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, indirect: &wgpu::Buffer) {
        self.build.dispatch_indirect(pass, imm, indirect, INDIRECT_BUILD);
    }

    pub fn commit(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, indirect: &wgpu::Buffer) {
        self.commit.dispatch_indirect(pass, imm, indirect, INDIRECT_COMMIT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_cells_cover_the_domain_and_coarsen_for_huge_domains() {
        let text = "[domain]\nlo_m = [-0.05, -0.05, 0.0]\nhi_m = [0.05, 0.05, 0.1]\n[run]\ndt_s = 1e-6\nsteps = 1\n\
                    [materials.g]\nk_n = 6e7\n[[particles.list]]\nmaterial = \"g\"\nx_m = [0.0, 0.0, 0.05]\nradius_m = 2e-3\nmass_kg = 2.7e-4\n";
        let s = crate::scenario::load_str(text, "t", std::path::Path::new("."), &[]).unwrap();
        let g = plan_grid(&s);
        let cut = 2.0 * 2e-3 + s.skin_m;
        assert!((g.cell_m - cut).abs() < 1e-15);
        for a in 0..3 {
            assert!(g.dims[a] as f64 * g.cell_m >= s.domain_hi_m[a] - s.domain_lo_m[a]);
        }
        let huge =
            crate::scenario::load_str(text, "t", std::path::Path::new("."), &["domain.hi_m=[50.0, 50.0, 50.0]".into()])
                .unwrap();
        let g = plan_grid(&huge);
        assert!(g.cells() <= 1 << 22);
        assert!(g.cell_m > cut && g.cell_cap > s.cell_capacity);
    }
}
