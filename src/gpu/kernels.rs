//! Pipeline builder: composes WGSL modules (WGSL has no #include) and specialises them with
//! override constants, so an effect a scene does not use is compiled out of its pipelines.
//!
//! Each kernel names the bindings it uses (explicit layouts, no reflection): a missing one is a
//! validation error at pipeline creation, which the variant tests catch.

use anyhow::Result;

use super::{Gpu, IMMEDIATE_BYTES};

pub const COMMON: &str = include_str!("../../shaders/common.wgsl");
pub const NORMAL_HERTZ: &str = include_str!("../../shaders/contact_normal_hertz.wgsl");
pub const TANGENTIAL_HISTORY: &str = include_str!("../../shaders/contact_tangential_history.wgsl");
pub const INTEGRATE: &str = include_str!("../../shaders/integrate.wgsl");
pub const NEIGHBOR: &str = include_str!("../../shaders/neighbor.wgsl");
pub const CONTACT: &str = include_str!("../../shaders/contact.wgsl");
pub const WALLS_SRC: &str = include_str!("../../shaders/walls.wgsl");
pub const OBSERVE: &str = include_str!("../../shaders/observe.wgsl");
pub const RIGID: &str = include_str!("../../shaders/rigid.wgsl");

/// Binding numbers of shaders/common.wgsl.
pub mod b {
    pub const SIM: u32 = 0;
    pub const POS_FRAC: u32 = 1;
    pub const POS_INT: u32 = 2;
    pub const VEL: u32 = 3;
    pub const OMEGA: u32 = 4;
    pub const PROPS: u32 = 5;
    pub const FORCE: u32 = 6;
    pub const TORQUE: u32 = 7;
    pub const X_BUILD: u32 = 8;
    pub const PAIR_OBS: u32 = 9;
    pub const WALL_OBS: u32 = 10;
    pub const NBR: u32 = 11;
    pub const NBR_COUNT: u32 = 12;
    pub const HIST: u32 = 13;
    pub const NBR_TMP: u32 = 14;
    pub const NBR_COUNT_TMP: u32 = 15;
    pub const HIST_TMP: u32 = 16;
    pub const WALL_HIST: u32 = 17;
    pub const CELL_COUNT: u32 = 18;
    pub const CELL_ITEMS: u32 = 19;
    pub const PAIRS: u32 = 20;
    pub const WALLS: u32 = 21;
    pub const REPLICAS: u32 = 22;
    pub const STATUS: u32 = 23;
    pub const INDIRECT: u32 = 24;
    pub const SERIES: u32 = 25;
    pub const BODY_OF: u32 = 26;
    pub const LOCAL: u32 = 27;
    pub const BODIES: u32 = 28;
    pub const WORK: u32 = 29;
    pub const TRACERS: u32 = 30;
    pub const COUNT: usize = 31;
}

/// One compute entry point: its source modules and the bindings it reads or writes.
pub struct KernelDef {
    pub name: &'static str,
    pub modules: &'static [&'static str],
    pub entry: &'static str,
    pub bindings: &'static [u32],
}

use b::*;

