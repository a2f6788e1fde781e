//! Neighbour search (shaders/neighbor.wgsl): the cell grid and the sorted Verlet lists, rebuilt
//! on the GPU when a grain has moved beyond the trigger (3/4 of half the skin), with the contact
//! histories carried to the new lists. The contact pass bins the spheres; `neighbor.build_lists`
//! builds the lists, dispatched indirectly before the contact pass of every BUILD_PERIOD-th level
//! with the workgroups the binning wrote (none where no rebuild is due). This module also plans the grid and turns a
//! saved state's contacts into the first lists.

use anyhow::{bail, Result};

use super::wgsl;
use crate::gpu::abi::{slot::*, Immediates, MIN_TEXEL_SHIFT};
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
        (WALL_OBS, RW),
        (NBR_COUNT, RW),
        (S_HIST, RW),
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
        (T_POS_INT, R),
        (T_POS_FRAC, R),
        (T_XBUILD, R),
        (T_WALLS, R),
        (S_NBR, RW),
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

/// The lists' partners as a texture of r32uint texels (abi t_nbr / s_nbr), and their tangential
/// histories as three such stacks of layers, one per component (abi s_hist): slot
/// s = slot(g, k) at (s % 2^shift, (s >> shift) % rows, (s >> shift) / rows), layers only when one layer
/// of the adapter's largest texture is too small. The contact pass reads a partner with a texel
/// fetch (on lavapipe one gather, where a buffer load loops over the SIMD lanes:
/// benches/loads.rs), the list build writes through the read-write view. The histories are read
/// and written through a read-write view by the contact pass and the list build: on lavapipe a
/// texel load is one gather per component where a 12-byte record in a buffer is three loops over
/// the lanes (the contact pass 10-11% faster on the flat and lid beds).
pub struct ListTexture {
    tex: wgpu::Texture,
    /// log2 of the row length, rows per layer, layers
    pub shift: u32,
    pub rows: u32,
    layers: u32,
    slots: u64,
    /// values per slot, each in a stack of `layers` layers of its own (1 for the partners, 3 for
    /// the tangential histories)
    comps: u32,
    /// the views of abi::slot::T_NBR and S_NBR (one read-write view for the histories)
    pub views: Vec<wgpu::TextureView>,
}

/// Where entry k of sphere g's list lives, as common.wgsl slot_of puts it: slot-major
/// k * n_total + g, or sphere-major g * max_nbr + k.
pub fn slot(g: usize, k: usize, n_total: usize, max_nbr: usize, slot_major: bool) -> usize {
    if slot_major {
        k * n_total + g
    } else {
        g * max_nbr + k
    }
}

/// The environment variable that overrides the list order chosen for the adapter.
pub const LIST_ORDER_VAR: &str = "VIBRODEM_LIST_ORDER";

/// The list order (abi SLOT_MAJOR) for this adapter: `VIBRODEM_LIST_ORDER=slot` or `sphere` when
/// set, else slot-major on a GPU (its invocations' loads at one k coalesce) and sphere-major on a
/// CPU adapter (lavapipe runs each invocation in a SIMD lane that walks its own list, and keeps
/// a contiguous list in cache; docs/performance.md has both measured). The order changes where
/// the slots are, not what they hold or the order of any sum: the numbers are the same bits.
pub fn slot_major_for(gpu: &Gpu) -> Result<bool> {
    match std::env::var(LIST_ORDER_VAR) {
        Ok(v) if v == "slot" => Ok(true),
        Ok(v) if v == "sphere" => Ok(false),
        Ok(v) => bail!("environment variable {LIST_ORDER_VAR} = {v:?}: valid values are \"slot\" and \"sphere\""),
        Err(_) => Ok(crate::gpu::is_gpu(gpu.info.device_type)),
    }
}

/// (log2 of the row length, rows per layer, layers) for `slots` texels: the narrowest row of at
/// least 2^MIN_TEXEL_SHIFT whose rows fit `max_dim`, else rows of `max_dim` in layers. Rows are
/// at least 64 texels (256 B: the row alignment of a copy to a buffer).
pub fn list_layout(slots: u64, max_dim: u32, max_layers: u32) -> Result<(u32, u32, u32)> {
    let top = max_dim.max(1).ilog2();
    if top < 6 {
        bail!("textures of at most {max_dim} texels a side: the lists need rows of 64");
    }
    let slots = slots.max(1);
    if let Some(s) = (MIN_TEXEL_SHIFT.min(top).max(6)..=top).find(|&s| slots.div_ceil(1u64 << s) <= max_dim as u64) {
        return Ok((s, slots.div_ceil(1u64 << s) as u32, 1));
    }
    let layers = slots.div_ceil(1u64 << top).div_ceil(max_dim as u64);
    if layers > max_layers as u64 {
        bail!(
            "{slots} neighbour-list slots need {layers} layers of {max_dim} x {max_dim} texels, over this adapter's \
             {max_layers}: use fewer grains or replicas per run, or a smaller run.max_neighbors"
        );
    }
    Ok((top, max_dim, layers as u32))
}

impl ListTexture {
    /// `layout`: (shift, rows per layer, layers), from [`list_layout`] (the kernels' NBR_SHIFT and
    /// NBR_ROWS are the same).
    pub fn new(gpu: &Gpu, slots: u64, nbr: &[u32], layout: (u32, u32, u32)) -> Result<Self> {
        Self::stacked(gpu, "nbr", slots, 1, 2, nbr, layout)
    }

