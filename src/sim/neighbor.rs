//! Neighbour search (shaders/neighbor.wgsl): the cell grid and the sorted Verlet lists, rebuilt
//! on the GPU when a grain has moved beyond the trigger (3/4 of half the skin), with the contact
//! histories carried to the new lists. The contact pass bins the spheres; `neighbor.build_lists`
//! builds the lists, dispatched indirectly before every contact pass with the workgroups the
//! binning wrote (none in a step without a rebuild). This module also plans the grid and turns a
//! saved state's contacts into the first lists.

use anyhow::{bail, Result};

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates};
use crate::gpu::pipeline::{Bound, KernelDef, Resources, Specialisation, R, RW};
use crate::gpu::Gpu;
use crate::scenario::Scene;
use crate::state::State;

pub const BUILD_LISTS: KernelDef = KernelDef {
    name: "neighbor.build_lists",
    modules: with_contact_model!(wgsl::NEIGHBOR),
    entry: "build_lists",
    uses: &[
        (SIM, R),
        (POS_FRAC, R),
        (POS_INT, R),
        (X_BUILD, R),
        (WALL_OBS, RW),
        (NBR, RW),
        (NBR_COUNT, RW),
        (HIST, RW),
        (TOUCH, RW),
        (WALL_HIST, RW),
        (CELL_HEAD, RW),
        (CELL_NEXT, R),
        (STATUS, RW),
        (BODY_OF, R),
        (WALL_MASK, RW),
        (WALL_NOW, R),
        (BUILD_STATE, RW),
        (WALL_LIST, RW),
        (T_WALLS, R),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&BUILD_LISTS];

pub struct Neighbor {
    build_lists: Bound,
}

impl Neighbor {
    pub fn new(gpu: &Gpu, spec: &Specialisation, res: &Resources) -> Result<Self> {
        Ok(Neighbor { build_lists: Bound::new(gpu, &BUILD_LISTS, spec, res)? })
    }

    /// One invocation per sphere, as many workgroups as `args` (the build_args buffer) holds.
    pub fn build_lists(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, args: &wgpu::Buffer) {
        self.build_lists.dispatch_indirect(pass, imm, args);
    }
}

/// The uniform cell grid of one replica. Each cell is the head of a linked list of the spheres
/// binned into it (cell_head, cell_next): no capacity per cell, 4 bytes per cell and per sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub lo: [f64; 3],
    pub dims: [u32; 3],
    pub cell_m: f64,
}

impl Grid {
    pub fn cells(&self) -> u32 {
        self.dims.iter().product()
    }
}

/// Cells of at least one cut-off (2 R_max + skin) over the domain, coarsened (by 1.25 at a
/// time) until there are at most max(CELLS_PER_SPHERE N, MIN_CELLS) per replica: a tall or sparse
/// domain costs a few bytes per sphere, and a build visits a few more candidates per cell.
pub fn plan_grid(s: &Scene) -> Grid {
    let mut cell = 2.0 * s.r_max() + s.skin_m;
    let ext: Vec<f64> = (0..3).map(|a| s.domain_hi_m[a] - s.domain_lo_m[a]).collect();
    let spheres = (s.particles.len() + s.n_members()) as f64;
    let most = (CELLS_PER_SPHERE * spheres).max(MIN_CELLS);
    while ext.iter().map(|e| (e / cell).ceil().max(1.0)).product::<f64>() > most {
        cell *= 1.25;
    }
    let dims = [0, 1, 2].map(|a| ((ext[a] / cell).ceil() as u32).max(1));
    Grid { lo: s.domain_lo_m, dims, cell_m: cell }
}

/// Grid cells allowed per sphere, and in any case (see [`plan_grid`]).
pub const CELLS_PER_SPHERE: f64 = 2.0;
pub const MIN_CELLS: f64 = 4096.0;

/// Neighbour lists (sorted by partner) with their histories, and wall histories: a restored
/// state's contacts enter as the "old" lists, so the first build carries them over by partner
/// like any rebuild.
pub struct Lists {
    pub nbr: Vec<u32>,
    pub count: Vec<u32>,
    pub hist: Vec<[f32; 3]>,
    pub wall_hist: Vec<[f32; 3]>,
}

pub fn restored_lists(states: &[&State], replicas: usize, n: usize, max_nbr: usize, n_walls: usize) -> Result<Lists> {
    let mut l = Lists {
        nbr: vec![0; replicas * n * max_nbr],
        count: vec![0; replicas * n],
        hist: vec![[0.0; 3]; replicas * n * max_nbr],
        wall_hist: vec![[0.0; 3]; replicas * n * n_walls],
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
                l.hist[g * max_nbr + k] = *sv;
            }
        }
        for h in &st.walls {
            if h.grain as usize >= n || h.wall as usize >= n_walls {
                bail!("restored wall contact ({}, {}) is outside the scene", h.grain, h.wall);
            }
            l.wall_hist[(ri * n + h.grain as usize) * n_walls + h.wall as usize] = h.s_m;
        }
    }
    Ok(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_cells_cover_the_domain_and_coarsen_for_huge_domains() {
        let text = "[domain]\nlo_m = [-0.05, -0.05, 0.0]\nhi_m = [0.05, 0.05, 0.1]\n[run]\ndt_s = 1e-6\nsteps = 1\n\
                    [materials.g]\nk_n = 6e7\n[[particles.list]]\nmaterial = \"g\"\nx_m = [0.0, 0.0, 0.05]\nradius_m = 2e-3\nmass_kg = 2.7e-4\n";
        let small = ["domain.hi_m=[0.05, 0.05, 0.05]".to_string(), "domain.lo_m=[0.0, 0.0, 0.0]".to_string()];
        let s = crate::scenario::load_str(text, "t", std::path::Path::new("."), &small).unwrap();
        let g = plan_grid(&s);
        let cut = 2.0 * 2e-3 + s.skin_m;
        assert!((g.cell_m - cut).abs() < 1e-15, "12^3 cells need no coarsening");
        let s = crate::scenario::load_str(text, "t", std::path::Path::new("."), &[]).unwrap();
        let g = plan_grid(&s);
        assert!(g.cell_m > cut && g.cells() as f64 <= MIN_CELLS, "23^3 cells for one sphere are coarsened");
        for a in 0..3 {
            assert!(g.dims[a] as f64 * g.cell_m >= s.domain_hi_m[a] - s.domain_lo_m[a]);
        }
        let huge =
            crate::scenario::load_str(text, "t", std::path::Path::new("."), &["domain.hi_m=[50.0, 50.0, 50.0]".into()])
                .unwrap();
        let g = plan_grid(&huge);
        assert!(g.cells() as f64 <= MIN_CELLS);
        assert!(g.cell_m > cut);
    }
}
