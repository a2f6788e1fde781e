//! The simulation on the GPU: buffers for R replicas of N grains, the step as a list of
//! labelled passes, chunked submission, sampled observables and run-health checks.
//!
//! One step (positions at level n -> n+1), as recorded by [`Simulation::encode_step`]:
//!   integrate.first_half -> neighbor.grid_bin (returns at once unless a rebuild is due)
//!   -> [indirect, zero-sized unless rebuilding] neighbor.build -> neighbor.commit
//!   -> contact.pair_forces (grain-grain, then the walls of walls.wgsl for the same grain)
//!   -> integrate.second_half -> observe.reduce (only on sample steps)
//! Dispatches, not arithmetic, dominate small scenes on a CPU adapter (~40 us each on
//! lavapipe), hence the fusions.
//! The host never reads the state inside this loop; it reads the status words and the sampled
//! records once per submission.

pub mod layout;

use anyhow::{anyhow, bail, Result};
use bytemuck::cast_slice;

use crate::gpu::kernels::{self, b, Kernel, Specialisation, WG};
use crate::gpu::Gpu;
use crate::observe::{self, Sample};
use crate::scenario::{Dof, Positions, Scene, WallKind};
use crate::state::State;
use layout::*;

/// Steps recorded per submission (bounded to keep command buffers small and errors prompt).
pub const STEPS_PER_SUBMIT: u64 = 512;
/// Sample records the series buffer holds per submission.
pub const SAMPLES_PER_SUBMIT: u64 = 512;

/// State of one grain read back from the GPU (positions as the f64 value of hi + lo).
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
    pub max_cell_seen: u32,
}

struct Grid {
    lo: [f64; 3],
    dims: [u32; 3],
    cell_m: f64,
    cell_cap: u32,
}

fn plan_grid(s: &Scene) -> Grid {
    let mut cell = 2.0 * s.r_max() + s.skin_m;
    let ext: Vec<f64> = (0..3).map(|a| s.domain_hi_m[a] - s.domain_lo_m[a]).collect();
    let mut cap = s.cell_capacity;
    // keep the grid within 2^22 cells per replica: coarser cells for sparse, huge domains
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

pub struct Simulation<'g> {
    gpu: &'g Gpu,
    pub spec: Specialisation,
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
    ids: Vec<Vec<u64>>,
    bufs: Vec<wgpu::Buffer>,
    kernels: Vec<(Kernel, wgpu::BindGroup)>,
    force_rebuild: bool,
    series_len: u64,
    pub counters: Counters,
}

fn k_index(name: &str) -> usize {
    kernels::ALL.iter().position(|k| k.name == name).expect("kernel name")
}