    /// `comps` values per slot (`data`: component after component, `slots` each), `views` views.
    pub fn stacked(
        gpu: &Gpu,
        label: &str,
        slots: u64,
        comps: u32,
        views: usize,
        data: &[u32],
        (shift, rows, layers): (u32, u32, u32),
    ) -> Result<Self> {
        let max_layers = gpu.limits.max_texture_array_layers;
        if layers * comps > max_layers {
            bail!(
                "{slots} neighbour-list slots need {layers} layers of {} x {rows} texels for each of {comps} values \
                 (the tangential history's components), over this adapter's {max_layers}: use fewer grains or \
                 replicas per run, or a smaller run.max_neighbors",
                1u32 << shift
            );
        }
        let usage =
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC;
        let tex = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: 1 << shift, height: rows, depth_or_array_layers: layers * comps },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Uint,
            usage,
            view_formats: &[],
        });
        let view = || {
            tex.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
        };
        let views = (0..views).map(|_| view()).collect();
        let t = ListTexture { tex, shift, rows, layers, slots, comps, views };
        t.write(gpu, data)?;
        Ok(t)
    }

    fn texels(&self) -> u64 {
        (1u64 << self.shift) * self.rows as u64 * self.layers as u64 * self.comps as u64
    }

    /// Texels of one component's stack.
    fn stack(&self) -> u64 {
        self.texels() / self.comps as u64
    }

    /// Bytes of GPU memory.
    pub fn bytes(&self) -> u64 {
        self.texels() * 4
    }

    fn extent(&self) -> wgpu::Extent3d {
        wgpu::Extent3d { width: 1 << self.shift, height: self.rows, depth_or_array_layers: self.layers * self.comps }
    }

    fn copy_view(&self) -> wgpu::TexelCopyTextureInfo<'_> {
        wgpu::TexelCopyTextureInfo {
            texture: &self.tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        }
    }

    /// Puts `data` (the values of at most `slots` slots, component after component) into the
    /// texture; the rest is zero.
    pub fn write(&self, gpu: &Gpu, data: &[u32]) -> Result<()> {
        let per = data.len() / self.comps as usize;
        if per as u64 > self.slots || per * self.comps as usize != data.len() {
            bail!("{} values for a texture of {} list slots x {}", data.len(), self.slots, self.comps);
        }
        let mut all = vec![0u32; self.texels() as usize];
        for (c, part) in data.chunks(per.max(1)).enumerate() {
            let at = c * self.stack() as usize;
            all[at..at + part.len()].copy_from_slice(part);
        }
        let layout = wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 << self.shift),
            rows_per_image: Some(self.rows),
        };
        gpu.queue.write_texture(self.copy_view(), bytemuck::cast_slice(&all), layout, self.extent());
        Ok(())
    }

    /// As [`ListTexture::write`], from the bytes [`ListTexture::read`] gave (a checkpoint).
    pub fn write_bytes(&self, gpu: &Gpu, bytes: &[u8]) -> Result<()> {
        if bytes.len() as u64 != self.slots * 4 * self.comps as u64 {
            bail!("{} bytes for {} list slots x {}", bytes.len(), self.slots, self.comps);
        }
        self.write(gpu, &bytemuck::pod_collect_to_vec(bytes))
    }

    /// The values of every slot (`slots` of them), component after component.
    pub fn read(&self, gpu: &Gpu) -> Result<Vec<u32>> {
        // rows of at least 2^MIN_TEXEL_SHIFT texels: bytes_per_row is a multiple of 256
        let staging = gpu.storage_zeroed("nbr readback", self.bytes());
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            self.copy_view(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 << self.shift),
                    rows_per_image: Some(self.rows),
                },
            },
            self.extent(),
        );
        gpu.queue.submit(Some(enc.finish()));
        let got = gpu.read(&[(&staging, 0, self.bytes())])?;
        let v: Vec<u32> = bytemuck::pod_collect_to_vec(&got[0]);
        Ok(v.chunks(self.stack() as usize).flat_map(|c| c[..self.slots as usize].iter().copied()).collect())
    }
}

/// Neighbour lists (sorted by partner) with their histories, and wall histories: a restored
/// state's contacts enter as the "old" lists, so the first build carries them over by partner
/// like any rebuild.
pub struct Lists {
    pub nbr: Vec<u32>,
    pub count: Vec<u32>,
    pub hist: Vec<[f32; 3]>,
    pub wall_hist: Vec<[f32; 3]>,
}

pub fn restored_lists(
    states: &[&State],
    replicas: usize,
    n: usize,
    max_nbr: usize,
    n_walls: usize,
    slot_major: bool,
) -> Result<Lists> {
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
                let s = slot(g, k, replicas * n, max_nbr, slot_major);
                l.nbr[s] = *j;
                l.hist[s] = *sv;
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
    fn list_slots_fill_rows_then_layers() {
        // the flat bed: 2600 spheres x 16 slots in rows of 256
        assert_eq!(list_layout(41_600, 16_384, 2048).unwrap(), (8, 163, 1));
        // 130M spheres x 16 slots: two layers of 32768 x 32768
        assert_eq!(list_layout(2_080_000_000, 32_768, 2048).unwrap(), (15, 32_768, 2));
        assert_eq!(list_layout(1, 16_384, 1).unwrap(), (8, 1, 1));
        assert!(list_layout(3 * 16_384 * 16_384, 16_384, 2).is_err());
        // rows of at least 64 texels (256 B, a copy's row alignment)
        assert_eq!(list_layout(100, 64, 1).unwrap(), (6, 2, 1));
        assert!(list_layout(100, 32, 8).is_err());
    }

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
