//! Offscreen pictures of a bed (`vibrodem snapshot`, and `run`/`sweep --snapshot-every`): wgpu
//! with no window or surface, the same code on lavapipe and on a GPU.
//!
//! Spheres are impostors (shaders/render_spheres.wgsl): one instanced quad each, the fragment
//! shader computes the sphere's surface and writes its depth into a Depth32Float attachment, so
//! overlapping and intersecting spheres hide each other correctly. The container's outline is a
//! second pipeline of screen-space line quads (shaders/render_lines.wgsl). The camera is
//! orthographic:
//! - `side`: looking along +y (x to the right, z up);
//! - `top`: looking down -z (x to the right, y up);
//! - `cutaway`: the side view of the grains with y >= 0 only (the half behind the vertical plane
//!   through the axis, so the inside of a dense bed shows); bodies are drawn whole (the vane
//!   inside the bed, the lid edge-on) and the container's section by that plane is drawn.
//!
//! Shading is Lambert with the light at the camera plus ambient: a sphere's projected centre
//! has exactly its colour, its rim darkens to the ambient fraction. The image (Rgba8Unorm, read
//! back through a buffer with rows padded to 256 bytes) gets a legend strip on the right, drawn
//! on the host (legend.rs), and is written as PNG with `image`.

pub mod container;
pub mod legend;
pub mod scene;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use anyhow::{anyhow, Context, Result};
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use crate::error::bad_input;
use crate::gpu::Gpu;
use crate::scenario::{Scene, WallKind};
use crate::sim::Simulation;
pub use legend::Legend;
pub use scene::{Ball, Frame, Owner};

const SPHERES_WGSL: &str = include_str!("../../shaders/render_spheres.wgsl");
const LINES_WGSL: &str = include_str!("../../shaders/render_lines.wgsl");

/// Fraction of a sphere's colour at its rim (the rest is Lambert with the light at the camera).
pub const AMBIENT: f32 = 0.3;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum View {
    /// Looking along +y: x to the right, z up
    #[default]
    Side,
    /// Looking down -z: x to the right, y up
    Top,
    /// The side view of the grains with y >= 0 (behind the plane through the axis), bodies whole
    Cutaway,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ColorBy {
    /// One colour per grain material, bodies in their own
    #[default]
    Type,
    /// |v| (m/s)
    Speed,
    /// z (m)
    Height,
    /// |omega| (rad/s)
    Spin,
}

impl FromStr for View {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<View> {
        match s {
            "side" => Ok(View::Side),
            "top" => Ok(View::Top),
            "cutaway" => Ok(View::Cutaway),
            _ => Err(bad_input(anyhow!("unknown view {s:?}: the views are side, top, cutaway"))),
        }
    }
}

impl FromStr for ColorBy {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<ColorBy> {
        match s {
            "type" => Ok(ColorBy::Type),
            "speed" => Ok(ColorBy::Speed),
            "height" => Ok(ColorBy::Height),
            "spin" => Ok(ColorBy::Spin),
            _ => Err(bad_input(anyhow!("unknown colour key {s:?}: the keys are type, speed, height, spin"))),
        }
    }
}

/// An image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    pub width: u32,
    pub height: u32,
}

impl Default for Size {
    fn default() -> Size {
        Size { width: 1600, height: 1200 }
    }
}

impl FromStr for Size {
    type Err = anyhow::Error;
    /// `WxH`, both at least 1 (the adapter's limit is checked when rendering).
    fn from_str(s: &str) -> Result<Size> {
        let bad = || bad_input(anyhow!("size {s:?}: expected WxH in pixels, e.g. 1600x1200"));
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let (width, height): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
        if width == 0 || height == 0 {
            return Err(bad_input(anyhow!("size {s:?}: width and height must be at least 1 px")));
        }
        Ok(Size { width, height })
    }
}