impl<'g> Simulation<'g> {
    /// Sets up every scene as one replica; all must share one shape (N, materials, walls,
    /// effects, dt, domain). Forces of the initial state are computed before returning.
    pub fn new(gpu: &'g Gpu, scenes: &[Scene]) -> Result<Self> {
        let s0 = scenes.first().ok_or_else(|| anyhow!("no scene"))?;
        for (k, s) in scenes.iter().enumerate().skip(1) {
            let same = s.particles.len() == s0.particles.len()
                && s.bodies.len() == s0.bodies.len()
                && s.bodies.iter().zip(&s0.bodies).all(|(a, b)| a.members.len() == b.members.len() && a.dof == b.dof)
                && s.n_types() == s0.n_types()
                && s.walls.len() == s0.walls.len()
                && s.effects == s0.effects
                && s.dt_s == s0.dt_s
                && s.positions == s0.positions
                && s.domain_lo_m == s0.domain_lo_m
                && s.domain_hi_m == s0.domain_hi_m
                && s.skin_m == s0.skin_m
                && s.tracers.len() == s0.tracers.len();
            if !same {
                bail!("replica {k} ({}) does not have the shape of replica 0 ({}): N, materials, walls, effects, dt, domain and skin must match", s.source, s0.source);
            }
        }
        let n_grains = s0.particles.len();
        let n = n_grains + s0.n_members();
        let nb = s0.bodies.len();
        let r = scenes.len();
        let t = s0.n_types();
        let nw = s0.walls.len();
        let grid = plan_grid(s0);
        let max_nbr = scenes.iter().map(|s| s.max_neighbors).max().unwrap();
        let spec = Specialisation {
            rotation: s0.effects.rotation,
            friction: s0.effects.friction,
            gravity: s0.effects.gravity,
            compensated: s0.positions == Positions::Compensated,
            n_per_replica: n as u32,
            n_replicas: r as u32,
            n_types: t as u32,
            n_walls: nw as u32,
            n_bodies: nb as u32,
            n_tracers: s0.tracers.len() as u32,
            max_nbr,
            cell_cap: grid.cell_cap,
        };
        let total = n * r;
        if total.div_ceil(WG as usize) > gpu.limits.max_compute_workgroups_per_dimension as usize {
            bail!("{total} grains in all replicas exceed one dispatch ({} workgroups of {WG})", gpu.limits.max_compute_workgroups_per_dimension);
        }

        // per-grain arrays
        let unit_m = position_unit(s0.domain_lo_m, s0.domain_hi_m);
        let mut pos_frac = Vec::with_capacity(total);
        let mut pos_int = Vec::with_capacity(total);
        let mut vel = Vec::with_capacity(total);
        let mut omega = Vec::with_capacity(total);
        let mut props = Vec::with_capacity(total);
        let mut ids = Vec::new();
        let mut body_of: Vec<u32> = Vec::with_capacity(total);
        let mut local: Vec<[f32; 4]> = Vec::with_capacity(total);
        let mut bodies_gpu: Vec<Body> = Vec::with_capacity(r * nb);
        for s in scenes {
            let mut rid: Vec<u64> = s.particles.iter().map(|p| p.id).collect();
            let id0 = rid.iter().copied().max().unwrap_or(0);
            for p in &s.particles {
                body_of.push(NO_BODY);
                local.push([0.0; 4]);
                let (qi, fr) = split_position(p.x_m, unit_m, spec.compensated);
                pos_frac.push([fr[0], fr[1], fr[2], p.radius_m as f32]);
                pos_int.push([qi[0], qi[1], qi[2], 0]);
                vel.push(p.v_m_s.map(|x| x as f32).iter().copied().chain([0.0]).collect::<Vec<f32>>());
                let w = if spec.rotation { p.w_rad_s } else { [0.0; 3] };
                omega.push(w.map(|x| x as f32).iter().copied().chain([0.0]).collect::<Vec<f32>>());
                let inv_i = if spec.rotation { 1.0 / (0.4 * p.mass_kg * p.radius_m * p.radius_m) } else { 0.0 };
                props.push([p.mass_kg as f32, p.mass_kg as f32, inv_i as f32, f32::from_bits(p.material as u32)]);
            }
            // members follow the grains: ids continue after the largest grain id
            let mut first = n_grains as u32;
            for (bi, b) in s.bodies.iter().enumerate() {
                // a restored body continues its motion
                let rs = s.restart.as_ref().map(|st| st.bodies[bi].clone());
                let center = rs.as_ref().map(|x| x.center_m).unwrap_or(b.center_m);
                let (ci, cf) = split_position(center, unit_m, spec.compensated);
                let (vzi, vzf) = split_scalar(rs.as_ref().map(|x| x.vz_m_s).unwrap_or(0.0), VZ_UNIT);
                let (wi, wf) = split_scalar(rs.as_ref().map(|x| x.omega_rad_s).unwrap_or(0.0), OMEGA_UNIT);
                let (at, af) = rs.as_ref().map(|x| (x.angle_turns, x.angle_frac_turns as f32)).unwrap_or((0, 0.0));
                let angle = 2.0 * std::f64::consts::PI * (at as f64 / 4294967296.0 + af as f64);
                bodies_gpu.push(Body {
                    pos_int: [ci[0], ci[1], ci[2], 0], pos_frac: [cf[0], cf[1], cf[2], 0.0], force: [0.0; 4],
                    mass_kg: b.mass_kg as f32, inertia_kg_m2: b.inertia_kg_m2 as f32, drive_torque_n_m: b.torque_n_m as f32,
                    vz_int: vzi, vz_frac: vzf, omega_int: wi, omega_frac: wf, angle_turns: at, angle_frac_turns: af,
                    dof: match b.dof { Dof::TranslateZ => DOF_Z, Dof::RotateZ => DOF_RZ, Dof::Fixed => 0 },
                    first, count: b.members.len() as u32, drive_work_j: 0.0, _pad: [0; 7],
                });
                first += b.members.len() as u32;
                for (off, rad) in &b.members {
                    let off32 = off.map(|x| x as f32);
                    // the member starts where place_member will put it: centre + rotated f32 offset
                    let (c, sn) = if b.dof == Dof::RotateZ { (angle.cos(), angle.sin()) } else { (1.0, 0.0) };
                    let o = [off32[0] as f64, off32[1] as f64, off32[2] as f64];
                    let rot = [c * o[0] - sn * o[1], sn * o[0] + c * o[1], o[2]];
                    let x = [0, 1, 2].map(|a| center[a] + rot[a]);
                    let (qi, fr) = split_position(x, unit_m, spec.compensated);
                    pos_frac.push([fr[0], fr[1], fr[2], *rad as f32]);
                    pos_int.push([qi[0], qi[1], qi[2], 0]);
                    vel.push(vec![0.0; 4]);
                    omega.push(vec![0.0; 4]);
                    let share = b.mass_kg / b.members.len() as f64;
                    props.push([share as f32, b.mass_kg as f32, 0.0, f32::from_bits(b.material as u32)]);
                    body_of.push(bi as u32);
                    local.push([off32[0], off32[1], off32[2], 0.0]);
                    rid.push(id0 + (rid.len() - n_grains) as u64 + 1);
                }
            }
            ids.push(rid);
        }
        let vel: Vec<f32> = vel.concat();
        let omega: Vec<f32> = omega.concat();

        let mut pairs = Vec::with_capacity(r * t * t);
        let mut reps = Vec::with_capacity(r);
        let mut walls = Vec::with_capacity(r * nw);
        for s in scenes {
            for pc in &s.pairs {
                pairs.push(PairParams { k_n: pc.k_n as f32, k_t: pc.k_t as f32, gamma_n: pc.gamma_n as f32, gamma_t: pc.gamma_t as f32, mu: pc.mu as f32, _pad: [0.0; 3] });
            }
            let g = s.gravity_m_s2.map(|x| x as f32);
            reps.push(ReplicaParams { gravity: [g[0], g[1], g[2], 0.0] });
            for w in &s.walls {
                let (amp, omega_w, ph, axis) = match &w.motion {
                    Some(m) => (m.amplitude_m, 2.0 * std::f64::consts::PI * m.frequency_hz, DrivePhase::new(m.frequency_hz, m.phase_rad, s.dt_s), m.axis),
                    None => (0.0, 0.0, DrivePhase { phase0: 0, phase_inc: 0 }, [0.0, 0.0, 1.0]),
                };
                let v4 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32, 0.0];
                let (pi, pf) = split_position(w.point_m, unit_m, spec.compensated);
                walls.push(Wall {
                    point_int: [pi[0], pi[1], pi[2], 0],
                    point: [pf[0], pf[1], pf[2], 0.0],
                    shape: match w.kind {
                        WallKind::Plane => [0.0; 4],
                        WallKind::Cylinder { radius_m } => [radius_m as f32, 0.0, 0.0, 0.0],
                        WallKind::Cone { slope_rad, apex_up } => [slope_rad.sin() as f32, slope_rad.cos() as f32, if apex_up { 1.0 } else { -1.0 }, 0.0],
                    }, normal: v4(w.normal), axis: v4(axis), kind: match w.kind { WallKind::Plane => 0, WallKind::Cylinder { .. } => 1, WallKind::Cone { .. } => 2 }, material: w.material as u32,
                    phase0: ph.phase0, phase_inc: ph.phase_inc, amplitude_m: amp as f32, omega_rad_s: omega_w as f32, _pad: [0.0; 2],
                });
            }
        }

