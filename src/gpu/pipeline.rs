//! Pipeline builder: composes a kernel's WGSL (the generated interface header of [`abi`], then
//! its modules: WGSL has no `#include`), specialises it with override constants so that an
//! effect a scene does not use is compiled out, and checks the kernel's declared bindings.
//!
//! Each kernel lists the bindings it uses and whether it writes them. naga parses the composed
//! source, keeps the kernel's entry point and what it reaches, and reports which bindings that
//! code reads and writes; a kernel that uses an undeclared binding, declares one it never
//! touches, or declares read-write what it only reads is refused with a message naming both.
//! The pipeline then gets exactly the declared bindings, read-only where declared so.

use std::borrow::Cow;

use anyhow::{anyhow, bail, Result};

use super::abi::{self, IMMEDIATE_BYTES};
use super::Gpu;

/// How a kernel uses a binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    Read,
    ReadWrite,
}
pub use Access::{Read as R, ReadWrite as RW};

/// One compute entry point: its source modules (after the header) and the bindings it uses.
pub struct KernelDef {
    pub name: &'static str,
    pub modules: &'static [&'static str],
    pub entry: &'static str,
    pub uses: &'static [(u32, Access)],
}

/// Values of the override constants (abi::OVERRIDES) for one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Specialisation {
    pub rotation: bool,
    pub friction: bool,
    pub gravity: bool,
    pub compensated: bool,
    pub energy: bool,
    pub floor_count: bool,
    pub n_per_replica: u32,
    pub n_replicas: u32,
    pub n_grains: u32,
    pub n_types: u32,
    pub n_walls: u32,
    pub n_bodies: u32,
    pub n_tracers: u32,
    pub max_nbr: u32,
    /// log2 of the mirror textures' row length (abi::MIN_TEXEL_SHIFT)
    pub texel_shift: u32,
    /// the list texture's rows (log2 of their length) and rows per layer (neighbor::ListTexture)
    pub nbr_shift: u32,
    pub nbr_rows: u32,
    pub nbr_layers: u32,
    /// list slots k * N_total + g rather than g * MAX_NBR + k (neighbor::slot_major_for)
    pub slot_major: bool,
}

impl Specialisation {
    /// u32 words of touch bits per sphere.
    pub fn mask_words(&self) -> u32 {
        self.max_nbr.div_ceil(32)
    }
}

/// Workgroup size of the per-sphere kernels.
pub const WG: u32 = 64;

impl Specialisation {
    pub fn constants(&self) -> Vec<(&'static str, f64)> {
        let b = |x: bool| if x { 1.0 } else { 0.0 };
        vec![
            ("ROTATION", b(self.rotation)),
            ("FRICTION", b(self.friction)),
            ("GRAVITY", b(self.gravity)),
            ("COMPENSATED", b(self.compensated)),
            ("ENERGY", b(self.energy)),
            ("FLOOR_COUNT", b(self.floor_count)),
            ("N_PER_REPLICA", self.n_per_replica as f64),
            ("N_REPLICAS", self.n_replicas as f64),
            ("N_GRAINS", self.n_grains as f64),
            ("N_TYPES", self.n_types as f64),
            ("N_WALLS", self.n_walls as f64),
            ("N_BODIES", self.n_bodies as f64),
            ("N_TRACERS", self.n_tracers as f64),
            ("MAX_NBR", self.max_nbr as f64),
            ("MASK_WORDS", self.mask_words() as f64),
            ("WG", WG as f64),
            ("TEXEL_SHIFT", self.texel_shift as f64),
            ("NBR_SHIFT", self.nbr_shift as f64),
            ("NBR_ROWS", self.nbr_rows as f64),
            ("NBR_LAYERS", self.nbr_layers as f64),
            ("SLOT_MAJOR", b(self.slot_major)),
        ]
    }
}

/// The kernel's full WGSL source.
pub fn source_of(def: &KernelDef) -> String {
    let mut s = abi::header();
    for m in def.modules {
        s.push('\n');
        s.push_str(m);
    }
    s
}

fn validate(module: &naga::Module, what: &str) -> Result<naga::valid::ModuleInfo> {
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(module)
        .map_err(|e| anyhow!("{what}: {}", e.emit_to_string("")))
}