/// `LO..HI` for the colour scale (the key's SI unit).
pub fn parse_range(s: &str) -> Result<(f64, f64)> {
    let bad = || bad_input(anyhow!("colour range {s:?}: expected LO..HI with LO < HI (SI units), e.g. 0..0.5"));
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (lo, hi): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad());
    }
    Ok((lo, hi))
}

// clap's value parsers want std errors; their messages land after "invalid value ... for --x"
fn size_arg(s: &str) -> std::result::Result<Size, String> {
    s.parse().map_err(|e: anyhow::Error| e.to_string())
}
fn range_arg(s: &str) -> std::result::Result<(f64, f64), String> {
    parse_range(s).map_err(|e| e.to_string())
}

/// What to draw and how.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    pub view: View,
    pub color: ColorBy,
    pub size: Size,
    /// The colour scale's ends (SI); default: the drawn grains' min and max.
    pub range: Option<(f64, f64)>,
}

/// `vibrodem snapshot`'s options.
#[derive(clap::Args, Debug, Clone)]
pub struct SnapshotArgs {
    /// Camera (orthographic)
    #[arg(long, value_enum, default_value = "side")]
    pub view: View,
    /// Colour key; the legend gives its scale in SI units
    #[arg(long, value_enum, default_value = "type")]
    pub color: ColorBy,
    /// Image size WxH in pixels
    #[arg(long, default_value = "1600x1200", value_parser = size_arg)]
    pub size: Size,
    /// Colour scale LO..HI in the key's SI unit (default: the drawn grains' range)
    #[arg(long, value_parser = range_arg, allow_hyphen_values = true)]
    pub range: Option<(f64, f64)>,
}

impl SnapshotArgs {
    pub fn options(&self) -> Options {
        Options { view: self.view, color: self.color, size: self.size, range: self.range }
    }
}

/// `run` and `sweep`'s frame options (flattened into their command lines).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FrameArgs {
    /// Render a PNG every N steps (from step 0) into OUT/frames/00001.png, ... (a sweep: one
    /// folder per point, OUT/frames/pNNNN/)
    #[arg(long, value_name = "N")]
    pub snapshot_every: Option<u64>,
    /// The frames' camera (see `vibrodem snapshot --help`)
    #[arg(long, value_enum, default_value = "side")]
    pub snapshot_view: View,
    /// The frames' colour key
    #[arg(long, value_enum, default_value = "type")]
    pub snapshot_color: ColorBy,
    /// The frames' size WxH in pixels
    #[arg(long, default_value = "1600x1200", value_parser = size_arg)]
    pub snapshot_size: Size,
    /// Fixed colour scale LO..HI (SI), so that the frames of a movie share it
    #[arg(long, value_parser = range_arg, allow_hyphen_values = true)]
    pub snapshot_range: Option<(f64, f64)>,
}

/// Frames every `every` steps, drawn with `options`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSpec {
    pub every: u64,
    pub options: Options,
}

impl FrameArgs {
    /// None without --snapshot-every.
    pub fn spec(&self) -> Result<Option<FrameSpec>> {
        match self.snapshot_every {
            None => Ok(None),
            Some(0) => Err(bad_input(anyhow!("--snapshot-every 0: must be at least 1 step"))),
            Some(every) => Ok(Some(FrameSpec {
                every,
                options: Options {
                    view: self.snapshot_view,
                    color: self.snapshot_color,
                    size: self.snapshot_size,
                    range: self.snapshot_range,
                },
            })),
        }
    }
}