        let f4 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32, 0.0];
        let cells = grid.dims.iter().product::<u32>();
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
            _pad: [0.0; 3],
        };
        let total_u = total as u64;
        let v4b = 16u64;
        let nbr_slots = total_u * max_nbr as u64;
        let wall_slots = total_u * nw as u64;
        let cell_slots = cells as u64 * r as u64;
        let stride = observe::stride(nw, nb, s0.tracers.len()) as u64;
        let series_len = SAMPLES_PER_SUBMIT * r as u64 * stride;
        let mut status = vec![0u32; STATUS_WORDS];
        status[ST_FIRST_BAD] = u32::MAX;
        status[ST_BAD_STEP] = u32::MAX;

        let mut bufs: Vec<Option<wgpu::Buffer>> = (0..b::COUNT).map(|_| None).collect();
        let uniform = {
            use wgpu::util::DeviceExt;
            gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("sim"), contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        bufs[b::SIM as usize] = Some(uniform);
        let mut put = |i: u32, buf: wgpu::Buffer| bufs[i as usize] = Some(buf);
        put(b::POS_FRAC, gpu.storage("pos_frac", cast_slice(&pos_frac)));
        put(b::POS_INT, gpu.storage("pos_int", cast_slice(&pos_int)));
        put(b::VEL, gpu.storage("vel", cast_slice(&vel)));
        put(b::OMEGA, gpu.storage("omega", cast_slice(&omega)));
        put(b::PROPS, gpu.storage("props", cast_slice(&props)));
        put(b::FORCE, gpu.storage_zeroed("force", total_u * v4b));
        put(b::TORQUE, gpu.storage_zeroed("torque", total_u * v4b));
        put(b::X_BUILD, gpu.storage_zeroed("x_build", total_u * v4b));
        put(b::PAIR_OBS, gpu.storage_zeroed("pair_obs", total_u * v4b));
        put(b::WALL_OBS, gpu.storage_zeroed("wall_obs", wall_slots * v4b));
        // a restored state's contact histories enter as the "old" neighbour lists: the first
        // build carries them over by partner id like any rebuild
        let (nbr0, cnt0, hist0, whist0) = restored_histories(scenes, n, max_nbr as usize, nw)?;
        put(b::NBR, gpu.storage("nbr", cast_slice(&nbr0)));
        put(b::NBR_COUNT, gpu.storage("nbr_count", cast_slice(&cnt0)));
        put(b::HIST, gpu.storage("hist", cast_slice(&hist0)));
        put(b::NBR_TMP, gpu.storage_zeroed("nbr_tmp", nbr_slots * 4));
        put(b::NBR_COUNT_TMP, gpu.storage_zeroed("nbr_count_tmp", total_u * 4));
        put(b::HIST_TMP, gpu.storage_zeroed("hist_tmp", nbr_slots * v4b));
        put(b::WALL_HIST, gpu.storage("wall_hist", cast_slice(&whist0)));
        let _ = wall_slots;
        put(b::CELL_COUNT, gpu.storage_zeroed("cell_count", cell_slots * 4));
        put(b::CELL_ITEMS, gpu.storage_zeroed("cell_items", cell_slots * grid.cell_cap as u64 * 4));
        put(b::PAIRS, gpu.storage("pairs", cast_slice(&pairs)));
        put(b::WALLS, gpu.storage("walls", cast_slice(&walls)));
        put(b::REPLICAS, gpu.storage("replicas", cast_slice(&reps)));
        put(b::STATUS, gpu.storage("status", cast_slice(&status)));
        put(b::INDIRECT, gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("indirect"), size: 32,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }));
        put(b::SERIES, gpu.storage_zeroed("series", series_len * 4));
        put(b::BODY_OF, gpu.storage("body_of", cast_slice(&body_of)));
        put(b::LOCAL, gpu.storage("local", cast_slice(&local)));
        put(b::BODIES, gpu.storage("bodies", cast_slice(&bodies_gpu)));
        put(b::WORK, gpu.storage_zeroed("work", total_u * v4b));
        let tracers: Vec<u32> = scenes.iter().flat_map(|s| s.tracers.iter().copied()).collect();
        put(b::TRACERS, gpu.storage("tracers", cast_slice(&tracers)));
        let bufs: Vec<wgpu::Buffer> = bufs.into_iter().map(|b| b.unwrap()).collect();
        for (i, bf) in bufs.iter().enumerate() {
            if bf.size() > gpu.limits.max_storage_buffer_binding_size as u64 {
                bail!("buffer {} needs {} bytes, over this adapter's binding limit of {} bytes: use fewer grains or replicas per run",
                    format!("binding {i}"), bf.size(), gpu.limits.max_storage_buffer_binding_size);
            }
        }

        let mut ks = Vec::new();
        for def in kernels::ALL {
            let k = kernels::build(gpu, def, &spec)?;
            let entries: Vec<wgpu::BindGroupEntry> =
                def.bindings.iter().map(|&bi| wgpu::BindGroupEntry { binding: bi, resource: bufs[bi as usize].as_entire_binding() }).collect();
            let bg = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(def.name), layout: &k.layout, entries: &entries });
            ks.push((k, bg));
        }
        gpu.check("pipeline setup")?;

        let mut sim = Simulation {
            gpu, spec, n, replicas: r, n_walls: nw, n_grains, n_bodies: nb, dt_s: s0.dt_s, unit_m, step: 0, ids, bufs, kernels: ks,
            force_rebuild: s0.rebuild_every_step, series_len, counters: Counters::default(),
        };
        sim.prime()?;
        Ok(sim)
    }

    /// Labels of the passes one ordinary step records, in order (no sample).
    pub fn step_plan(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.n_bodies > 0 {
            v.push("rigid.body_first_half");
        }
        v.extend(["integrate.first_half", "neighbor.grid_bin", "neighbor.build", "neighbor.commit", "contact.pair_forces"]);
        if self.n_bodies > 0 {
            v.push("rigid.body_reduce");
        }
        v.push("integrate.second_half");
        v
    }

    pub fn ids(&self, replica: usize) -> &[u64] {
        &self.ids[replica]
    }

    fn dispatch(&self, pass: &mut wgpu::ComputePass, name: &str, imm: &Immediates, groups: u32) {
        let (k, bg) = &self.kernels[k_index(name)];
        pass.set_pipeline(&k.pipeline);
        pass.set_bind_group(0, bg, &[]);
        pass.set_immediates(0, bytemuck::bytes_of(imm));
        pass.dispatch_workgroups(groups, 1, 1);
    }

    fn dispatch_indirect(&self, pass: &mut wgpu::ComputePass, name: &str, imm: &Immediates, offset: u64) {
        let (k, bg) = &self.kernels[k_index(name)];
        pass.set_pipeline(&k.pipeline);
        pass.set_bind_group(0, bg, &[]);
        pass.set_immediates(0, bytemuck::bytes_of(imm));
        pass.dispatch_workgroups_indirect(&self.bufs[b::INDIRECT as usize], offset);
    }

    fn grain_groups(&self) -> u32 {
        ((self.n * self.replicas) as u32).div_ceil(WG)
    }

    fn encode_rebuild_and_forces(&self, pass: &mut wgpu::ComputePass, imm: &Immediates) {
        self.dispatch(pass, "neighbor.grid_bin", imm, self.grain_groups());
        self.dispatch_indirect(pass, "neighbor.build", imm, 0);
        self.dispatch_indirect(pass, "neighbor.commit", imm, 12);
        self.dispatch(pass, "contact.pair_forces", imm, self.grain_groups());
        if self.n_bodies > 0 {
            self.dispatch(pass, "rigid.body_reduce", imm, (self.replicas * self.n_bodies) as u32);
        }
    }

    /// Records the step from time level `step` to `step + 1`.
    fn encode_step(&self, pass: &mut wgpu::ComputePass, step: u64, sample: Option<u32>) {
        let imm = Immediates { step: (step + 1) as u32, sample: sample.unwrap_or(0), force_rebuild: self.force_rebuild as u32, update_history: 1 };
        if self.n_bodies > 0 {
            self.dispatch(pass, "rigid.body_first_half", &imm, ((self.replicas * self.n_bodies) as u32).div_ceil(WG));
        }
        self.dispatch(pass, "integrate.first_half", &imm, self.grain_groups());
        self.encode_rebuild_and_forces(pass, &imm);
        self.dispatch(pass, "integrate.second_half", &imm, self.grain_groups());
        if sample.is_some() {
            self.dispatch(pass, "observe.reduce", &imm, self.replicas as u32);
        }
    }

    /// Forces of the current state without advancing it or its history (LAMMPS setup).
    fn prime(&mut self) -> Result<()> {
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("prime"), timestamp_writes: None });
            let imm = Immediates { step: self.step as u32, sample: 0, force_rebuild: 1, update_history: 0 };
            self.encode_rebuild_and_forces(&mut pass, &imm);
        }
        self.gpu.queue.submit(Some(enc.finish()));
        self.check_status(&[])?;
        Ok(())
    }

    /// Samples the current state (time level `self.step`) without advancing.
    pub fn sample_now(&mut self) -> Result<Vec<Sample>> {
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("sample"), timestamp_writes: None });
            let imm = Immediates { step: self.step as u32, sample: 0, force_rebuild: 0, update_history: 0 };
            self.dispatch(&mut pass, "observe.reduce", &imm, self.replicas as u32);
        }
        self.gpu.queue.submit(Some(enc.finish()));
        let mut out = self.check_status(&[self.step])?;
        Ok(out.iter_mut().map(|v| v.pop().unwrap()).collect())
    }

    /// Advances `steps` steps, sampling after every step whose new time level is a multiple of
    /// `sample_every`. Returns the samples of each replica.
    pub fn advance(&mut self, steps: u64, sample_every: u64) -> Result<Vec<Vec<Sample>>> {
        let mut out: Vec<Vec<Sample>> = vec![Vec::new(); self.replicas];
        let end = self.step + steps;
        if end > u32::MAX as u64 {
            bail!("a run is limited to {} steps", u32::MAX);
        }
        while self.step < end {
            let chunk_end = (self.step + STEPS_PER_SUBMIT).min(end);
            let mut sampled = Vec::new();
            let mut enc = self.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
                let mut s = self.step;
                while s < chunk_end {
                    let lvl = s + 1;
                    let sample = if lvl % sample_every == 0 && (sampled.len() as u64) < SAMPLES_PER_SUBMIT {
                        sampled.push(lvl);
                        Some(sampled.len() as u32 - 1)
                    } else {
                        None
                    };
                    self.encode_step(&mut pass, s, sample);
                    s += 1;
                }
            }
            self.gpu.queue.submit(Some(enc.finish()));
            let prev = self.step;
            self.step = chunk_end;
            let got = self.check_status(&sampled).map_err(|e| e.context(format!("in steps {prev}..{chunk_end}")))?;
            for (r, v) in got.into_iter().enumerate() {
                out[r].extend(v);
            }
        }
        Ok(out)
    }

    /// Reads the status words (and the sampled records of `levels`); turns any raised flag into
    /// an error that says what happened, where and when.
    fn check_status(&mut self, levels: &[u64]) -> Result<Vec<Vec<Sample>>> {
        let stride = observe::stride(self.n_walls, self.n_bodies, self.spec.n_tracers as usize) as u64;
        let rec = levels.len() as u64 * self.replicas as u64 * stride;
        debug_assert!(rec <= self.series_len);
        let data = self.gpu.read(&[(&self.bufs[b::STATUS as usize], 0, (STATUS_WORDS * 4) as u64), (&self.bufs[b::SERIES as usize], 0, rec * 4)])?;
        let st: Vec<u32> = bytemuck::pod_collect_to_vec(&data[0]);
        let st = &st[..];
        self.counters.rebuilds = st[ST_N_REBUILDS];
        self.counters.max_neighbors_seen = st[ST_MAX_NBR_SEEN];
        self.counters.max_cell_seen = st[ST_MAX_CELL_SEEN];
        if st[ST_FLAGS] != 0 {
            return Err(self.diagnose(st));
        }
        let vals: Vec<f32> = bytemuck::pod_collect_to_vec(&data[1]);
        let mut out = vec![Vec::with_capacity(levels.len()); self.replicas];
        for (k, &lvl) in levels.iter().enumerate() {
            for (r, o) in out.iter_mut().enumerate() {
                let off = ((k * self.replicas + r) as u64 * stride) as usize;
                o.push(Sample { step: lvl, t_s: lvl as f64 * self.dt_s, values: vals[off..off + stride as usize].iter().map(|&x| x as f64).collect() });
            }
        }
        Ok(out)
    }

    fn diagnose(&self, st: &[u32]) -> anyhow::Error {
        let flags = st[ST_FLAGS];
        let g = st[ST_FIRST_BAD] as usize;
        let (r, i) = (g / self.n.max(1), g % self.n.max(1));
        let id = self.ids.get(r).and_then(|v| v.get(i)).copied().unwrap_or(0);
        let at = format!("grain id {id} (replica {r}) at step {}", st[ST_BAD_STEP]);
        let state = self.read_state().ok().and_then(|s| s.get(r).and_then(|v| v.get(i)).copied());
        let where_ = state.map(|s| format!(" (now x = {:?} m, v = {:?} m/s)", s.x_m, s.v_m_s)).unwrap_or_default();
        let mut why = Vec::new();
        if flags & FLAG_DOMAIN != 0 {
            let nan = state.map(|s| s.x_m.iter().chain(&s.v_m_s).any(|x| !x.is_finite())).unwrap_or(false);
            why.push(if nan { "a position or velocity became NaN/inf (unstable: reduce run.dt_s)".to_string() }
                     else { "a grain left the domain (container breached or unstable run; check walls, domain and run.dt_s)".to_string() });
        }
        if flags & FLAG_OVERLAP != 0 {
            why.push(format!("an overlap exceeded run.max_overlap_ratio of the smaller radius (too soft, too fast, or dt too large)"));
        }
        if flags & FLAG_NBR_OVERFLOW != 0 {
            why.push(format!("a neighbour list needed {} entries, over its capacity {} (raise run.max_neighbors)", st[ST_MAX_NBR_SEEN], self.spec.max_nbr));
        }
        if flags & FLAG_CELL_OVERFLOW != 0 {
            why.push(format!("a grid cell held {} grains, over its capacity {} (raise run.cell_capacity)", st[ST_MAX_CELL_SEEN], self.spec.cell_cap));
        }
        anyhow!("run stopped: {}; first seen on {at}{where_}", why.join("; "))
    }

    /// The state of one replica as a [`State`] (grains, bodies, contact histories).
    pub fn snapshot(&self, scene: &Scene, replica: usize, info: &str) -> Result<State> {
        let st = self.read_state()?;
        let n = self.n;
        let base = replica * n;
        let m = self.spec.max_nbr as usize;
        let nw = self.n_walls;
        let words = |i: u32, count: usize, stride: usize| (&self.bufs[i as usize], (base * stride * 4) as u64, (count * stride * 4) as u64);
        let d = self.gpu.read(&[
            words(b::NBR, n * m, 1),
            words(b::NBR_COUNT, n, 1),
            words(b::HIST, n * m, 4),
            words(b::WALL_HIST, n * nw, 4),
            (&self.bufs[b::BODIES as usize], (replica * self.n_bodies * 128) as u64, (self.n_bodies * 128) as u64),
        ])?;
        let nbr: Vec<u32> = bytemuck::pod_collect_to_vec(&d[0]);
        let cnt: Vec<u32> = bytemuck::pod_collect_to_vec(&d[1]);
        let hist: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&d[2]);
        let whist: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&d[3]);
        let bodies: Vec<Body> = bytemuck::pod_collect_to_vec(&d[4]);
        let mut pairs = Vec::new();
        for i in 0..n {
            for k in 0..cnt[i] as usize {
                let j = nbr[i * m + k] as usize;
                let h = hist[i * m + k];
                if i < j && (h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0) {
                    pairs.push(crate::state::PairHistory { a: i as u32, b: j as u32, s_m: [h[0], h[1], h[2]] });
                }
            }
        }
        let mut walls = Vec::new();
        for i in 0..n {
            for w in 0..nw {
                let h = whist[i * nw + w];
                if h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0 {
                    walls.push(crate::state::WallHistory { grain: i as u32, wall: w as u32, s_m: [h[0], h[1], h[2]] });
                }
            }
        }
        let grains = scene.particles.iter().enumerate().map(|(i, p)| {
            let g = st[replica][i];
            crate::scenario::Particle { x_m: g.x_m, v_m_s: g.v_m_s, w_rad_s: g.w_rad_s, ..p.clone() }
        }).collect();
        let bstates = scene.bodies.iter().zip(&bodies).map(|(sb, gb)| crate::state::BodyState {
            name: sb.name.clone(),
            members: sb.members.len(),
            center_m: [0, 1, 2].map(|a| gb.pos_int[a] as f64 * self.unit_m + gb.pos_frac[a] as f64),
            vz_m_s: gb.vz_int as f64 * VZ_UNIT + gb.vz_frac as f64,
            omega_rad_s: gb.omega_int as f64 * OMEGA_UNIT + gb.omega_frac as f64,
            angle_turns: gb.angle_turns,
            angle_frac_turns: gb.angle_frac_turns as f64,
        }).collect();
        let _ = base;
        Ok(State { materials: scene.materials.clone(), grains, bodies: bstates, pairs, walls, n_walls: nw, info: info.to_string() })
    }

    /// Reads the whole state of every replica (for dumps, tests and diagnostics only).
    pub fn read_state(&self) -> Result<Vec<Vec<GrainState>>> {
        let bytes = (self.n * self.replicas * 16) as u64;
        let idx = [b::POS_FRAC, b::POS_INT, b::VEL, b::OMEGA, b::FORCE, b::TORQUE];
        let ranges: Vec<(&wgpu::Buffer, u64, u64)> = idx.iter().map(|&i| (&self.bufs[i as usize], 0, bytes)).collect();
        let d = self.gpu.read(&ranges)?;
        let f: Vec<Vec<f32>> = d.iter().map(|x| bytemuck::pod_collect_to_vec(x)).collect();
        let mut out = vec![Vec::with_capacity(self.n); self.replicas];
        for g in 0..self.n * self.replicas {
            let v3 = |a: &[f32]| [a[4 * g] as f64, a[4 * g + 1] as f64, a[4 * g + 2] as f64];
            let fr = v3(&f[0]);
            let qi: [i32; 3] = [0, 1, 2].map(|a| f[1][4 * g + a].to_bits() as i32);
            let x = [0, 1, 2].map(|a| qi[a] as f64 * self.unit_m + fr[a]);
            out[g / self.n].push(GrainState {
                x_m: x,
                v_m_s: v3(&f[2]),
                w_rad_s: v3(&f[3]),
                f_n: v3(&f[4]),
                tau_n_m: v3(&f[5]),
            });
        }
        Ok(out)
    }
}


