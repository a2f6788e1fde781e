//! The simulation on the GPU: buffers for R replicas of N spheres, the step as a list of
//! labelled passes (step.rs) recorded by one host module per kernel family, chunked
//! submission, sampled observables and run-health checks. The host never reads the state
//! inside the step loop; it reads the status words and the sampled records once per submission.

/// The WGSL modules of the kernels that hold the contact model and the walls' geometry (the
/// pair pass, the wall pass, the list build), in order, then `$more`.
macro_rules! with_contact_model {
    ($($more:expr),*) => {
        &[
            $crate::sim::wgsl::COMMON,
            $crate::sim::wgsl::NORMAL_HERTZ,
            $crate::sim::wgsl::DAMPING_VISCOUS,
            $crate::sim::wgsl::TANGENTIAL_HISTORY,
            $crate::sim::wgsl::CONTACT_MODEL,
            $crate::sim::wgsl::WALLS,
            $crate::sim::wgsl::CONTACT_WALLS,
            $($more),*
        ]
    };
}

pub mod contact;
pub mod fixed;
pub mod integrate;
pub mod mirror;
pub mod neighbor;
pub mod observe;
pub mod order;
pub mod pack;
pub mod rigid;
pub mod step;
pub mod walls;

use anyhow::{anyhow, bail, Result};
use bytemuck::cast_slice;

use crate::gpu::abi::{self, slot, Body, Immediates, ReplicaParams, SimParams};
use crate::gpu::pipeline::{grid_for, KernelDef, Resources, Specialisation};
use crate::gpu::Gpu;
use crate::observe::Sample;
use crate::scenario::{Positions, Scene};
use crate::state::{PairHistory, State, WallHistory};
use fixed::join;
use step::Pass;

/// The WGSL modules, one capability per file.
pub mod wgsl {
    /// Header-free numerics (tests run them alone), then the helpers every kernel may use.
    pub const NUMERICS: &str = include_str!("../../shaders/numerics.wgsl");
    pub const COMMON: &str =
        concat!(include_str!("../../shaders/numerics.wgsl"), include_str!("../../shaders/common.wgsl"));
    pub const NORMAL_HERTZ: &str = include_str!("../../shaders/contact_normal_hertz.wgsl");
    pub const DAMPING_VISCOUS: &str = include_str!("../../shaders/contact_damping_viscous.wgsl");
    pub const TANGENTIAL_HISTORY: &str = include_str!("../../shaders/contact_tangential_history.wgsl");
    pub const CONTACT_MODEL: &str = include_str!("../../shaders/contact_model.wgsl");
    pub const CONTACT: &str = include_str!("../../shaders/contact.wgsl");
    pub const INTEGRATE: &str = include_str!("../../shaders/integrate.wgsl");
    pub const NEIGHBOR: &str = include_str!("../../shaders/neighbor.wgsl");
    pub const WALLS: &str = include_str!("../../shaders/walls.wgsl");
    pub const CONTACT_WALLS: &str = include_str!("../../shaders/contact_walls.wgsl");
    pub const OBSERVE: &str = include_str!("../../shaders/observe.wgsl");
    pub const RIGID: &str = include_str!("../../shaders/rigid.wgsl");
}

/// Every kernel of the engine.
pub fn all_kernels() -> Vec<&'static KernelDef> {
    [integrate::KERNELS, neighbor::KERNELS, contact::KERNELS, rigid::KERNELS, observe::KERNELS].concat()
}

/// Steps recorded per submission (bounded to keep command buffers small and errors prompt).
pub const STEPS_PER_SUBMIT: u64 = 512;
/// Sample records the series buffer holds per submission.
pub const SAMPLES_PER_SUBMIT: u64 = 512;

/// State of one sphere read back from the GPU (positions as the f64 value of units + remainder).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrainState {
    pub x_m: [f64; 3],
    pub v_m_s: [f64; 3],
    pub w_rad_s: [f64; 3],
    pub f_n: [f64; 3],
    pub tau_n_m: [f64; 3],
}

#[derive(Debug, Clone, Default)]
pub struct Counters {
    pub rebuilds: u32,
    pub max_neighbors_seen: u32,
    /// grains the last rebuild found within reach of a wall (contact.wall_forces visits them)
    pub wall_grains: u32,
}

/// The kernel families, each owning its pipelines.
struct Kernels {
    integrate: integrate::Integrate,
    neighbor: neighbor::Neighbor,
    contact: contact::ContactPass,
    rigid: rigid::Rigid,
    observe: observe::Observe,
}

pub struct Simulation<'g> {
    gpu: &'g Gpu,
    pub spec: Specialisation,
    /// Spheres per replica (grains, then body members).
    pub n: usize,
    pub replicas: usize,
    pub n_walls: usize,
    /// Free grains per replica (members of bodies follow them in the layout).
    pub n_grains: usize,
    pub n_bodies: usize,
    pub dt_s: f64,
    /// Length of one integer position unit (m).
    pub unit_m: f64,
    /// Time level of the current state: t = step * dt.
    pub step: u64,
    /// user ids of each replica, in input order
    ids: Vec<Vec<u64>>,
    /// where each grain sits in the GPU's arrays (src/sim/order.rs)
    layout: order::Layout,
    bufs: Vec<wgpu::Buffer>,
    mirror: mirror::Mirror,
    /// the lists' partners (t_nbr, s_nbr)
    lists: neighbor::ListTexture,
    /// the tangential histories (s_hist)
    hist: neighbor::ListTexture,
    kernels: Kernels,
    force_rebuild: bool,
    series_len: u64,
    pub counters: Counters,
    /// Most workgroups per dispatch dimension (the adapter's; tests lower it to exercise 2-D
    /// grids on small scenes).
    pub dispatch_limit: u32,
    /// Member spheres of each body.
    body_sizes: Vec<usize>,
}

/// What [`Simulation::buffers`] makes: the buffers by slot, the user ids of each replica, the
/// per-sphere textures' first contents (texture slot, bytes: positions, velocities, spins,
/// properties) and the first lists' partners (for t_nbr).
type Allocated = (Vec<wgpu::Buffer>, Vec<Vec<u64>>, Vec<(u32, Vec<u8>)>, Vec<u32>, Vec<u32>);

