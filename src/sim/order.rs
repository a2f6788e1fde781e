//! Grains laid out in GPU memory in space order (issue 9, item 3): a poured bed lists its grains
//! in insertion order, so a grain's neighbours sit anywhere in memory (the paper bed's median
//! index distance between touching grains is 776 of 2600: random). Sorting them by grid cell
//! along a Morton curve puts neighbours in the same cache lines and the same SIMD batches.
//! The order is fixed when a run is set up (from the positions it starts with) and not renewed
//! during it: grains that wander far from their neighbours lose it. The paper bed driven under
//! its lid keeps it (benches/order_decay.rs: touching grains a median 10 places apart at the
//! start, 12 after 0.4 s, 11 for a fresh sort; 792 as listed). `run.grain_order`: auto (cell order from CELL_ORDER_FROM
//! grains), cells, input. Everything the user sees stays in input order: the simulation
//! maps indices back on every read (states, dumps, diagnostics) and maps tracers and restored
//! histories in.

use crate::scenario::schema::GrainOrderKey;
use crate::scenario::Scene;
use crate::state::{PairHistory, State};

use super::neighbor::Grid;

/// `run.grain_order = "auto"` lays out beds of at least this many grains in cell order. Measured
/// on lavapipe (2 cores), beds listed in random order: 1.08x at 20k grains, 1.06x at 100k, 1.58x at
/// 400k in cell order; the 2600-grain paper beds 0.92-1.01x (their 1.5 MB of state is in cache).
pub const CELL_ORDER_FROM: usize = 10_000;

/// Whether `scene`'s grains go in cell order.
pub fn wants_cell_order(scene: &Scene) -> bool {
    match scene.grain_order {
        GrainOrderKey::Cells => true,
        GrainOrderKey::Input => false,
        GrainOrderKey::Auto => scene.particles.len() >= CELL_ORDER_FROM,
    }
}

/// Per replica, the input index of the grain at each layout position (members are not
/// reordered: they follow the grains as they are).
#[derive(Debug, Clone)]
pub struct Layout {
    order: Vec<Vec<u32>>,
    n_grains: usize,
}

/// Spreads the low 21 bits of `v` to every third bit.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// Morton key of the grid cell holding `x` (clamped into the grid as the GPU bins).
pub fn cell_key(grid: &Grid, x: [f64; 3]) -> u64 {
    let c = [0, 1, 2].map(|a| {
        let q = ((x[a] - grid.lo[a]) / grid.cell_m).floor();
        q.clamp(0.0, (grid.dims[a] - 1) as f64) as u64
    });
    spread(c[0]) | (spread(c[1]) << 1) | (spread(c[2]) << 2)
}

/// The grains of `scene` in cell order: layout position -> input index (ties keep input order).
pub fn cell_order(scene: &Scene, grid: &Grid) -> Vec<u32> {
    let keys: Vec<u64> = scene.particles.iter().map(|p| cell_key(grid, p.x_m)).collect();
    let mut order: Vec<u32> = (0..scene.particles.len() as u32).collect();
    order.sort_by_key(|&i| (keys[i as usize], i));
    order
}

impl Layout {
    /// The layout of every replica: cell order where its scene wants it, else as listed.
    pub fn new(scenes: &[Scene], grid: &Grid) -> Layout {
        let order = scenes
            .iter()
            .map(|s| if wants_cell_order(s) { cell_order(s, grid) } else { (0..s.particles.len() as u32).collect() })
            .collect();
        Layout { order, n_grains: scenes.first().map_or(0, |s| s.particles.len()) }
    }

    /// As [`Layout::new`], but a replica whose state records the order it was laid out in
    /// (State::order, one entry per grain) keeps that order: a continued run lays its grains
    /// out as the run that wrote the state did.
    pub fn keeping(scenes: &[Scene], grid: &Grid, states: &[&State]) -> Layout {
        let mut l = Layout::new(scenes, grid);
        for (r, st) in states.iter().enumerate() {
            if st.order.len() == l.n_grains && l.n_grains > 0 {
                l.order[r] = st.order.clone();
            }
        }
        l
    }