/// An orthographic camera: world point -> pixel (x right, y down; pixel (i, j) covers
/// [i, i+1) x [j, j+1)) and depth.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub right: [f64; 3],
    pub up: [f64; 3],
    /// The viewing direction (into the scene).
    pub fwd: [f64; 3],
    pub px_per_m: f64,
    /// View coordinates (m) of the drawing area's centre.
    pub center: [f64; 2],
    /// The drawing area's width (px): the image left of the legend.
    pub area_width: u32,
    pub width: u32,
    pub height: u32,
    /// Depth range along `fwd` (m).
    pub near: f64,
    pub far: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Camera {
    /// (right, up, fwd) of a view.
    pub fn axes(view: View) -> ([f64; 3], [f64; 3], [f64; 3]) {
        match view {
            View::Side | View::Cutaway => ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            View::Top => ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]),
        }
    }

    /// Frames the points (centre, radius) in the `area_width` x `height` area with a 4% margin,
    /// the same scale along both axes.
    pub fn fit(view: View, pts: &[([f64; 3], f64)], width: u32, height: u32, area_width: u32) -> Camera {
        let (right, up, fwd) = Camera::axes(view);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (p, r) in pts {
            let v = [dot(*p, right), dot(*p, up), dot(*p, fwd)];
            for k in 0..3 {
                lo[k] = lo[k].min(v[k] - r);
                hi[k] = hi[k].max(v[k] + r);
            }
        }
        if !lo[0].is_finite() {
            (lo, hi) = ([-0.05; 3], [0.05; 3]);
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
        let (bw, bh) = ((hi[0] - lo[0]).max(1e-3 * span) * 1.08, (hi[1] - lo[1]).max(1e-3 * span) * 1.08);
        let px_per_m = (area_width as f64 / bw).min(height as f64 / bh);
        let pad = 0.01 * (hi[2] - lo[2]) + 1e-6;
        Camera {
            right,
            up,
            fwd,
            px_per_m,
            center: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
            area_width,
            width,
            height,
            near: lo[2] - pad,
            far: hi[2] + pad,
        }
    }

    /// The pixel position of a world point.
    pub fn project(&self, p: [f64; 3]) -> [f64; 2] {
        let sx = dot(p, self.right) - self.center[0];
        let sy = dot(p, self.up) - self.center[1];
        [0.5 * self.area_width as f64 + sx * self.px_per_m, 0.5 * self.height as f64 - sy * self.px_per_m]
    }

    fn uniform(&self, line_half_px: f32) -> [f32; 24] {
        let v4 = |a: [f64; 3]| [a[0] as f32, a[1] as f32, a[2] as f32, 0.0];
        let mut u = [0f32; 24];
        u[0..4].copy_from_slice(&v4(self.right));
        u[4..8].copy_from_slice(&v4(self.up));
        u[8..12].copy_from_slice(&v4(self.fwd));
        u[12..16].copy_from_slice(&[
            self.px_per_m as f32,
            self.center[0] as f32,
            self.center[1] as f32,
            self.area_width as f32,
        ]);
        u[16..20].copy_from_slice(&[self.width as f32, self.height as f32, self.near as f32, self.far as f32]);
        u[20..24].copy_from_slice(&[line_half_px, AMBIENT, 0.0, 0.0]);
        u
    }
}

/// One sphere for the GPU: centre (m) and radius (m), colour (0..1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct SphereGpu {
    pub center_r: [f32; 4],
    pub color: [f32; 4],
}

/// One line segment for the GPU: ends (m), colour (0..1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct LineGpu {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub color: [f32; 4],
}

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The two pipelines and the camera's bind group layout, built once per device.
pub struct Renderer {
    bgl: wgpu::BindGroupLayout,
    spheres: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
}

impl Renderer {
    pub fn new(gpu: &Gpu) -> Result<Renderer> {
        let dev = &gpu.device;
        let bgl = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render.camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let module = |label: &str, src: &str| {
            dev.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
        };
        let (ms, ml) = (module("render_spheres.wgsl", SPHERES_WGSL), module("render_lines.wgsl", LINES_WGSL));
        let pipeline = |label: &str,
                        m: &wgpu::ShaderModule,
                        vs: &str,
                        fs: &str,
                        stride: u64,
                        attrs: &[wgpu::VertexAttribute],
                        compare: wgpu::CompareFunction| {
            dev.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: m,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: stride,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes: attrs,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleStrip,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: m,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let spheres = pipeline(
            "render.spheres",
            &ms,
            "vs_sphere",
            "fs_sphere",
            std::mem::size_of::<SphereGpu>() as u64,
            &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
            wgpu::CompareFunction::Less,
        );
        // lines lie on the walls, behind the grains that touch them: equal depth passes
        let lines = pipeline(
            "render.lines",
            &ml,
            "vs_line",
            "fs_line",
            std::mem::size_of::<LineGpu>() as u64,
            &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4],
            wgpu::CompareFunction::LessEqual,
        );
        gpu.check("building the render pipelines")?;
        Ok(Renderer { bgl, spheres, lines })
    }