/// The override constants of a run.
fn specialise(
    s0: &Scene,
    replicas: usize,
    n: usize,
    max_nbr: u32,
    texel_shift: u32,
    nbr: (u32, u32, u32),
    slot_major: bool,
) -> Specialisation {
    Specialisation {
        rotation: s0.effects.rotation,
        friction: s0.effects.friction,
        gravity: s0.effects.gravity,
        compensated: s0.positions == Positions::Compensated,
        energy: s0.effects.energy,
        floor_count: s0.effects.floor_count,
        n_per_replica: n as u32,
        n_replicas: replicas as u32,
        n_grains: s0.particles.len() as u32,
        n_types: s0.n_types() as u32,
        n_walls: s0.walls.len() as u32,
        n_bodies: s0.bodies.len() as u32,
        n_tracers: s0.tracers.len() as u32,
        max_nbr,
        texel_shift,
        nbr_shift: nbr.0,
        nbr_rows: nbr.1,
        nbr_layers: nbr.2,
        slot_major,
    }
}

impl<'g> Simulation<'g> {
    /// Sets up every scene as one replica; all must share one shape (N, materials, walls,
    /// effects, dt, domain). Forces of the initial state are computed before returning.
    pub fn new(gpu: &'g Gpu, scenes: &[Scene]) -> Result<Self> {
        Self::with_states(gpu, scenes, &[])
    }

    /// As [`Simulation::new`], each replica continuing a saved state (its grains already put
    /// into the scene by `State::apply`): the bodies' motion and every contact history carry on.
    /// `states` is empty or one per replica.
    pub fn with_states(gpu: &'g Gpu, scenes: &[Scene], states: &[&State]) -> Result<Self> {
        Self::set_up(gpu, scenes, states, 0, false)
    }

    /// As [`Simulation::with_states`], at the time level the states record (`State::step`, the
    /// same in every replica): a run's final.state continues as one longer run would, the walls'
    /// drive phase, the sample times and the list-build period carrying on, and the forces the
    /// states hold (State::forces) replacing the ones recomputed from them, so that the first
    /// half-kick is the one the longer run made.
    pub fn continuing(gpu: &'g Gpu, scenes: &[Scene], states: &[&State]) -> Result<Self> {
        let step = states.first().map_or(0, |s| s.step);
        if states.iter().any(|s| s.step != step) {
            bail!("the replicas' states are at different time levels");
        }
        Self::set_up(gpu, scenes, states, step, true)
    }

    fn set_up(gpu: &'g Gpu, scenes: &[Scene], states: &[&State], step: u64, forces: bool) -> Result<Self> {
        if step > u32::MAX as u64 {
            bail!("the state is at step {step}, past the {} steps a run may reach", u32::MAX);
        }
        let s0 = scenes.first().ok_or_else(|| anyhow!("no scene"))?;
        pack::check_same_shape(scenes)?;
        if !states.is_empty() && states.len() != scenes.len() {
            bail!("{} states for {} replicas", states.len(), scenes.len());
        }
        let n = s0.particles.len() + s0.n_members();
        let r = scenes.len();
        let grid = neighbor::plan_grid(s0);
        // the grains in space order; everything below sees the scenes and states as laid out
        // a continued state keeps the order it was laid out in (forces: continuing)
        let layout =
            if forces { order::Layout::keeping(scenes, &grid, states) } else { order::Layout::new(scenes, &grid) };
        let (scenes, laid_states): (Vec<Scene>, Vec<Option<State>>) =
            scenes.iter().enumerate().map(|(r, s)| layout.lay_out(r, s, states.get(r).copied())).unzip();
        let states: Vec<&State> = laid_states.iter().flatten().collect();
        let (scenes, states) = (&scenes[..], &states[..]);
        let s0 = &scenes[0];
        let max_nbr = scenes.iter().map(|s| s.max_neighbors).max().unwrap();
        let texels: Vec<u64> = abi::MIRRORS
            .iter()
            .map(|&(t, _, _)| match t {
                slot::T_WALLS => (r * s0.walls.len()) as u64 * abi::WALL_TEXELS as u64,
                slot::T_PAIRS => (r * s0.n_types() * s0.n_types()) as u64 * abi::PAIR_TEXELS as u64,
                _ => (n * r) as u64,
            })
            .collect();
        let texel_shift = mirror::texel_shift(*texels.iter().max().unwrap(), gpu.limits.max_texture_dimension_2d)?;
        let slots = (n * r) as u64 * max_nbr as u64;
        let l = &gpu.limits;
        let list_layout = neighbor::list_layout(slots, l.max_texture_dimension_2d, l.max_texture_array_layers)?;
        let spec = specialise(s0, r, n, max_nbr, texel_shift, list_layout, neighbor::slot_major_for(gpu)?);
        let unit_m = fixed::position_unit(s0.domain_lo_m, s0.domain_hi_m);
        let (bufs, ids, textures, nbr, hist) = Self::buffers(gpu, scenes, states, &spec, &grid, unit_m)?;
        let lists = neighbor::ListTexture::new(gpu, slots, &nbr, list_layout)?;
        // histories only where there is friction (else one slot, which no kernel touches)
        let hist_layout =
            if spec.friction { list_layout } else { neighbor::list_layout(1, l.max_texture_dimension_2d, 1)? };
        let hist_slots = if spec.friction { slots } else { 1 };
        let hist = neighbor::ListTexture::stacked(gpu, "hist", hist_slots, 3, 1, &hist, hist_layout)?;
        let ids = ids.iter().enumerate().map(|(r, v)| layout.to_input(r, v)).collect();
        let mirror = mirror::Mirror::new(gpu, &texels, texel_shift)?;
        mirror.refresh(gpu, &bufs);
        for (t, bytes) in &textures {
            mirror.upload(gpu, *t, bytes)?;
        }
        // texture slots in order: the mirrors', then the list texture's (abi::BINDINGS)
        let views: Vec<wgpu::TextureView> =
            mirror.views.iter().chain(&lists.views).chain(&hist.views).cloned().collect();
        let res = Resources { buffers: &bufs, views: &views };
        let kernels = Kernels {
            integrate: integrate::Integrate::new(gpu, &spec, &res)?,
            neighbor: neighbor::Neighbor::new(gpu, &spec, &res)?,
            contact: contact::ContactPass::new(gpu, &spec, &res)?,
            rigid: rigid::Rigid::new(gpu, &spec, &res)?,
            observe: observe::Observe::new(gpu, &spec, &res)?,
        };
        gpu.check("pipeline setup")?;
        let series_len = SAMPLES_PER_SUBMIT * r as u64 * Self::stride_of(&spec) as u64;
        let mut sim = Simulation {
            gpu,
            n,
            replicas: r,
            n_walls: s0.walls.len(),
            n_grains: s0.particles.len(),
            n_bodies: s0.bodies.len(),
            dt_s: s0.dt_s,
            unit_m,
            step,
            ids,
            layout,
            bufs,
            mirror,
            lists,
            hist,
            kernels,
            force_rebuild: s0.rebuild_every_step,
            series_len,
            counters: Counters::default(),
            dispatch_limit: gpu.limits.max_compute_workgroups_per_dimension,
            body_sizes: s0.bodies.iter().map(|b| b.members.len()).collect(),
            spec,
        };
        sim.prime()?;
        if forces && !states.is_empty() && states.iter().all(|s| s.forces.len() == n) {
            sim.restore_forces(states)?;
        }
        Ok(sim)
    }

