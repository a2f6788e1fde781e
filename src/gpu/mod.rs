//! Adapter and device selection, typed buffer helpers and readback.
//!
//! The adapter is chosen deterministically: `VIBRODEM_ADAPTER` (or the `--adapter` flag, or
//! wgpu's `WGPU_ADAPTER_NAME`) picks the first adapter whose name contains that text; otherwise
//! the best kind (discrete > integrated > virtual > CPU), ties broken by name. `WGPU_BACKEND`
//! restricts the backends as usual.

pub mod abi;
pub mod pipeline;
pub mod prune;

use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Context, Result};
use wgpu::util::DeviceExt;

/// How to get a software adapter on a machine without a GPU.
pub const INSTALL_HINT: &str = "no usable GPU adapter (Vulkan/Metal/DX12) was found. On Debian/Ubuntu install the \
software Vulkan driver with `apt-get install -y --no-install-recommends mesa-vulkan-drivers libvulkan1` \
(Mesa lavapipe), or install your GPU vendor's Vulkan driver";

use abi::IMMEDIATE_BYTES;

pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// Timestamp queries at pass boundaries are available (vibrodem bench --profile).
    pub timestamps: bool,
    errors: Arc<Mutex<Vec<String>>>,
}

fn kind_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// What adapter `a` lacks to run the kernels, or None when it is usable.
pub fn unusable_because(a: &wgpu::Adapter) -> Option<String> {
    let f = a.features();
    if !a.get_downlevel_capabilities().flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        return Some("no compute shaders".into());
    }
    if !f.contains(wgpu::Features::IMMEDIATES) {
        return Some("lacks the feature IMMEDIATES (push constants)".into());
    }
    if a.limits().max_immediate_size < IMMEDIATE_BYTES {
        return Some(format!(
            "limit max_immediate_size is {} B, the kernels need {IMMEDIATE_BYTES}",
            a.limits().max_immediate_size
        ));
    }
    if !f.contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES) {
        return Some("lacks the feature TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES (read-write storage textures)".into());
    }
    for fmt in [wgpu::TextureFormat::Rgba32Float, wgpu::TextureFormat::Rgba32Sint] {
        if !a.get_texture_format_features(fmt).flags.contains(wgpu::TextureFormatFeatureFlags::STORAGE_READ_WRITE) {
            return Some(format!("format {fmt:?} cannot be a read-write storage texture"));
        }
    }
    None
}

/// Whether an adapter of this type is a GPU (not a CPU rasteriser such as lavapipe or WARP).
pub fn is_gpu(t: wgpu::DeviceType) -> bool {
    matches!(t, wgpu::DeviceType::DiscreteGpu | wgpu::DeviceType::IntegratedGpu | wgpu::DeviceType::VirtualGpu)
}

/// One line per adapter wgpu finds: name, backend, type, driver, and "usable" or what it lacks.
pub fn survey() -> Vec<(wgpu::AdapterInfo, Option<String>)> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
    let list = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    list.iter().map(|a| (a.get_info(), unusable_because(a))).collect()
}

/// An adapter's line for logs and lists.
pub fn describe_info(i: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?}, driver {} {})", i.name, i.backend, i.device_type, i.driver, i.driver_info)
}

impl Gpu {
    /// Opens a device. `name` (or the environment, see module docs) selects the adapter.
    pub fn new(name: Option<&str>) -> Result<Gpu> {
        pollster::block_on(Self::new_async(name))
    }