    /// Refuses a size the adapter cannot render (bad input: the limit is named).
    pub fn check_size(gpu: &Gpu, size: Size) -> Result<()> {
        let max = gpu.limits.max_texture_dimension_2d;
        let bytes = size.width.next_multiple_of(64) as u64 * 4 * size.height as u64;
        if size.width == 0 || size.height == 0 || size.width > max || size.height > max {
            return Err(bad_input(anyhow!(
                "size {}x{}: width and height must be 1..={max} px (the adapter's max_texture_dimension_2d)",
                size.width,
                size.height
            )));
        }
        if bytes > gpu.limits.max_buffer_size {
            return Err(bad_input(anyhow!(
                "size {}x{}: the image ({bytes} B) exceeds the adapter's max_buffer_size {} B",
                size.width,
                size.height,
                gpu.limits.max_buffer_size
            )));
        }
        Ok(())
    }

    /// Draws spheres, then lines, onto a white background; returns the RGB pixels (rows top
    /// to bottom).
    pub fn draw(&self, gpu: &Gpu, spheres: &[SphereGpu], lines: &[LineGpu], cam: &Camera) -> Result<Vec<u8>> {
        let (w, h) = (cam.width, cam.height);
        Renderer::check_size(gpu, Size { width: w, height: h })?;
        let dev = &gpu.device;
        let extent = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 };
        let tex = |label: &str, format, usage| gpu.texture_2d(label, [w, h], format, usage);
        let color =
            tex("render.color", COLOR_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let depth = tex("render.depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let line_half_px = (h as f32 / 900.0).max(0.75);
        let ubuf = gpu.uniform("render.camera", bytemuck::cast_slice(&cam.uniform(line_half_px)));
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render.camera"),
            layout: &self.bgl,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() }],
        });
        let vbuf = |label: &str, bytes: &[u8]| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::VERTEX,
            })
        };
        let sbuf = (!spheres.is_empty()).then(|| vbuf("render.spheres", bytemuck::cast_slice(spheres)));
        let lbuf = (!lines.is_empty()).then(|| vbuf("render.lines", bytemuck::cast_slice(lines)));
        // rows of the readback buffer are padded to COPY_BYTES_PER_ROW_ALIGNMENT (256 B)
        let row = (w * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render.readback"),
            size: row as u64 * h as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let cview = color.create_view(&Default::default());
        let dview = depth.create_view(&Default::default());
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render") });
        {
            let bg = legend::BACKGROUND.map(|c| c as f64 / 255.0);
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("render"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &cview,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: bg[0], g: bg[1], b: bg[2], a: 1.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &dview,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &bind, &[]);
            if let Some(b) = &sbuf {
                pass.set_pipeline(&self.spheres);
                pass.set_vertex_buffer(0, b.slice(..));
                pass.draw(0..4, 0..spheres.len() as u32);
            }
            if let Some(b) = &lbuf {
                pass.set_pipeline(&self.lines);
                pass.set_vertex_buffer(0, b.slice(..));
                pass.draw(0..4, 0..lines.len() as u32);
            }
        }
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
            },
            extent,
        );
        gpu.queue.submit(Some(enc.finish()));
        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        dev.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| anyhow!("GPU poll failed: {e}"))?;
        rx.recv().map_err(|_| anyhow!("readback callback dropped"))?.map_err(|e| anyhow!("buffer map failed: {e}"))?;
        let mut rgb = Vec::with_capacity(3 * w as usize * h as usize);
        {
            let view = slice.get_mapped_range().map_err(|e| anyhow!("mapped range: {e:?}"))?;
            for y in 0..h as usize {
                let r = &view[y * row as usize..y * row as usize + 4 * w as usize];
                for px in r.chunks_exact(4) {
                    rgb.extend_from_slice(&px[..3]);
                }
            }
        }
        readback.unmap();
        gpu.check("rendering")?;
        Ok(rgb)
    }
}