/// Parses the kernel, keeps its entry point, checks its declared bindings against its use, and
/// marks the read-only ones. Returns the module to hand to wgpu.
pub fn checked_module(def: &KernelDef) -> Result<naga::Module> {
    let src = source_of(def);
    let mut module =
        naga::front::wgsl::parse_str(&src).map_err(|e| anyhow!("kernel {}: {}", def.name, e.emit_to_string(&src)))?;
    validate(&module, &format!("kernel {}", def.name))?;
    module.entry_points.retain(|ep| ep.name == def.entry);
    if module.entry_points.len() != 1 {
        bail!("kernel {}: no entry point `{}` in its modules", def.name, def.entry);
    }
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    let info = validate(&module, &format!("kernel {}", def.name))?;
    let ep = info.get_entry_point(0);
    let mut seen = Vec::new();
    for (h, gv) in module.global_variables.iter_mut() {
        let Some(rb) = gv.binding else { continue };
        let b = abi::binding(rb.binding);
        let used = ep[h];
        if used.is_empty() {
            continue;
        }
        let writes = used.intersects(naga::valid::GlobalUse::WRITE | naga::valid::GlobalUse::ATOMIC);
        let declared = def.uses.iter().find(|(s, _)| *s == rb.binding).map(|(_, a)| *a);
        match declared {
            None => bail!("kernel {} uses binding `{}` without declaring it", def.name, b.name),
            Some(R) if writes => bail!("kernel {} writes binding `{}`, declared read-only", def.name, b.name),
            Some(R) if b.is_atomic() => {
                bail!("kernel {}: binding `{}` holds atomics and must be declared read-write", def.name, b.name)
            }
            Some(RW) if b.is_uniform() => {
                bail!("kernel {}: binding `{}` is a uniform, declare it read-only", def.name, b.name)
            }
            Some(RW) if !writes && !b.is_atomic() => {
                bail!("kernel {} only reads binding `{}`, declared read-write", def.name, b.name)
            }
            Some(R) if !b.is_uniform() && !b.is_texture() => {
                gv.space = naga::AddressSpace::Storage { access: naga::StorageAccess::LOAD };
            }
            _ => {}
        }
        seen.push(rb.binding);
    }
    for (s, _) in def.uses {
        if !seen.contains(s) {
            bail!("kernel {} declares binding `{}` but never uses it", def.name, abi::binding(*s).name);
        }
    }
    validate(&module, &format!("kernel {} (read-only bindings)", def.name))?;
    Ok(module)
}

/// The bindings the kernel still uses once specialised with `spec` (naga evaluates the overrides
/// and drops what they switch off): the proof that an effect a scene lacks costs nothing.
pub fn specialised_bindings(def: &KernelDef, spec: &Specialisation) -> Result<Vec<&'static str>> {
    let module = checked_module(def)?;
    let info = validate(&module, def.name)?;
    let mut constants = naga::back::PipelineConstants::default();
    let kept: Vec<String> = module.overrides.iter().filter_map(|(_, o)| o.name.clone()).collect();
    for (n, v) in spec.constants() {
        if kept.iter().any(|k| k == n) {
            constants.insert(n.to_string(), v);
        }
    }
    let (m, _) = naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
        .map_err(|e| anyhow!("kernel {}: {e}", def.name))?;
    let mut m = m.into_owned();
    // what the constant conditions cut off is dead code: fold it away, then let naga drop
    // the functions and globals nothing reaches any more
    super::prune::fold_constant_branches(&mut m);
    naga::compact::compact(&mut m, naga::compact::KeepUnused::No);
    let info = validate(&m, def.name)?;
    let ep = info.get_entry_point(0);
    Ok(m.global_variables
        .iter()
        .filter(|(h, gv)| gv.binding.is_some() && !ep[*h].is_empty())
        .map(|(_, gv)| abi::binding(gv.binding.as_ref().unwrap().binding).name)
        .collect())
}

/// The texture format of a mirror texture binding (its WGSL type names the texel kind).
pub fn texel_format(b: &abi::Binding) -> wgpu::TextureFormat {
    if b.ty.contains("r32uint") {
        wgpu::TextureFormat::R32Uint
    } else if b.ty.contains("i32") || b.ty.contains("sint") {
        wgpu::TextureFormat::Rgba32Sint
    } else if b.ty.contains("u32") || b.ty.contains("uint") {
        wgpu::TextureFormat::Rgba32Uint
    } else {
        wgpu::TextureFormat::Rgba32Float
    }
}