    /// Puts the states' forces and torques (laid out) in place of the ones `prime` computed, and
    /// the bodies' totals from them.
    fn restore_forces(&mut self, states: &[&State]) -> Result<()> {
        let texels = |c: usize| -> Vec<f32> {
            states.iter().flat_map(|s| s.forces.iter().flat_map(move |f| [f[c], f[c + 1], f[c + 2], 0.0])).collect()
        };
        self.mirror.upload(self.gpu, slot::T_FORCE, bytemuck::cast_slice(&texels(0)))?;
        self.mirror.upload(self.gpu, slot::T_TORQUE, bytemuck::cast_slice(&texels(3)))?;
        let level = self.step;
        self.submit("restore forces", |sim, pass| sim.encode(pass, Pass::BodyStep, &sim.imm(level, 0)));
        self.check_status(&[])?;
        Ok(())
    }

    fn stride_of(spec: &Specialisation) -> usize {
        crate::observe::stride(spec.n_walls as usize, spec.n_bodies as usize, spec.n_tracers as usize)
    }

    /// Every buffer of the run, indexed by binding slot, the user ids of each replica, and the
    /// spheres' properties (abi t_props: held in a texture only).
    fn buffers(
        gpu: &Gpu,
        scenes: &[Scene],
        states: &[&State],
        spec: &Specialisation,
        grid: &neighbor::Grid,
        unit_m: f64,
    ) -> Result<Allocated> {
        let s0 = &scenes[0];
        let (r, n, nw) = (scenes.len(), spec.n_per_replica as usize, s0.walls.len());
        let (sp, bodies) = pack::pack_spheres(scenes, states, unit_m, spec.compensated, spec.rotation);
        let lists = neighbor::restored_lists(states, r, n, spec.max_nbr as usize, nw, spec.slot_major)?;
        let reps: Vec<ReplicaParams> = scenes
            .iter()
            .map(|s| {
                let g = s.gravity_m_s2.map(|x| x as f32);
                ReplicaParams { gravity: [g[0], g[1], g[2], 0.0] }
            })
            .collect();
        let f4 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32, 0.0];
        let cells = grid.cells();
        let params = SimParams {
            grid_lo: f4(grid.lo),
            domain_lo: f4(s0.domain_lo_m),
            domain_hi: f4(s0.domain_hi_m),
            grid_dims: [grid.dims[0], grid.dims[1], grid.dims[2], cells],
            cell_size_m: grid.cell_m as f32,
            skin_m: s0.skin_m as f32,
            dt_s: s0.dt_s as f32,
            max_overlap_ratio: s0.max_overlap_ratio as f32,
            unit_m: unit_m as f32,
            trigger_m: (0.375 * s0.skin_m) as f32,
            _p1: 0.0,
            _p2: 0.0,
        };
        let total = (n * r) as u64;
        let v4 = 16u64;
        let cell_slots = cells as u64 * r as u64;
        let series_len = SAMPLES_PER_SUBMIT * r as u64 * Self::stride_of(spec) as u64;
        let mut status = vec![0u32; abi::STATUS_WORDS as usize];
        status[abi::ST_FIRST_BAD as usize] = u32::MAX;
        status[abi::ST_BAD_STEP as usize] = u32::MAX;
        let tracers: Vec<u32> = scenes.iter().flat_map(|s| s.tracers.iter().copied()).collect();