    async fn new_async(name: Option<&str>) -> Result<Gpu> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        // wgpu checks the arguments of every indirect dispatch with a compute dispatch of its
        // own (in release builds too): on lavapipe that is 40-50 us per indirect dispatch, a
        // dispatch's floor (benches/dispatch.rs, indirect against alternate). The kernels that
        // write our indirect arguments (contact.pair_forces: build_args, wall_args) bound them by
        // construction by the workgroups of their own direct dispatch, so the check has nothing
        // to catch. It stays on Windows: without it D3D12 reports @builtin(num_workgroups) as 0
        // in an indirect dispatch, which sphere_index needs. WGPU_VALIDATION_INDIRECT_CALL=1
        // turns it back on.
        desc.flags.set(wgpu::InstanceFlags::VALIDATION_INDIRECT_CALL, cfg!(windows));
        let instance = wgpu::Instance::new(desc.with_env());
        let mut adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
        // only adapters that can run our kernels; the GPUs left out are named if a CPU adapter
        // ends up chosen (a container without the GPU's Vulkan driver shows only lavapipe, or a
        // GPU that lacks a feature: either way the user should hear it)
        let rejected: Vec<String> = adapters
            .iter()
            .filter(|a| is_gpu(a.get_info().device_type))
            .filter_map(|a| {
                unusable_because(a).map(|why| format!("{} ({:?}): {why}", a.get_info().name, a.get_info().backend))
            })
            .collect();
        adapters.retain(|a| unusable_because(a).is_none());
        let usable_gpus: Vec<String> =
            adapters.iter().filter(|a| is_gpu(a.get_info().device_type)).map(|a| a.get_info().name).collect();
        let wanted = name
            .map(str::to_string)
            .or_else(|| std::env::var("VIBRODEM_ADAPTER").ok())
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok())
            .filter(|s| !s.is_empty());
        let adapter = if let Some(w) = &wanted {
            let wl = w.to_lowercase();
            let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
            adapters.into_iter().find(|a| a.get_info().name.to_lowercase().contains(&wl)).ok_or_else(|| {
                anyhow!(
                    "no adapter whose name contains {w:?}; usable adapters: {}. {INSTALL_HINT}",
                    if names.is_empty() { "none".to_string() } else { names.join(", ") }
                )
            })?
        } else {
            adapters.sort_by_key(|a| {
                let i = a.get_info();
                (kind_rank(i.device_type), i.name.clone(), i.backend as u32)
            });
            adapters.into_iter().next().ok_or_else(|| anyhow!("{INSTALL_HINT}"))?
        };
        let info = adapter.get_info();
        if !is_gpu(info.device_type) {
            if !usable_gpus.is_empty() {
                eprintln!(
                    "note: running on the CPU adapter {:?} (as asked), while these GPU adapters are usable: {} \
                     (vibrodem adapters lists them)",
                    info.name,
                    usable_gpus.join(", ")
                );
            } else if !rejected.is_empty() {
                eprintln!(
                    "note: running on the CPU adapter {:?}: the GPU adapters present cannot run the kernels: {}",
                    info.name,
                    rejected.join("; ")
                );
            }
        }
        let limits = adapter.limits();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("vibrodem"),
                required_features: wgpu::Features::IMMEDIATES
                    | wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES
                    | (adapter.features() & wgpu::Features::TIMESTAMP_QUERY),
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .with_context(|| format!("could not open a device on adapter {:?}", info.name))?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            sink.lock().unwrap().push(e.to_string());
        }));
        Ok(Gpu { device, queue, info, limits, timestamps, errors })
    }

    /// One line naming the adapter, for logs and summaries.
    pub fn describe(&self) -> String {
        describe_info(&self.info)
    }

    /// Turns any uncaptured wgpu error since the last call into an error.
    pub fn check(&self, what: &str) -> Result<()> {
        let mut e = self.errors.lock().unwrap();
        if e.is_empty() {
            return Ok(());
        }
        let msg = e.join("\n");
        e.clear();
        bail!("GPU error during {what}: {msg}")
    }

    pub fn storage(&self, label: &str, contents: &[u8]) -> wgpu::Buffer {
        // wgpu rejects bindings smaller than one element: pad empty buffers (256 B > any struct)
        let pad = [0u8; 256];
        let data = if contents.is_empty() { &pad[..] } else { contents };
        self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: data,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        })
    }

    /// The workgroup counts (x, y, z) of an indirect dispatch, zero at first, that kernels write.
    pub fn indirect_args(&self, label: &str) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::INDIRECT
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// A plain 2-D texture (one mip level, one sample).
    pub fn texture_2d(
        &self,
        label: &str,
        size: [u32; 2],
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> wgpu::Texture {
        self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    }

    pub fn uniform(&self, label: &str, contents: &[u8]) -> wgpu::Buffer {
        self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        })
    }

    /// Dispatch arguments that kernels write (STORAGE) and dispatches read (INDIRECT).
    pub fn indirect(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    pub fn storage_zeroed(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(256).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Copies `ranges` (buffer, offset, size) into one staging buffer and maps it once.
    pub fn read(&self, ranges: &[(&wgpu::Buffer, u64, u64)]) -> Result<Vec<Vec<u8>>> {
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
        let pending = self.copy_for_readback(&mut enc, ranges);
        let index = self.queue.submit(Some(enc.finish()));
        self.finish_readback(pending.submitted(index))
    }

    /// Records into `enc` the copies of `ranges` into a fresh staging buffer: the values as
    /// they are when the GPU reaches this point of the queue, read later by
    /// [`Gpu::finish_readback`] (so the host can submit more work before it waits).
    pub fn copy_for_readback(&self, enc: &mut wgpu::CommandEncoder, ranges: &[(&wgpu::Buffer, u64, u64)]) -> Readback {
        let total: u64 = ranges.iter().map(|r| r.2.next_multiple_of(4)).sum();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: total.max(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut off = 0;
        for (buf, o, s) in ranges {
            if *s > 0 {
                enc.copy_buffer_to_buffer(buf, *o, &staging, off, Some(s.next_multiple_of(4)));
            }
            off += s.next_multiple_of(4);
        }
        Readback { staging, sizes: ranges.iter().map(|r| r.2).collect(), index: None }
    }

    /// Waits for the copies of `r` (submitted) and returns them, one vector per range.
    pub fn finish_readback(&self, r: Readback) -> Result<Vec<Vec<u8>>> {
        let slice = r.staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |res| {
            let _ = tx.send(res);
        });
        // wait for the submission that holds the copies, not for any submitted after it
        let wait = wgpu::PollType::Wait { submission_index: r.index.clone(), timeout: None };
        self.device.poll(wait).map_err(|e| anyhow!("GPU poll failed: {e}"))?;
        rx.recv().map_err(|_| anyhow!("readback callback dropped"))?.map_err(|e| anyhow!("buffer map failed: {e}"))?;
        let view = slice.get_mapped_range().map_err(|e| anyhow!("mapped range: {e:?}"))?;
        let mut out = Vec::with_capacity(r.sizes.len());
        let mut off = 0usize;
        for s in &r.sizes {
            out.push(view[off..off + *s as usize].to_vec());
            off += s.next_multiple_of(4) as usize;
        }
        drop(view);
        r.staging.unmap();
        self.check("readback")?;
        Ok(out)
    }
}

/// Copies recorded for the host to read once they are done (see [`Gpu::copy_for_readback`]).
pub struct Readback {
    staging: wgpu::Buffer,
    sizes: Vec<u64>,
    /// the submission that holds the copies (None: wait for the latest)
    index: Option<wgpu::SubmissionIndex>,
}

impl Readback {
    /// Records the submission that holds the copies, so that reading waits for it alone.
    pub fn submitted(mut self, index: wgpu::SubmissionIndex) -> Readback {
        self.index = Some(index);
        self
    }
}