    /// Layout position -> input index of replica `r`'s grains, or empty when laid out as listed.
    pub fn recorded(&self, r: usize) -> Vec<u32> {
        if self.is_identity(r) {
            Vec::new()
        } else {
            self.order[r].clone()
        }
    }

    /// Input index of the sphere at layout position `l` of replica `r`.
    pub fn input_index(&self, r: usize, l: usize) -> usize {
        if l < self.n_grains {
            self.order[r][l] as usize
        } else {
            l
        }
    }

    /// Layout position of every input index of replica `r` (the inverse).
    fn positions(&self, r: usize) -> Vec<u32> {
        let mut inv = vec![0u32; self.order[r].len()];
        for (l, &i) in self.order[r].iter().enumerate() {
            inv[i as usize] = l as u32;
        }
        inv
    }

    /// Whether replica `r` is laid out as listed.
    pub fn is_identity(&self, r: usize) -> bool {
        self.order[r].iter().enumerate().all(|(l, &i)| l == i as usize)
    }

    /// Per-sphere values of replica `r` (grains then members), from layout to input order.
    pub fn to_input<T: Clone>(&self, r: usize, layout: &[T]) -> Vec<T> {
        let mut out = layout.to_vec();
        for (l, v) in layout.iter().enumerate().take(self.n_grains) {
            out[self.order[r][l] as usize] = v.clone();
        }
        out
    }

    /// Replica `r`'s scene and state as laid out: grains reordered, tracers and the restored
    /// histories' sphere indices mapped to layout positions (a pair whose two ends swap order
    /// keeps the canonical a < b with its displacement negated: s_ba = -s_ab).
    pub fn lay_out(&self, r: usize, scene: &Scene, state: Option<&State>) -> (Scene, Option<State>) {
        let mut s = scene.clone();
        if self.is_identity(r) {
            return (s, state.cloned());
        }
        let pos = self.positions(r);
        let n = self.n_grains;
        let map = |i: u32| if (i as usize) < n { pos[i as usize] } else { i };
        s.particles = self.order[r].iter().map(|&i| scene.particles[i as usize].clone()).collect();
        s.tracers = scene.tracers.iter().map(|&t| map(t)).collect();
        let st = state.map(|st| {
            let mut st = st.clone();
            if st.grains.len() == n {
                st.grains = self.order[r].iter().map(|&i| st.grains[i as usize].clone()).collect();
            }
            if st.forces.len() >= n {
                let mut f: Vec<[f32; 6]> = self.order[r].iter().map(|&i| st.forces[i as usize]).collect();
                f.extend_from_slice(&st.forces[n..]);
                st.forces = f;
            }
            for p in &mut st.pairs {
                *p = PairHistory::oriented(map(p.a), map(p.b), p.s_m);
            }
            for w in &mut st.walls {
                w.grain = map(w.grain);
            }
            st
        });
        (s, st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_keys_interleave_the_cell_coordinates() {
        let g = Grid { lo: [0.0; 3], dims: [8, 8, 8], cell_m: 1.0 };
        assert_eq!(cell_key(&g, [0.5, 0.5, 0.5]), 0);
        assert_eq!(cell_key(&g, [1.5, 0.5, 0.5]), 1);
        assert_eq!(cell_key(&g, [0.5, 1.5, 0.5]), 2);
        assert_eq!(cell_key(&g, [0.5, 0.5, 1.5]), 4);
        // x = 0b11 to bits 0 and 3, y = 0b10 to bit 4, z = 0b01 to bit 2
        assert_eq!(cell_key(&g, [3.5, 2.5, 1.5]), 0b11101);
        // outside the grid: clamped like the GPU's binning
        assert_eq!(cell_key(&g, [-5.0, 0.5, 99.0]), cell_key(&g, [0.5, 0.5, 7.5]));
        assert_eq!(spread((1 << 21) - 1), 0x1249_2492_4924_9249);
    }
}