        let mut bufs: Vec<Option<wgpu::Buffer>> = (0..abi::BUFFER_SLOTS).map(|_| None).collect();
        let mut put = |slot: u32, buf: wgpu::Buffer| bufs[slot as usize] = Some(buf);
        put(slot::SIM, gpu.uniform("sim", bytemuck::bytes_of(&params)));
        put(slot::PAIR_OBS, gpu.storage_zeroed("pair_obs", total * v4));
        put(slot::WALL_OBS, gpu.storage_zeroed("wall_obs", total * nw as u64 * v4));
        put(slot::NBR_COUNT, gpu.storage("nbr_count", cast_slice(&lists.count)));
        put(
            slot::TOUCH,
            gpu.storage_zeroed("touch", if spec.friction { total * spec.mask_words() as u64 * 4 } else { 4 }),
        );
        put(slot::WALL_HIST, gpu.storage("wall_hist", cast_slice(&lists.wall_hist)));
        put(slot::CELL_HEAD, gpu.storage("cell_head", cast_slice(&vec![abi::CELL_EMPTY; cell_slots as usize])));
        put(slot::CELL_NEXT, gpu.storage_zeroed("cell_next", total * 4));
        put(slot::PAIRS, gpu.storage("pairs", cast_slice(&contact::pack_pairs(scenes))));
        put(slot::WALLS, gpu.storage("walls", cast_slice(&walls::pack_walls(scenes, unit_m, spec.compensated))));
        put(slot::REPLICAS, gpu.storage("replicas", cast_slice(&reps)));
        put(slot::STATUS, gpu.storage("status", cast_slice(&status)));
        put(slot::WALL_MASK, gpu.storage_zeroed("wall_mask", total * 4));
        put(slot::SERIES, gpu.storage_zeroed("series", series_len * 4));
        // members only (common.wgsl member_slot); storage() pads them when there are none
        put(slot::BODY_OF, gpu.storage("body_of", cast_slice(&sp.body_of)));
        put(slot::LOCAL, gpu.storage("local", cast_slice(&sp.local)));
        put(slot::BODIES, gpu.storage("bodies", cast_slice(&bodies)));
        put(slot::TRACERS, gpu.storage("tracers", cast_slice(&tracers)));
        put(slot::WALL_NOW, gpu.storage_zeroed("wall_now", r as u64 * nw as u64 * 2 * v4));
        put(slot::BUILD_STATE, gpu.storage_zeroed("build_state", total * 8));
        // written by the contact pass, read as the workgroups of neighbor.build_lists
        put(slot::BUILD_ARGS, gpu.indirect_args("build_args"));
        // the grains near a wall (neighbor.build_lists), and the workgroups of contact.wall_forces
        put(slot::WALL_LIST, gpu.storage_zeroed("wall_list", if nw > 0 { total * 4 } else { 4 }));
        put(slot::WALL_ARGS, gpu.indirect_args("wall_args"));
        let bufs: Vec<wgpu::Buffer> = bufs.into_iter().map(|b| b.expect("every binding has a buffer")).collect();
        for (b, bf) in abi::BINDINGS.iter().zip(&bufs) {
            if bf.size() > gpu.limits.max_storage_buffer_binding_size {
                bail!(
                    "buffer `{}` needs {} bytes, over this adapter's binding limit of {} bytes: use fewer grains or replicas per run",
                    b.name,
                    bf.size(),
                    gpu.limits.max_storage_buffer_binding_size
                );
            }
        }
        let textures = vec![
            (slot::T_POS_FRAC, cast_slice(&sp.pos_frac).to_vec()),
            (slot::T_POS_INT, cast_slice(&sp.pos_int).to_vec()),
            (slot::T_VEL, cast_slice(&sp.vel).to_vec()),
            (slot::T_OMEGA, cast_slice(&sp.omega).to_vec()),
            (slot::T_PROPS, cast_slice(&sp.props).to_vec()),
        ];
        // the histories component after component (the history texture's stacks)
        let hist = if spec.friction {
            (0..3).flat_map(|c| lists.hist.iter().map(move |h| h[c].to_bits())).collect()
        } else {
            vec![0u32; 3]
        };
        Ok((bufs, sp.ids, textures, lists.nbr, hist))
    }

    /// Labels of the passes one ordinary step records, in order (no sample).
    pub fn step_plan(&self) -> Vec<&'static str> {
        step::plan(self.n_bodies > 0, self.n_walls > 0).iter().map(|p| p.label()).collect()
    }

    /// Whether one replica's grains sit in GPU memory as listed (else in cell order: src/sim/order.rs).
    pub fn laid_out_as_listed(&self, replica: usize) -> bool {
        self.layout.is_identity(replica)
    }

    /// The user ids of one replica's spheres, in input order.
    pub fn ids(&self, replica: usize) -> &[u64] {
        &self.ids[replica]
    }

    fn grain_groups(&self) -> [u32; 2] {
        self.groups(self.n)
    }

    /// Workgroups covering `per_replica` invocations in every replica.
    fn groups(&self, per_replica: usize) -> [u32; 2] {
        grid_for((per_replica * self.replicas) as u64, self.dispatch_limit)
    }

    fn imm(&self, level: u64, flags: u32) -> Immediates {
        let force = if self.force_rebuild { abi::IMM_FORCE_REBUILD } else { 0 };
        Immediates { step: level as u32, sample: 0, flags: flags | force, _p0: 0 }
    }

    fn encode(&self, pass: &mut wgpu::ComputePass, p: Pass, imm: &Immediates) {
        let k = &self.kernels;
        match p {
            Pass::BuildLists => k.neighbor.build_lists(pass, imm, &self.bufs[slot::BUILD_ARGS as usize]),
            Pass::PairForces => k.contact.pair_forces(pass, imm, self.grain_groups()),
            Pass::WallForces => k.contact.wall_forces(pass, imm, &self.bufs[slot::WALL_ARGS as usize]),
            Pass::BodyStep => k.rigid.body_step(pass, imm),
            Pass::PlaceMembers => k.rigid.place_members(pass, imm, self.groups(self.n - self.n_grains)),
            // the first N_WALLS invocations of each replica also store its walls' motion
            Pass::Integrate => k.integrate.step(pass, imm, self.groups(self.n_grains.max(self.n_walls))),
            Pass::Observe => k.observe.reduce(pass, imm),
        }
    }

    /// The dispatches of steps `first..end` (time levels first+1..=end), in order; `sampled`
    /// lists the levels whose records go into the series buffer, in slot order. The state is at
    /// a full step before and after.
    fn plan_steps(&self, first: u64, end: u64, sampled: &[u64]) -> Vec<(Pass, Immediates)> {
        let bodies = self.n_bodies > 0;
        let mut v = Vec::new();
        let halves = |v: &mut Vec<(Pass, Immediates)>, imm: Immediates| {
            if bodies {
                v.push((Pass::BodyStep, imm));
                v.push((Pass::PlaceMembers, imm));
            }
            v.push((Pass::Integrate, imm));
        };
        let up = abi::IMM_UPDATE;
        halves(&mut v, self.imm(first + 1, up | abi::IMM_FIRST));
        let mut slot = 0;
        for s in first..end {
            let level = s + 1;
            let sample = sampled.get(slot) == Some(&level);
            // the pair observables are stored where a sample (or sample_now, after the last
            // level) reads them
            let observed = if sample || level == end { abi::IMM_OBSERVED } else { 0 };
            // only at the levels whose previous contact pass may have binned (BUILD_PERIOD)
            if level % abi::BUILD_PERIOD as u64 == 0 {
                v.push((Pass::BuildLists, self.imm(level, up)));
            }
            v.push((Pass::PairForces, self.imm(level, up | observed)));
            if self.n_walls > 0 {
                v.push((Pass::WallForces, self.imm(level, up)));
            }
            if level < end && !sample {
                // the second half of this step fused with the first half of the next
                halves(&mut v, self.imm(level + 1, up | abi::IMM_SECOND | abi::IMM_FIRST));
                continue;
            }
            halves(&mut v, self.imm(level, up | abi::IMM_SECOND));
            if sample {
                let mut imm = self.imm(level, 0);
                imm.sample = slot as u32;
                v.push((Pass::Observe, imm));
                slot += 1;
            }
            if level < end {
                halves(&mut v, self.imm(level + 1, up | abi::IMM_FIRST));
            }
        }
        v
    }

    /// Forces of the current state without advancing it or its history (LAMMPS setup): the walls'
    /// motion, a full rebuild (bin, then build), the contacts, the bodies' totals.
    fn prime(&mut self) -> Result<()> {
        let level = self.step;
        self.submit("prime", |sim, pass| {
            sim.encode(pass, Pass::Integrate, &sim.imm(level, abi::IMM_WALLS));
            sim.encode(pass, Pass::PairForces, &sim.imm(level, abi::IMM_BIN_ONLY));
            sim.encode(pass, Pass::BuildLists, &sim.imm(level, 0));
            sim.encode(pass, Pass::PairForces, &sim.imm(level, abi::IMM_OBSERVED));
            sim.encode(pass, Pass::WallForces, &sim.imm(level, 0));
            sim.encode(pass, Pass::BodyStep, &sim.imm(level, 0));
        });
        self.check_status(&[])?;
        Ok(())
    }

    fn submit(&self, label: &str, record: impl FnOnce(&Self, &mut wgpu::ComputePass)) {
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(label), timestamp_writes: None });
            record(self, &mut pass);
        }
        self.gpu.queue.submit(Some(enc.finish()));
    }

    /// Samples the current state (time level `self.step`) without advancing.
    pub fn sample_now(&mut self) -> Result<Vec<Sample>> {
        let imm = self.imm(self.step, 0);
        self.submit("sample", |sim, pass| sim.kernels.observe.reduce(pass, &imm));
        let mut out = self.check_status(&[self.step])?;
        Ok(out.iter_mut().map(|v| v.pop().expect("one sample")).collect())
    }

    /// Advances `steps` steps, sampling after every step whose new time level is a multiple of
    /// `sample_every`. Returns the samples of each replica.
    ///
    /// The steps go in chunks of STEPS_PER_SUBMIT, each submitted with the copies of its status
    /// words and samples at its end; chunk k + 1 is encoded and submitted before chunk k's copy
    /// is read, so the GPU does not idle while the host reads and encodes (a few microseconds
    /// per dispatch on a GPU, against a round trip per chunk). A bad step is still caught within
    /// one chunk of it: the run stops after reading the chunk that flagged it, with the GPU one
    /// chunk further on (the error names the step at which it was flagged).
    pub fn advance(&mut self, steps: u64, sample_every: u64) -> Result<Vec<Vec<Sample>>> {
        let mut out: Vec<Vec<Sample>> = vec![Vec::new(); self.replicas];
        let end = self.step + steps;
        if end > u32::MAX as u64 {
            bail!("a run is limited to {} steps", u32::MAX);
        }
        let mut pending: Option<(u64, u64, Vec<u64>, crate::gpu::Readback)> = None;
        while self.step < end || pending.is_some() {
            let next = if self.step < end {
                let first = self.step;
                let chunk_end = (first + STEPS_PER_SUBMIT).min(end);
                let sampled: Vec<u64> = (first + 1..=chunk_end).filter(|l| l % sample_every == 0).collect();
                let plan = self.plan_steps(first, chunk_end, &sampled);
                let mut enc = self.gpu.device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("steps"),
                        timestamp_writes: None,
                    });
                    for (p, imm) in &plan {
                        self.encode(&mut pass, *p, imm);
                    }
                }
                let rb = self.gpu.copy_for_readback(&mut enc, &self.status_ranges(sampled.len()));
                let rb = rb.submitted(self.gpu.queue.submit(Some(enc.finish())));
                self.step = chunk_end;
                Some((first, chunk_end, sampled, rb))
            } else {
                None
            };
            if let Some((first, chunk_end, sampled, rb)) = pending.take() {
                let data = self.gpu.finish_readback(rb)?;
                let got = self
                    .take_status(&data, &sampled)
                    .map_err(|e| e.context(format!("in steps {first}..{chunk_end}")))?;
                for (r, v) in got.into_iter().enumerate() {
                    out[r].extend(v);
                }
            }
            pending = next;
        }
        Ok(out)
    }

    /// The status words and the first `n_levels` sampled records: what check_status reads.
    fn status_ranges(&self, n_levels: usize) -> [(&wgpu::Buffer, u64, u64); 2] {
        let stride = Self::stride_of(&self.spec) as u64;
        let rec = n_levels as u64 * self.replicas as u64 * stride;
        debug_assert!(rec <= self.series_len);
        let words = (abi::STATUS_WORDS * 4) as u64;
        [(&self.bufs[slot::STATUS as usize], 0, words), (&self.bufs[slot::SERIES as usize], 0, rec * 4)]
    }

    /// Reads the status words (and the sampled records of `levels`); turns any raised flag into
    /// an error that says what happened, where and when.
    fn check_status(&mut self, levels: &[u64]) -> Result<Vec<Vec<Sample>>> {
        let data = self.gpu.read(&self.status_ranges(levels.len()))?;
        self.take_status(&data, levels)
    }

    /// check_status on data read already.
    fn take_status(&mut self, data: &[Vec<u8>], levels: &[u64]) -> Result<Vec<Vec<Sample>>> {
        let stride = Self::stride_of(&self.spec) as u64;
        let st: Vec<u32> = bytemuck::pod_collect_to_vec(&data[0]);
        let word = |w: u32| st[w as usize];
        self.counters.rebuilds = word(abi::ST_N_REBUILDS);
        self.counters.max_neighbors_seen = word(abi::ST_MAX_NBR_SEEN);
        self.counters.wall_grains = word(abi::ST_WALL_GRAINS);
        if word(abi::ST_FLAGS) != 0 {
            return Err(self.diagnose(&st));
        }
        let vals: Vec<f32> = bytemuck::pod_collect_to_vec(&data[1]);
        let mut out = vec![Vec::with_capacity(levels.len()); self.replicas];
        for (k, &lvl) in levels.iter().enumerate() {
            for (r, o) in out.iter_mut().enumerate() {
                let off = ((k * self.replicas + r) as u64 * stride) as usize;
                let values = vals[off..off + stride as usize].iter().map(|&x| x as f64).collect();
                o.push(Sample { step: lvl, t_s: lvl as f64 * self.dt_s, values });
            }
        }
        Ok(out)
    }

    fn diagnose(&self, st: &[u32]) -> anyhow::Error {
        let word = |w: u32| st[w as usize];
        let flags = word(abi::ST_FLAGS);
        let g = word(abi::ST_FIRST_BAD) as usize;
        let (r, l) = (g / self.n.max(1), g % self.n.max(1));
        let i = if r < self.replicas { self.layout.input_index(r, l) } else { l };
        let id = self.ids.get(r).and_then(|v| v.get(i)).copied().unwrap_or(0);
        let at = format!("grain id {id} (replica {r}) at step {}", word(abi::ST_BAD_STEP));
        let state = self.read_state().ok().and_then(|s| s.get(r).and_then(|v| v.get(i)).copied());
        let where_ = state.map(|s| format!(" (now x = {:?} m, v = {:?} m/s)", s.x_m, s.v_m_s)).unwrap_or_default();
        let mut why = Vec::new();
        if flags & abi::FLAG_NONFINITE != 0 {
            why.push(
                "a position became non-finite (NaN or inf, told from its bits: unstable, reduce run.dt_s)".to_string(),
            );
        }
        if flags & abi::FLAG_DOMAIN != 0 {
            why.push(
                "a grain left the domain (container breached or unstable run; check walls, domain and run.dt_s)"
                    .to_string(),
            );
        }
        if flags & abi::FLAG_OVERLAP != 0 {
            why.push(
                "an overlap exceeded run.max_overlap_ratio of the smaller radius (too soft, too fast, or dt too large)"
                    .to_string(),
            );
        }
        if flags & abi::FLAG_NBR_OVERFLOW != 0 {
            why.push(format!(
                "a neighbour list needed {} entries, over its capacity {} (raise run.max_neighbors)",
                word(abi::ST_MAX_NBR_SEEN),
                self.spec.max_nbr
            ));
        }
        if flags & abi::FLAG_STALE != 0 {
            why.push(
                "a grain moved more than half of run.skin_m before its neighbour lists were rebuilt, so \
                 contacts could be missed (too fast for the skin: raise run.skin_m or lower run.dt_s)"
                    .to_string(),
            );
        }
        if flags & abi::FLAG_CARRY_OVERFLOW != 0 {
            why.push(format!(
                "a sphere had more than {} touching contacts at a neighbour-list rebuild (the most whose \
                 histories a rebuild carries over; spheres of very different sizes?)",
                abi::CARRY_CAP
            ));
        }
        if flags & abi::FLAG_CROWDED != 0 {
            why.push(format!(
                "a neighbour-list build met {} spheres in the 27 grid cells around one sphere, over {} \
                 (the grid is coarsened to at most {} cells per sphere: the domain is much larger than the \
                 region the spheres crowd into; shrink domain.lo_m / domain.hi_m)",
                word(abi::ST_MAX_CANDIDATES),
                abi::MAX_CANDIDATES,
                neighbor::CELLS_PER_SPHERE
            ));
        }
        anyhow::Error::new(crate::error::Unstable(format!(
            "run stopped: {}; first seen on {at}{where_}",
            why.join("; ")
        )))
    }

    /// The tangential history of every list slot of every replica (zero without friction).
    fn histories(&self) -> Result<Vec<[f32; 3]>> {
        let slots = self.n * self.replicas * self.spec.max_nbr as usize;
        if !self.spec.friction {
            return Ok(vec![[0.0; 3]; slots]);
        }
        let bits = self.hist.read(self.gpu)?;
        Ok((0..slots).map(|s| [0, 1, 2].map(|c| f32::from_bits(bits[c * slots + s]))).collect())
    }

    /// The state of one replica as a [`State`] (grains, bodies, contact histories).
    pub fn snapshot(&self, scene: &Scene, replica: usize, info: &str) -> Result<State> {
        let st = self.read_state()?;
        let n = self.n;
        let base = replica * n;
        let m = self.spec.max_nbr as usize;
        let nw = self.n_walls;
        let body_bytes = std::mem::size_of::<Body>();
        // the replica's part of a per-sphere array of `per` records of `words` u32 each
        let part = |s: u32, per: usize, words: usize| {
            let bytes = (per * words * 4) as u64;
            (&self.bufs[s as usize], base as u64 * bytes, n as u64 * bytes)
        };
        let d = self.gpu.read(&[
            part(slot::NBR_COUNT, 1, 1),
            part(slot::WALL_HIST, nw, 3),
            (
                &self.bufs[slot::BODIES as usize],
                (replica * self.n_bodies * body_bytes) as u64,
                (self.n_bodies * body_bytes) as u64,
            ),
        ])?;
        let nbr = self.lists.read(self.gpu)?;
        let at = |i: usize, k: usize| neighbor::slot(base + i, k, n * self.replicas, m, self.spec.slot_major);
        let cnt: Vec<u32> = bytemuck::pod_collect_to_vec(&d[0]);
        let hist = self.histories()?;
        let whist: Vec<[f32; 3]> = bytemuck::pod_collect_to_vec(&d[1]);
        let bodies: Vec<Body> = bytemuck::pod_collect_to_vec(&d[2]);
        let nonzero = |h: [f32; 3]| h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0;
        let mut pairs = Vec::new();
        // layout positions back to input indices
        let input = |l: usize| self.layout.input_index(replica, l) as u32;
        for i in 0..n {
            for k in 0..cnt[i] as usize {
                let (j, h) = (nbr[at(i, k)] as usize, hist[at(i, k)]);
                if i < j && nonzero(h) {
                    pairs.push(PairHistory::oriented(input(i), input(j), h));
                }
            }
        }
        pairs.sort_by_key(|p| (p.a, p.b));
        let mut walls = Vec::new();
        for i in 0..n {
            for w in 0..nw {
                let h = whist[i * nw + w];
                if nonzero(h) {
                    walls.push(WallHistory { grain: input(i), wall: w as u32, s_m: h });
                }
            }
        }
        walls.sort_by_key(|h| (h.grain, h.wall));
        let grains = scene
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let g = st[replica][i];
                crate::scenario::Particle { x_m: g.x_m, v_m_s: g.v_m_s, w_rad_s: g.w_rad_s, ..p.clone() }
            })
            .collect();
        let bstates = scene.bodies.iter().zip(&bodies).map(|(sb, gb)| rigid::body_state(sb, gb, self.unit_m)).collect();
        Ok(State {
            materials: scene.materials.clone(),
            grains,
            bodies: bstates,
            pairs,
            walls,
            n_walls: nw,
            info: info.to_string(),
            step: self.step,
            forces: (0..n)
                .map(|i| {
                    let g = st[replica][i];
                    let (f, t) = (g.f_n.map(|x| x as f32), g.tau_n_m.map(|x| x as f32));
                    [f[0], f[1], f[2], t[0], t[1], t[2]]
                })
                .collect(),
            order: self.layout.recorded(replica),
        })
    }

    /// The slots a checkpoint saves: every buffer that changes during a run (all but the
    /// uniform and the series buffer; the tables of the scene are saved too,
    /// so that a resumed run does not depend on rebuilding them the same way).
    fn checkpointed() -> impl Iterator<Item = u32> {
        (0..abi::BUFFER_SLOTS).filter(|&s| s != slot::SIM && s != slot::SERIES).chain(Self::texture_state())
    }

    /// The textures that hold run state without a buffer (force, torque, energy accounts, the
    /// lists' partners and histories):
    /// written by the kernels through their storage views, saved by a checkpoint like the buffers.
    fn texture_state() -> impl Iterator<Item = u32> {
        abi::MIRRORS.iter().filter(|m| m.1.is_some() && m.2.is_none()).map(|m| m.0).chain([slot::T_NBR, slot::S_HIST])
    }

    /// The GPU's state for a checkpoint: (slot, raw bytes) of every checkpointed buffer. The
    /// state must be at a full step (as `advance` leaves it).
    pub fn gpu_state(&self) -> Result<Vec<(u32, Vec<u8>)>> {
        let slots: Vec<u32> = Self::checkpointed().filter(|&s| s < abi::BUFFER_SLOTS).collect();
        let ranges: Vec<(&wgpu::Buffer, u64, u64)> =
            slots.iter().map(|&s| (&self.bufs[s as usize], 0, self.bufs[s as usize].size())).collect();
        let data = self.gpu.read(&ranges)?;
        let mut out: Vec<(u32, Vec<u8>)> = slots.into_iter().zip(data).collect();
        for t in Self::texture_state() {
            let bytes = if t == slot::T_NBR {
                bytemuck::cast_slice(&self.lists.read(self.gpu)?).to_vec()
            } else if t == slot::S_HIST {
                bytemuck::cast_slice(&self.hist.read(self.gpu)?).to_vec()
            } else {
                self.mirror.read(self.gpu, t)?
            };
            out.push((t, bytes));
        }
        Ok(out)
    }

    /// Puts back the state of a checkpoint made by the same scenes: the run continues from time
    /// level `step` as it would have.
    pub fn set_gpu_state(&mut self, step: u64, bufs: &[(u32, Vec<u8>)]) -> Result<()> {
        let want: Vec<u32> = Self::checkpointed().collect();
        let have: Vec<u32> = bufs.iter().map(|b| b.0).collect();
        if want != have {
            bail!("the checkpoint holds buffers {have:?}, this simulation {want:?}: made by another version or scene");
        }
        for (s, bytes) in bufs.iter().filter(|b| b.0 < abi::BUFFER_SLOTS) {
            let b = &self.bufs[*s as usize];
            if b.size() != bytes.len() as u64 {
                bail!(
                    "the checkpoint's buffer `{}` has {} bytes, this simulation's {}: made by another scene",
                    abi::binding(*s).name,
                    bytes.len(),
                    b.size()
                );
            }
            self.gpu.queue.write_buffer(b, 0, bytes);
        }
        self.mirror.refresh(self.gpu, &self.bufs);
        for (t, bytes) in bufs.iter().filter(|b| b.0 >= abi::BUFFER_SLOTS) {
            let put = if *t == slot::T_NBR {
                self.lists.write_bytes(self.gpu, bytes)
            } else if *t == slot::S_HIST {
                self.hist.write_bytes(self.gpu, bytes)
            } else {
                self.mirror.upload(self.gpu, *t, bytes)
            };
            put.map_err(|e| {
                anyhow!("the checkpoint's texture `{}`: {e}: made by another scene", abi::binding(*t).name)
            })?;
        }
        self.step = step;
        self.check_status(&[])?;
        Ok(())
    }

    /// Every mirror texture against its buffer: (texture, texture bytes, buffer bytes).
    pub fn mirror_contents(&self) -> Result<Vec<mirror::MirrorContents>> {
        self.mirror.compare(self.gpu, &self.bufs)
    }

    /// Bytes of GPU memory this simulation allocated, every buffer and texture counted.
    pub fn gpu_bytes(&self) -> u64 {
        self.memory().iter().map(|m| m.1).sum()
    }

    /// Every buffer and texture with its bytes, largest first.
    pub fn memory(&self) -> Vec<(&'static str, u64)> {
        let mut m: Vec<(&'static str, u64)> =
            self.bufs.iter().enumerate().map(|(s, b)| (abi::binding(s as u32).name, b.size())).collect();
        m.extend(self.mirror.sizes());
        m.push(("nbr", self.lists.bytes()));
        m.push(("hist", self.hist.bytes()));
        m.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        m
    }

    /// Time of each pass of the step, measured with timestamp queries around each dispatch
    /// (each in its own compute pass), summed over `steps` steps that advance the state (no
    /// samples) and divided by `steps`. `None` when the adapter has no timestamp queries.
    pub fn profile(&mut self, steps: u64) -> Result<Option<Vec<(&'static str, f64)>>> {
        if !self.gpu.timestamps {
            return Ok(None);
        }
        let per_submit = 256u64;
        // two timestamps per pass: every pass of a step, and the split halves at the ends
        let queries = 2 * step::STEP.len() as u32 * (per_submit as u32 + 2);
        let set = self.gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("profile"),
            ty: wgpu::QueryType::Timestamp,
            count: queries,
        });
        let resolve = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("profile-resolve"),
            size: queries as u64 * 8,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let period_s = self.gpu.queue.get_timestamp_period() as f64 * 1e-9;
        let labels: Vec<Pass> = step::plan(self.n_bodies > 0, self.n_walls > 0);
        let mut total = vec![0.0f64; labels.len()];
        let mut done = 0;
        while done < steps {
            let n = per_submit.min(steps - done);
            let plan = self.plan_steps(self.step, self.step + n, &[]);
            let mut enc = self.gpu.device.create_command_encoder(&Default::default());
            for (q, (p, imm)) in plan.iter().enumerate() {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(p.label()),
                    timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                        query_set: &set,
                        beginning_of_pass_write_index: Some(2 * q as u32),
                        end_of_pass_write_index: Some(2 * q as u32 + 1),
                    }),
                });
                self.encode(&mut pass, *p, imm);
            }
            let used = 2 * plan.len() as u32;
            enc.resolve_query_set(&set, 0..used, &resolve, 0);
            self.gpu.queue.submit(Some(enc.finish()));
            self.step += n;
            let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&self.gpu.read(&[(&resolve, 0, used as u64 * 8)])?[0]);
            for ((p, _), t) in plan.iter().zip(ticks.chunks(2)) {
                let k = labels.iter().position(|l| l == p).expect("a pass of the step");
                total[k] += t[1].saturating_sub(t[0]) as f64 * period_s;
            }
            self.check_status(&[])?;
            done += n;
        }
        Ok(Some(labels.iter().zip(total).map(|(p, t)| (p.label(), t / steps as f64)).collect()))
    }

    /// Seconds per evaluation of one pass on the current state, repeated `reps` times in one
    /// submission without advancing or updating histories (a microbenchmark of a kernel).
    pub fn time_pass(&mut self, p: Pass, reps: u32) -> Result<f64> {
        let imm = self.imm(self.step, 0);
        self.submit("warm", |sim, pass| sim.encode(pass, p, &imm));
        self.check_status(&[])?;
        let t = std::time::Instant::now();
        self.submit("time", |sim, pass| {
            for _ in 0..reps {
                sim.encode(pass, p, &imm);
            }
        });
        self.check_status(&[])?;
        Ok(t.elapsed().as_secs_f64() / reps as f64)
    }

    /// The neighbour-list length of every sphere of every replica, in input order (diagnostics and tests).
    pub fn neighbor_counts(&self) -> Result<Vec<u32>> {
        let bytes = (self.n * self.replicas * 4) as u64;
        let d = self.gpu.read(&[(&self.bufs[slot::NBR_COUNT as usize], 0, bytes)])?;
        let c: Vec<u32> = bytemuck::pod_collect_to_vec(&d[0]);
        Ok(c.chunks(self.n.max(1)).enumerate().flat_map(|(r, v)| self.layout.to_input(r, v)).collect())
    }

    /// Radius (m), mass (kg; a member's share of its body) and material of every sphere of every
    /// replica, as the GPU holds them, in input order.
    pub fn sphere_props(&self) -> Result<Vec<Vec<(f64, f64, usize)>>> {
        let fr: Vec<f32> = bytemuck::pod_collect_to_vec(&self.mirror.read(self.gpu, slot::T_POS_FRAC)?);
        let pr = self.mirror.read(self.gpu, slot::T_PROPS)?;
        let pr: Vec<f32> = bytemuck::pod_collect_to_vec(&pr);
        let mut out = vec![Vec::with_capacity(self.n); self.replicas];
        for g in 0..self.n * self.replicas {
            out[g / self.n].push((fr[4 * g + 3] as f64, pr[4 * g] as f64, pr[4 * g + 3].to_bits() as usize));
        }
        Ok(out.iter().enumerate().map(|(r, v)| self.layout.to_input(r, v)).collect())
    }

    /// Per replica and sphere: 0 for a free grain, b + 1 for a member of body b (LAMMPS's `mol`).
    pub fn molecule_ids(&self) -> Vec<Vec<u64>> {
        let mut v = vec![0u64; self.n_grains];
        for (b, &count) in self.body_sizes.iter().enumerate() {
            v.extend(std::iter::repeat_n(b as u64 + 1, count));
        }
        vec![v; self.replicas]
    }

    /// Reads the whole state of every replica, in input order (for dumps, tests and diagnostics only).
    pub fn read_state(&self) -> Result<Vec<Vec<GrainState>>> {
        let idx = [slot::T_POS_FRAC, slot::T_POS_INT, slot::T_VEL, slot::T_OMEGA, slot::T_FORCE, slot::T_TORQUE];
        let d: Vec<Vec<u8>> = idx.iter().map(|&t| self.mirror.read(self.gpu, t)).collect::<Result<_>>()?;
        let f: Vec<Vec<f32>> = d.iter().map(|x| bytemuck::pod_collect_to_vec(x)).collect();
        let mut out = vec![Vec::with_capacity(self.n); self.replicas];
        for g in 0..self.n * self.replicas {
            let v3 = |a: &[f32]| [a[4 * g] as f64, a[4 * g + 1] as f64, a[4 * g + 2] as f64];
            let x = [0, 1, 2].map(|a| join(f[1][4 * g + a].to_bits() as i32, f[0][4 * g + a], self.unit_m));
            out[g / self.n].push(GrainState {
                x_m: x,
                v_m_s: v3(&f[2]),
                w_rad_s: v3(&f[3]),
                f_n: v3(&f[4]),
                tau_n_m: v3(&f[5]),
            });
        }
        Ok(out.iter().enumerate().map(|(r, v)| self.layout.to_input(r, v)).collect())
    }
}