/// A rendered picture: RGB pixels, the camera that drew it and the legend's layout.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    pub camera: Camera,
    pub legend: Legend,
}

impl Image {
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let o = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[o], self.rgb[o + 1], self.rgb[o + 2]]
    }

    /// The pixel under a world point.
    pub fn pixel_at(&self, p: [f64; 3]) -> [u8; 3] {
        let q = self.camera.project(p);
        self.pixel(q[0].floor() as u32, q[1].floor() as u32)
    }

    /// PNG, compressed for size (~0.5 MB and ~0.15 s for the paper bed at 1600x1200 on 2 cores).
    pub fn png(&self) -> Result<Vec<u8>> {
        self.encode(image::codecs::png::CompressionType::Default)
    }

    /// PNG, compressed for speed (~1.4x the size in ~10 ms): a movie's frames.
    pub fn png_fast(&self) -> Result<Vec<u8>> {
        self.encode(image::codecs::png::CompressionType::Fast)
    }

    fn encode(&self, c: image::codecs::png::CompressionType) -> Result<Vec<u8>> {
        use image::ImageEncoder;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new_with_quality(&mut out, c, image::codecs::png::FilterType::Adaptive)
            .write_image(&self.rgb, self.width, self.height, image::ExtendedColorType::Rgb8)
            .context("PNG encoding")?;
        Ok(out)
    }
}

fn norm(v: [f64; 3]) -> f64 {
    dot(v, v).sqrt()
}

/// Title lines and unit of a colour key.
fn key_text(c: ColorBy) -> (Vec<String>, &'static str) {
    match c {
        ColorBy::Type => (vec!["type".into()], ""),
        ColorBy::Speed => (vec!["speed |v|".into(), "(m/s)".into()], "m/s"),
        ColorBy::Height => (vec!["height z".into(), "(m)".into()], "m"),
        ColorBy::Spin => (vec!["spin |\u{3c9}|".into(), "(rad/s)".into()], "rad/s"),
    }
}

fn value(c: ColorBy, b: &Ball) -> f64 {
    match c {
        ColorBy::Type => 0.0,
        ColorBy::Speed => norm(b.v_m_s),
        ColorBy::Height => b.x_m[2],
        ColorBy::Spin => norm(b.w_rad_s),
    }
}