fn view_dimension(b: &abi::Binding) -> wgpu::TextureViewDimension {
    if b.ty.contains("2d_array") {
        wgpu::TextureViewDimension::D2Array
    } else {
        wgpu::TextureViewDimension::D2
    }
}

fn binding_type(b: &abi::Binding, access: Access) -> wgpu::BindingType {
    if b.is_storage_texture() {
        // the T_* views are read-only storage (no level, unlike a sampled fetch); S_* read-write
        let access = if b.ty.ends_with(", read>") {
            wgpu::StorageTextureAccess::ReadOnly
        } else {
            wgpu::StorageTextureAccess::ReadWrite
        };
        wgpu::BindingType::StorageTexture { access, format: texel_format(b), view_dimension: view_dimension(b) }
    } else if b.is_texture() {
        let sample_type = match texel_format(b) {
            wgpu::TextureFormat::Rgba32Sint => wgpu::TextureSampleType::Sint,
            wgpu::TextureFormat::Rgba32Uint | wgpu::TextureFormat::R32Uint => wgpu::TextureSampleType::Uint,
            _ => wgpu::TextureSampleType::Float { filterable: false },
        };
        wgpu::BindingType::Texture { sample_type, view_dimension: view_dimension(b), multisampled: false }
    } else {
        wgpu::BindingType::Buffer {
            ty: if b.is_uniform() {
                wgpu::BufferBindingType::Uniform
            } else {
                wgpu::BufferBindingType::Storage { read_only: access == R }
            },
            has_dynamic_offset: false,
            min_binding_size: None,
        }
    }
}

/// What the bindings of group 0 point at: the buffers by slot, then the mirror textures' views
/// (slots from abi::slot::T_POS_INT on).
pub struct Resources<'a> {
    pub buffers: &'a [wgpu::Buffer],
    pub views: &'a [wgpu::TextureView],
}

impl Resources<'_> {
    fn resource(&self, slot: u32) -> wgpu::BindingResource<'_> {
        let nb = self.buffers.len() as u32;
        if slot < nb {
            self.buffers[slot as usize].as_entire_binding()
        } else {
            wgpu::BindingResource::TextureView(&self.views[(slot - nb) as usize])
        }
    }
}

pub struct Kernel {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    pub layout: wgpu::BindGroupLayout,
    pub uses: &'static [(u32, Access)],
}

pub fn build(gpu: &Gpu, def: &KernelDef, spec: &Specialisation) -> Result<Kernel> {
    let dev = &gpu.device;
    let module = checked_module(def)?;
    // only the overrides the entry point kept (wgpu refuses values for absent ones)
    let kept: Vec<String> = module.overrides.iter().filter_map(|(_, o)| o.name.clone()).collect();
    let constants: Vec<(&str, f64)> =
        spec.constants().into_iter().filter(|(n, _)| kept.iter().any(|k| k == n)).collect();
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let shader = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(def.name),
        source: wgpu::ShaderSource::Naga(Cow::Owned(module)),
    });
    let entries: Vec<wgpu::BindGroupLayoutEntry> = def
        .uses
        .iter()
        .map(|&(slot, access)| wgpu::BindGroupLayoutEntry {
            binding: slot,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: binding_type(abi::binding(slot), access),
            count: None,
        })
        .collect();
    let layout =
        dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(def.name), entries: &entries });
    let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(def.name),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: IMMEDIATE_BYTES,
    });
    let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(def.name),
        layout: Some(&pl),
        module: &shader,
        entry_point: Some(def.entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &constants,
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        bail!("kernel {} failed to compile for {:?}: {e}", def.name, spec);
    }
    Ok(Kernel { name: def.name, pipeline, layout, uses: def.uses })
}

impl Kernel {
    /// A bind group of this kernel's bindings, taken from `res` (indexed by slot).
    pub fn bind_group(&self, gpu: &Gpu, res: &Resources) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = self
            .uses
            .iter()
            .map(|&(slot, _)| wgpu::BindGroupEntry { binding: slot, resource: res.resource(slot) })
            .collect();
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.name),
            layout: &self.layout,
            entries: &entries,
        })
    }
}

