//! The per-sphere textures (abi::MIRRORS): positions, velocities, spins, forces, torques, the
//! positions at the last list build and the energy accounts live here only (the kernels that write them use the
//! read-write storage views, every other kernel the read-only ones; the host uploads, reads and
//! checkpoints them), the spheres' properties
//! are filled at set-up, and the walls' and pairs' tables are copies of their buffers, refreshed
//! whenever the host writes those (set-up, checkpoint restore).
//! Texel of sphere g: (g % 2^TEXEL_SHIFT, g >> TEXEL_SHIFT), TEXEL_SHIFT chosen per run
//! ([`texel_shift`]).

use anyhow::{bail, Result};

use crate::gpu::abi::{self, MIN_TEXEL_SHIFT};
use crate::gpu::pipeline::texel_format;
use crate::gpu::Gpu;

pub struct Mirror {
    /// one texture per abi::MIRRORS entry, with its texel count
    textures: Vec<(wgpu::Texture, u32)>,
    /// a view per mirror texture slot, in slot order from abi::slot::T_POS_INT
    pub views: Vec<wgpu::TextureView>,
    /// texels per row
    row: u32,
}

const TEXEL_BYTES: u32 = 16;

/// The row length (log2) for `texels` entries: the narrowest of at least 2^MIN_TEXEL_SHIFT
/// whose rows fit `max_dim`.
pub fn texel_shift(texels: u64, max_dim: u32) -> Result<u32> {
    let top = max_dim.max(1).ilog2();
    (MIN_TEXEL_SHIFT.min(top)..=top).find(|&s| texels.div_ceil(1u64 << s) <= max_dim as u64).ok_or_else(|| {
        anyhow::anyhow!(
            "{texels} spheres do not fit the mirror textures of this adapter ({max_dim} x {max_dim} texels): \
             use fewer grains or replicas per run"
        )
    })
}

impl Mirror {
    /// `texels[k]`: texels of abi::MIRRORS[k] (its buffer's bytes / 16).
    pub fn new(gpu: &Gpu, texels: &[u64], shift: u32) -> Result<Self> {
        let row = 1u32 << shift;
        let mut textures = Vec::new();
        for (&(t, _, _), &n) in abi::MIRRORS.iter().zip(texels) {
            let b = abi::binding(t);
            let width = n.clamp(1, row as u64) as u32;
            let rows = n.div_ceil(row as u64).max(1);
            if rows > gpu.limits.max_texture_dimension_2d as u64 {
                bail!(
                    "`{}` needs {rows} rows of {row} texels, over this adapter's max_texture_dimension_2d of {}: \
                     use fewer grains or replicas per run",
                    b.name,
                    gpu.limits.max_texture_dimension_2d
                );
            }
            let usage =
                wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC;
            let tex = gpu.texture_2d(b.name, [width, rows as u32], texel_format(b), usage);
            textures.push((tex, n as u32));
        }
        let views = abi::BINDINGS
            .iter()
            .filter_map(|b| b.mirror())
            .map(|k| textures[k].0.create_view(&Default::default()))
            .collect();
        Ok(Mirror { textures, views, row })
    }

    /// Each texture's name and bytes.
    pub fn sizes(&self) -> Vec<(&'static str, u64)> {
        self.textures
            .iter()
            .zip(abi::MIRRORS)
            .map(|((t, _), &(slot, _, _))| {
                (abi::binding(slot).name, t.width() as u64 * t.height() as u64 * TEXEL_BYTES as u64)
            })
            .collect()
    }