/// Renders a frame: the spheres the view keeps, coloured by `opt.color`, the container's
/// outline, the legend and the caption.
pub fn render(gpu: &Gpu, r: &Renderer, frame: &Frame, opt: &Options) -> Result<Image> {
    Renderer::check_size(gpu, opt.size)?;
    let (w, h) = (opt.size.width, opt.size.height);
    let keep = |b: &&Ball| opt.view != View::Cutaway || matches!(b.owner, Owner::Body(_)) || b.x_m[1] >= 0.0;
    let balls: Vec<&Ball> = frame.balls.iter().filter(keep).collect();

    // colours: the grain materials present in index order, bodies their own; a key through viridis
    let mut present: Vec<usize> = balls
        .iter()
        .filter_map(|b| match b.owner {
            Owner::Grain(m) => Some(m),
            _ => None,
        })
        .collect();
    present.sort_unstable();
    present.dedup();
    let grains = || balls.iter().filter(|b| matches!(b.owner, Owner::Grain(_)));
    let (lo, hi) = opt.range.unwrap_or_else(|| {
        let (a, b) = grains()
            .map(|b| value(opt.color, b))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), v| (a.min(v), c.max(v)));
        if !a.is_finite() {
            (0.0, 1.0)
        } else if b - a <= 1e-9 * a.abs().max(b.abs()) || b - a < 1e-300 {
            (a, a + a.abs().max(1e-9) * 0.1)
        } else {
            (a, b)
        }
    });
    let color_of = |b: &Ball| -> [u8; 3] {
        match (b.owner, opt.color) {
            (Owner::Body(k), _) => legend::body_color(k),
            (Owner::Grain(m), ColorBy::Type) => legend::grain_color(present.iter().position(|&x| x == m).unwrap_or(0)),
            (Owner::Grain(_), c) => legend::colormap((value(c, b) - lo) / (hi - lo)),
        }
    };
    let to_f = |c: [u8; 3]| [c[0] as f32 / 255.0, c[1] as f32 / 255.0, c[2] as f32 / 255.0, 1.0];
    let spheres: Vec<SphereGpu> = balls
        .iter()
        .map(|b| SphereGpu {
            center_r: [b.x_m[0] as f32, b.x_m[1] as f32, b.x_m[2] as f32, b.radius_m as f32],
            color: to_f(color_of(b)),
        })
        .collect();

    // the container: the cylinder's drawn wall ends a tenth of its radius above the top sphere
    let top = balls.iter().map(|b| b.x_m[2] + b.radius_m).fold(f64::NEG_INFINITY, f64::max);
    let z_top = frame
        .walls
        .iter()
        .find_map(|wl| match wl.kind {
            WallKind::Cylinder { radius_m } => Some((wl, radius_m)),
            _ => None,
        })
        .map(|(c, rad)| {
            let a = c.normal;
            let l = norm(a).max(1e-300);
            let h = balls
                .iter()
                .map(|b| dot([0, 1, 2].map(|k| b.x_m[k] - c.point_m[k]), a) / l + b.radius_m)
                .fold(f64::NEG_INFINITY, f64::max);
            if h.is_finite() {
                h + 0.1 * rad
            } else {
                rad
            }
        })
        .unwrap_or(0.0);
    let (blo, mut bhi) = frame.domain.unwrap_or(([-0.05; 3], [0.05; 3]));
    if top.is_finite() {
        let span = (bhi[0] - blo[0]).max(bhi[1] - blo[1]);
        bhi[2] = bhi[2].min(top + 0.1 * span).max(blo[2]);
    }
    let segs = container::outline(&frame.walls, opt.view, z_top, blo, bhi);
    let lc = to_f(legend::LINE);
    let v4 = |p: [f64; 3]| [p[0] as f32, p[1] as f32, p[2] as f32, 0.0];
    let lines: Vec<LineGpu> = segs.iter().map(|(a, b)| LineGpu { a: v4(*a), b: v4(*b), color: lc }).collect();

    // the legend takes the right fifth
    let area_w = (w - w / 5).max(1);
    // the cutaway is framed as the side view (all spheres), so that the two line up
    let pts: Vec<([f64; 3], f64)> = frame
        .balls
        .iter()
        .map(|b| (b.x_m, b.radius_m))
        .chain(segs.iter().flat_map(|(a, b)| [(*a, 0.0), (*b, 0.0)]))
        .collect();
    let cam = Camera::fit(opt.view, &pts, w, h, area_w);
    let mut rgb = r.draw(gpu, &spheres, &lines, &cam)?;

    let (title, unit) = key_text(opt.color);
    let mut entries: Vec<(String, [u8; 3])> = Vec::new();
    if opt.color == ColorBy::Type {
        for (k, &m) in present.iter().enumerate() {
            entries.push((
                frame.materials.get(m).cloned().unwrap_or_else(|| format!("type {}", m + 1)),
                legend::grain_color(k),
            ));
        }
    }
    let mut bodies: Vec<usize> = balls
        .iter()
        .filter_map(|b| match b.owner {
            Owner::Body(k) => Some(k),
            _ => None,
        })
        .collect();
    bodies.dedup();
    for k in bodies {
        let name = frame.bodies.get(k).cloned().unwrap_or_else(|| format!("body {k}"));
        entries.push((format!("{name} (body)"), legend::body_color(k)));
    }
    let bar = (opt.color != ColorBy::Type).then_some((lo, hi, unit));
    let lg = legend::layout(area_w, w, h, title, bar, &entries);
    legend::draw(&mut rgb, w, h, &lg, frame.caption.as_deref());
    Ok(Image { width: w, height: h, rgb, camera: cam, legend: lg })
}