pub const FIRST_HALF: KernelDef = KernelDef {
    name: "integrate.first_half", modules: &[RIGID, INTEGRATE], entry: "first_half",
    bindings: &[SIM, POS_FRAC, POS_INT, VEL, OMEGA, PROPS, FORCE, TORQUE, X_BUILD, REPLICAS, STATUS, BODY_OF, LOCAL, BODIES],
};
pub const SECOND_HALF: KernelDef = KernelDef {
    name: "integrate.second_half", modules: &[RIGID, INTEGRATE], entry: "second_half",
    bindings: &[SIM, VEL, OMEGA, PROPS, FORCE, TORQUE, REPLICAS, BODY_OF, LOCAL, BODIES],
};
pub const GRID_BIN: KernelDef = KernelDef {
    name: "neighbor.grid_bin", modules: &[NEIGHBOR], entry: "grid_bin",
    bindings: &[SIM, POS_FRAC, POS_INT, X_BUILD, CELL_COUNT, CELL_ITEMS, STATUS, INDIRECT],
};
pub const BUILD: KernelDef = KernelDef {
    name: "neighbor.build", modules: &[NEIGHBOR], entry: "build",
    bindings: &[SIM, POS_FRAC, POS_INT, NBR, NBR_COUNT, HIST, NBR_TMP, NBR_COUNT_TMP, HIST_TMP, CELL_COUNT, CELL_ITEMS, STATUS, BODY_OF],
};
pub const COMMIT: KernelDef = KernelDef {
    name: "neighbor.commit", modules: &[NEIGHBOR], entry: "commit",
    bindings: &[SIM, NBR, NBR_COUNT, HIST, NBR_TMP, NBR_COUNT_TMP, HIST_TMP, CELL_COUNT, STATUS],
};
pub const PAIR_FORCES: KernelDef = KernelDef {
    name: "contact.pair_forces", modules: &[NORMAL_HERTZ, TANGENTIAL_HISTORY, WALLS_SRC, CONTACT], entry: "pair_forces",
    bindings: &[SIM, POS_FRAC, POS_INT, VEL, OMEGA, PROPS, FORCE, TORQUE, PAIR_OBS, WALL_OBS, NBR, NBR_COUNT, HIST, WALL_HIST, PAIRS, WALLS, STATUS, BODY_OF, WORK],
};
pub const REDUCE: KernelDef = KernelDef {
    name: "observe.reduce", modules: &[RIGID, OBSERVE], entry: "reduce",
    bindings: &[SIM, POS_FRAC, POS_INT, VEL, OMEGA, PROPS, PAIR_OBS, WALL_OBS, REPLICAS, SERIES, BODY_OF, BODIES, WORK, TRACERS],
};
pub const BODY_FIRST_HALF: KernelDef = KernelDef {
    name: "rigid.body_first_half", modules: &[RIGID], entry: "body_first_half",
    bindings: &[SIM, REPLICAS, BODIES],
};
pub const BODY_REDUCE: KernelDef = KernelDef {
    name: "rigid.body_reduce", modules: &[RIGID], entry: "body_reduce",
    bindings: &[SIM, POS_FRAC, POS_INT, FORCE, TORQUE, REPLICAS, BODIES],
};

pub const ALL: &[&KernelDef] = &[
    &FIRST_HALF, &SECOND_HALF, &GRID_BIN, &BUILD, &COMMIT, &PAIR_FORCES, &REDUCE, &BODY_FIRST_HALF, &BODY_REDUCE,
];

/// Values of the override constants of shaders/common.wgsl for one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Specialisation {
    pub rotation: bool,
    pub friction: bool,
    pub gravity: bool,
    pub compensated: bool,
    pub n_per_replica: u32,
    pub n_replicas: u32,
    pub n_types: u32,
    pub n_walls: u32,
    pub n_bodies: u32,
    pub n_tracers: u32,
    pub max_nbr: u32,
    pub cell_cap: u32,
}

pub const WG: u32 = 64;

impl Specialisation {
    pub fn constants(&self) -> Vec<(&'static str, f64)> {
        let b = |x: bool| if x { 1.0 } else { 0.0 };
        vec![
            ("ROTATION", b(self.rotation)),
            ("FRICTION", b(self.friction)),
            ("GRAVITY", b(self.gravity)),
            ("COMPENSATED", b(self.compensated)),
            ("N_PER_REPLICA", self.n_per_replica as f64),
            ("N_REPLICAS", self.n_replicas as f64),
            ("N_TYPES", self.n_types as f64),
            ("N_WALLS", self.n_walls as f64),
            ("N_BODIES", self.n_bodies as f64),
            ("N_TRACERS", self.n_tracers as f64),
            ("MAX_NBR", self.max_nbr as f64),
            ("CELL_CAP", self.cell_cap as f64),
            ("WG", WG as f64),
        ]
    }
}

pub fn source_of(def: &KernelDef) -> String {
    let mut s = String::from(COMMON);
    for m in def.modules {
        s.push('\n');
        s.push_str(m);
    }
    s
}

pub struct Kernel {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    pub layout: wgpu::BindGroupLayout,
    pub bindings: &'static [u32],
}

pub fn build(gpu: &Gpu, def: &KernelDef, spec: &Specialisation) -> Result<Kernel> {
    let dev = &gpu.device;
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(def.name),
        source: wgpu::ShaderSource::Wgsl(source_of(def).into()),
    });
    let entries: Vec<wgpu::BindGroupLayoutEntry> = def
        .bindings
        .iter()
        .map(|&binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: if binding == SIM {
                    wgpu::BufferBindingType::Uniform
                } else {
                    wgpu::BufferBindingType::Storage { read_only: false }
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(def.name), entries: &entries });
    let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(def.name),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: IMMEDIATE_BYTES,
    });
    let constants = spec.constants();
    let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(def.name),
        layout: Some(&pl),
        module: &module,
        entry_point: Some(def.entry),
        compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, zero_initialize_workgroup_memory: false },
        cache: None,
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        anyhow::bail!("kernel {} failed to compile for {:?}: {e}", def.name, spec);
    }
    Ok(Kernel { name: def.name, pipeline, layout, bindings: def.bindings })
}