    /// Copies the buffers into their textures (after the host wrote the buffers); the
    /// textures without a buffer keep what [`Mirror::upload`] put there.
    pub fn refresh(&self, gpu: &Gpu, buffers: &[wgpu::Buffer]) {
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("mirror") });
        for (k, &(_, _, buf)) in abi::MIRRORS.iter().enumerate() {
            if let Some(buf) = buf {
                self.copy_rows(&mut enc, &buffers[buf as usize], k);
            }
        }
        gpu.queue.submit(Some(enc.finish()));
    }

    /// Fills the texture of MIRRORS entry `texture` (a slot) from host bytes: the constant
    /// tables held as textures only.
    pub fn upload(&self, gpu: &Gpu, texture: u32, bytes: &[u8]) -> Result<()> {
        let k = abi::binding(texture).mirror().expect("a mirror slot");
        let n = self.textures[k].1 as usize;
        if bytes.len() != n * TEXEL_BYTES as usize {
            bail!("{} bytes for the {n} texels of `{}`", bytes.len(), abi::binding(texture).name);
        }
        let staging = gpu.storage("mirror upload", bytes);
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("mirror") });
        self.copy_rows(&mut enc, &staging, k);
        gpu.queue.submit(Some(enc.finish()));
        Ok(())
    }

    /// Records the copy of a buffer holding MIRRORS entry k's texels into its texture.
    fn copy_rows(&self, enc: &mut wgpu::CommandEncoder, buffer: &wgpu::Buffer, k: usize) {
        let row = self.row;
        let (tex, n) = (&self.textures[k].0, self.textures[k].1);
        let (full, rest) = (n / row, n % row);
        // whole rows, then the partial last row
        for (row0, rows, width) in [(0, full, row), (full, u32::from(rest > 0), rest)] {
            if rows == 0 || width == 0 {
                continue;
            }
            enc.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: row0 as u64 * row as u64 * TEXEL_BYTES as u64,
                        bytes_per_row: Some(row * TEXEL_BYTES),
                        rows_per_image: Some(rows),
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: tex,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: row0, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d { width, height: rows, depth_or_array_layers: 1 },
            );
        }
    }
}

/// A mirror texture's name, its texels' bytes and its buffer's bytes.
pub type MirrorContents = (&'static str, Vec<u8>, Vec<u8>);

impl Mirror {
    /// Each mirror texture that has a buffer: its texels as bytes, next to its buffer's (for the test that
    /// every writer keeps them equal). (texture name, texture bytes, buffer bytes)
    pub fn compare(&self, gpu: &Gpu, buffers: &[wgpu::Buffer]) -> Result<Vec<MirrorContents>> {
        let mut out = Vec::new();
        for (k, &(t, _, buf)) in abi::MIRRORS.iter().enumerate() {
            let Some(buf) = buf else { continue }; // texture only: nothing to compare with
            let texels = self.texels(gpu, k)?;
            let got = gpu.read(&[(&buffers[buf as usize], 0, texels.len() as u64)])?;
            out.push((abi::binding(t).name, texels, got[0].clone()));
        }
        Ok(out)
    }

    /// The texels of the mirror texture in slot `texture`, as bytes.
    pub fn read(&self, gpu: &Gpu, texture: u32) -> Result<Vec<u8>> {
        self.texels(gpu, abi::binding(texture).mirror().expect("a mirror slot"))
    }

    /// MIRRORS entry k's texels (its texture read back row by row), as bytes.
    fn texels(&self, gpu: &Gpu, k: usize) -> Result<Vec<u8>> {
        let (tex, n) = (&self.textures[k].0, self.textures[k].1);
        let (w, h) = (tex.width(), tex.height());
        let row = (w * TEXEL_BYTES).next_multiple_of(256);
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mirror readback"),
            size: row as u64 * h as u64,
            usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
            },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        );
        gpu.queue.submit(Some(enc.finish()));
        let bytes = n as usize * TEXEL_BYTES as usize;
        let got = gpu.read(&[(&staging, 0, staging.size())])?;
        let mut texels = Vec::with_capacity(bytes);
        for y in 0..h as usize {
            let start = y * row as usize;
            texels.extend_from_slice(&got[0][start..start + (w * TEXEL_BYTES) as usize]);
        }
        texels.truncate(bytes);
        Ok(texels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_as_short_as_the_texture_height_allows() {
        assert_eq!(texel_shift(4365, 8192).unwrap(), MIN_TEXEL_SHIFT);
        // 5M spheres in rows of 1024 need 4883 rows
        assert_eq!(texel_shift(5_000_000, 8192).unwrap(), 10);
        assert_eq!(texel_shift(130_000_000, 32768).unwrap(), 12);
        assert!(texel_shift(8193 * 8192, 8192).is_err());
    }
}