/// Times of one snapshot (s).
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    pub render_s: f64,
    pub encode_s: f64,
}

/// Renders `frame` and writes the PNG to `out` atomically (parent folders created).
pub fn snapshot_to_file(gpu: &Gpu, frame: &Frame, opt: &Options, out: &Path) -> Result<Timing> {
    Renderer::check_size(gpu, opt.size)?;
    let t0 = std::time::Instant::now();
    let r = Renderer::new(gpu)?;
    let img = render(gpu, &r, frame, opt)?;
    let t1 = std::time::Instant::now();
    let png = img.png()?;
    let t2 = std::time::Instant::now();
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create folder {}", d.display()))?;
    }
    crate::files::write_atomic(out, &png)?;
    Ok(Timing { render_s: (t1 - t0).as_secs_f64(), encode_s: (t2 - t1).as_secs_f64() })
}

/// Frames of a running job, staged: each PNG is written under a temporary name and renamed
/// by `commit` (when the run, or the sweep's batch, has succeeded); dropped uncommitted, the
/// temporary files are removed, so a failed run leaves no frames.
pub struct Frames {
    renderer: Renderer,
    spec: FrameSpec,
    staged: Vec<(PathBuf, PathBuf)>,
    /// Frames written so far per folder.
    count: BTreeMap<PathBuf, u32>,
    /// Seconds spent reading states, rendering and encoding.
    pub seconds: f64,
}

impl Frames {
    /// Checks the size against the adapter before anything runs.
    pub fn new(gpu: &Gpu, spec: &FrameSpec) -> Result<Frames> {
        Renderer::check_size(gpu, spec.options.size)?;
        Ok(Frames {
            renderer: Renderer::new(gpu)?,
            spec: spec.clone(),
            staged: Vec::new(),
            count: BTreeMap::new(),
            seconds: 0.0,
        })
    }

    /// Steps from `done` to the next frame (at least 1).
    pub fn steps_to_next(&self, done: u64) -> u64 {
        self.spec.every - done % self.spec.every
    }

    /// When `done` is a multiple of N: one frame per replica of `sim` into `dirs[replica]`.
    pub fn capture(
        &mut self,
        gpu: &Gpu,
        sim: &Simulation,
        scenes: &[Scene],
        dirs: &[PathBuf],
        done: u64,
    ) -> Result<()> {
        if !done.is_multiple_of(self.spec.every) {
            return Ok(());
        }
        let t0 = std::time::Instant::now();
        let states = sim.read_state()?;
        for ((scene, st), dir) in scenes.iter().zip(&states).zip(dirs) {
            let mut f = Frame::from_sim(scene, st);
            f.caption = Some(format!("t = {} s (step {})", legend::fmt_si(done as f64 * scene.dt_s), done));
            let png = render(gpu, &self.renderer, &f, &self.spec.options)?.png_fast()?;
            let n = self.count.entry(dir.clone()).or_insert(0);
            *n += 1;
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create folder {}", dir.display()))?;
            let fin = dir.join(format!("{:05}.png", *n));
            let tmp = crate::files::tmp_path(&fin);
            std::fs::write(&tmp, png).with_context(|| format!("cannot write {}", tmp.display()))?;
            self.staged.push((tmp, fin));
        }
        self.seconds += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Renames the staged frames into place; frames of an earlier, longer run in the same
    /// folders are removed (they would join the movie).
    pub fn commit(&mut self) -> Result<usize> {
        let n = self.staged.len();
        for (tmp, fin) in self.staged.drain(..) {
            std::fs::rename(&tmp, &fin)
                .with_context(|| format!("cannot rename {} to {}", tmp.display(), fin.display()))?;
        }
        for (dir, last) in &self.count {
            let mut k = last + 1;
            while std::fs::remove_file(dir.join(format!("{k:05}.png"))).is_ok() {
                k += 1;
            }
        }
        self.count.clear();
        Ok(n)
    }
}

impl Drop for Frames {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
        for dir in self.count.keys() {
            let _ = std::fs::remove_dir(dir); // only if empty
        }
    }
}