/// A kernel with its bind group, ready to dispatch.
pub struct Bound {
    pub kernel: Kernel,
    pub group: wgpu::BindGroup,
}

impl Bound {
    pub fn new(gpu: &Gpu, def: &KernelDef, spec: &Specialisation, res: &Resources) -> Result<Self> {
        let kernel = build(gpu, def, spec)?;
        let group = kernel.bind_group(gpu, res);
        Ok(Bound { kernel, group })
    }

    fn bind(&self, pass: &mut wgpu::ComputePass, imm: &abi::Immediates) {
        pass.set_pipeline(&self.kernel.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.set_immediates(0, bytemuck::bytes_of(imm));
    }

    /// `groups`: workgroups in x and y (kernels of per-sphere work fold y into their index).
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass, imm: &abi::Immediates, groups: [u32; 2]) {
        self.bind(pass, imm);
        pass.dispatch_workgroups(groups[0], groups[1], 1);
    }

    /// The workgroups are read from `args` (x, y, z as u32) when the dispatch runs: a kernel of
    /// an earlier dispatch decides them (zero: nothing runs).
    pub fn dispatch_indirect(&self, pass: &mut wgpu::ComputePass, imm: &abi::Immediates, args: &wgpu::Buffer) {
        self.bind(pass, imm);
        pass.dispatch_workgroups_indirect(args, 0);
    }
}

/// A 2-D grid of workgroups covering `n` invocations of `WG` each, no dimension above `max_dim`.
pub fn grid_for(n: u64, max_dim: u32) -> [u32; 2] {
    let groups = n.div_ceil(WG as u64).max(1);
    if groups <= max_dim as u64 {
        return [groups as u32, 1];
    }
    let y = groups.div_ceil(max_dim as u64);
    [groups.div_ceil(y) as u32, y as u32]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_dispatches_fold_into_two_dimensions() {
        assert_eq!(grid_for(1000, 65535), [16, 1]);
        let [x, y] = grid_for(5_000_000, 65535);
        assert!(x <= 65535 && y > 1 && (x as u64 * y as u64) * WG as u64 >= 5_000_000);
        assert!(((x as u64 * (y as u64 - 1)) * WG as u64) < 5_000_000 + x as u64 * WG as u64);
    }

    #[test]
    fn override_values_cover_the_header() {
        let spec = Specialisation {
            rotation: true,
            friction: true,
            gravity: true,
            compensated: true,
            energy: true,
            floor_count: true,
            n_per_replica: 1,
            n_replicas: 1,
            n_grains: 1,
            n_types: 1,
            n_walls: 0,
            n_bodies: 0,
            n_tracers: 0,
            max_nbr: 1,
            texel_shift: 8,
            nbr_shift: 8,
            nbr_rows: 1,
            nbr_layers: 1,
            slot_major: false,
        };
        let given: Vec<&str> = spec.constants().iter().map(|c| c.0).collect();
        let declared: Vec<&str> = abi::OVERRIDES.iter().map(|o| o.0).collect();
        assert_eq!(given, declared);
    }

    const PROBE: &str = "@compute @workgroup_size(1) fn probe() { wall_obs[0] = pair_obs[0]; }\n\
                         @compute @workgroup_size(1) fn other() { pair_obs[0] = wall_obs[0]; }";

    #[test]
    fn declarations_are_checked_against_use() {
        use abi::slot::*;
        let ok = KernelDef { name: "probe", modules: &[PROBE], entry: "probe", uses: &[(PAIR_OBS, R), (WALL_OBS, RW)] };
        let m = checked_module(&ok).unwrap();
        assert_eq!(m.entry_points.len(), 1);
        let cases: [(&[(u32, Access)], &str); 4] = [
            (&[(WALL_OBS, RW)], "without declaring"),
            (&[(PAIR_OBS, R), (WALL_OBS, R)], "declared read-only"),
            (&[(PAIR_OBS, RW), (WALL_OBS, RW)], "declared read-write"),
            (&[(PAIR_OBS, R), (WALL_OBS, RW), (NBR_COUNT, R)], "never uses"),
        ];
        for (uses, why) in cases {
            let def = KernelDef { name: "probe", modules: &[PROBE], entry: "probe", uses };
            let e = checked_module(&def).unwrap_err().to_string();
            assert!(e.contains(why), "{e}");
        }
    }
}