/// A scalar as integer units + f32 remainder.
fn split_scalar(x: f64, unit: f64) -> (i32, f32) {
    let q = (x / unit).round();
    (q as i32, (x - q * unit) as f32)
}

type Histories = (Vec<u32>, Vec<u32>, Vec<[f32; 4]>, Vec<[f32; 4]>);

/// Initial neighbour lists (sorted by partner) and wall histories from the scenes' restored states.
fn restored_histories(scenes: &[Scene], n: usize, max_nbr: usize, n_walls: usize) -> Result<Histories> {
    let r = scenes.len();
    let mut nbr = vec![0u32; r * n * max_nbr];
    let mut cnt = vec![0u32; r * n];
    let mut hist = vec![[0f32; 4]; r * n * max_nbr];
    let mut whist = vec![[0f32; 4]; r * n * n_walls];
    for (ri, s) in scenes.iter().enumerate() {
        let Some(st) = &s.restart else { continue };
        let mut lists: Vec<Vec<(u32, [f32; 3])>> = vec![Vec::new(); n];
        for p in &st.pairs {
            let (a, b) = (p.a as usize, p.b as usize);
            if a >= n || b >= n {
                bail!("restored contact ({a}, {b}) is outside the {n} spheres of the scene");
            }
            lists[a].push((p.b, p.s_m));
            lists[b].push((p.a, p.s_m));
        }
        for (i, l) in lists.iter_mut().enumerate() {
            l.sort_by_key(|e| e.0);
            if l.len() > max_nbr {
                bail!("restored sphere {i} has {} contacts, over run.max_neighbors = {max_nbr}", l.len());
            }
            let g = ri * n + i;
            cnt[g] = l.len() as u32;
            for (k, (j, sv)) in l.iter().enumerate() {
                nbr[g * max_nbr + k] = *j;
                hist[g * max_nbr + k] = [sv[0], sv[1], sv[2], 0.0];
            }
        }
        for h in &st.walls {
            if h.grain as usize >= n || h.wall as usize >= n_walls {
                bail!("restored wall contact ({}, {}) is outside the scene", h.grain, h.wall);
            }
            whist[(ri * n + h.grain as usize) * n_walls + h.wall as usize] = [h.s_m[0], h.s_m[1], h.s_m[2], 0.0];
        }
    }
    Ok((nbr, cnt, hist, whist))
}