/// Steps until the next frame is due (u64::MAX without frames), to cut a job's chunks there.
pub fn until_next(frames: Option<&Frames>, done: u64) -> u64 {
    frames.map(|f| f.steps_to_next(done)).unwrap_or(u64::MAX)
}

/// `vibrodem snapshot`: checks, renders and writes; errors of bad input write nothing.
pub fn snapshot_command(gpu: &Gpu, frame: &Frame, opt: &Options, out: &Path) -> Result<Timing> {
    if frame.balls.is_empty() && frame.walls.is_empty() {
        return Err(bad_input(anyhow!("nothing to draw: the input has no spheres and no walls")));
    }
    snapshot_to_file(gpu, frame, opt, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_parse_and_bad_ones_are_bad_input_naming_the_valid_values() {
        assert_eq!("cutaway".parse::<View>().unwrap(), View::Cutaway);
        assert_eq!("spin".parse::<ColorBy>().unwrap(), ColorBy::Spin);
        assert_eq!("640x480".parse::<Size>().unwrap(), Size { width: 640, height: 480 });
        assert_eq!(parse_range("-0.01..0.05").unwrap(), (-0.01, 0.05));
        let code = |e: anyhow::Error| (crate::error::exit_code(&e), e.to_string());
        let (c, m) = code("front".parse::<View>().unwrap_err());
        assert!(c == crate::error::EXIT_USAGE && m.contains("side, top, cutaway"), "{m}");
        let (c, m) = code("temperature".parse::<ColorBy>().unwrap_err());
        assert!(c == crate::error::EXIT_USAGE && m.contains("type, speed, height, spin"), "{m}");
        for bad in ["0x10", "10x0", "10", "axb", "-1x5"] {
            assert_eq!(code(bad.parse::<Size>().unwrap_err()).0, crate::error::EXIT_USAGE, "{bad}");
        }
        for bad in ["1..1", "2..1", "1", "a..b", "0..inf"] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_camera_maps_the_framed_points_inside_the_drawing_area() {
        let pts = [([-0.045, 0.0, -0.019], 0.0), ([0.045, 0.01, 0.04], 0.002)];
        for view in [View::Side, View::Top, View::Cutaway] {
            let c = Camera::fit(view, &pts, 1600, 1200, 1280);
            for (p, _) in pts {
                let q = c.project(p);
                assert!(q[0] > 0.0 && q[0] < 1280.0 && q[1] > 0.0 && q[1] < 1200.0, "{view:?}: {q:?}");
            }
            let d = |p: [f64; 3]| (dot(p, c.fwd) - c.near) / (c.far - c.near);
            assert!(pts.iter().all(|(p, r)| d(*p) - r / (c.far - c.near) > 0.0 && d(*p) + r / (c.far - c.near) < 1.0));
        }
        // side: x right, z up; top: y up
        let s = Camera::fit(View::Side, &pts, 1600, 1200, 1280);
        assert!(s.project([0.01, 0.0, 0.0])[0] > s.project([0.0, 0.0, 0.0])[0]);
        assert!(s.project([0.0, 0.0, 0.01])[1] < s.project([0.0, 0.0, 0.0])[1]);
        let t = Camera::fit(View::Top, &pts, 1600, 1200, 1280);
        assert!(t.project([0.0, 0.01, 0.0])[1] < t.project([0.0, 0.0, 0.0])[1]);
    }
}
