//! Rigid bodies of glued spheres (shaders/rigid.wgsl): a lid free along z, a vane turning about z
//! under a constant torque. rigid.body_step, a workgroup per body: the fixed-order reduction of
//! its members' forces, its half-kicks and move; rigid.place_members then places the members
//! from it, one invocation each.

use anyhow::Result;

use super::fixed::{join, split_position, split_scalar};
use super::pack::Spheres;
use super::wgsl;
use crate::gpu::abi::{self, slot::*, Body, Immediates};
use crate::gpu::pipeline::{Bound, KernelDef, Resources, Specialisation, R, RW};
use crate::gpu::Gpu;
use crate::scenario::{self, Dof, Scene};
use crate::state::BodyState;

pub const BODY_STEP: KernelDef = KernelDef {
    name: "rigid.body_step",
    modules: &[wgsl::COMMON, wgsl::RIGID],
    entry: "body_step",
    uses: &[(SIM, R), (REPLICAS, R), (BODIES, RW), (T_POS_INT, R), (T_POS_FRAC, R), (T_FORCE, R), (T_TORQUE, R)],
};

pub const PLACE_MEMBERS: KernelDef = KernelDef {
    name: "rigid.place_members",
    modules: &[wgsl::COMMON, wgsl::RIGID],
    entry: "place_members",
    uses: &[
        (SIM, R),
        (CELL_HEAD, RW),
        (STATUS, RW),
        (BUILD_STATE, RW),
        (BODY_OF, R),
        (LOCAL, R),
        (BODIES, R),
        (T_XBUILD, R),
        (S_POS_INT, RW),
        (S_POS_FRAC, RW),
        (S_VEL, RW),
        (S_OMEGA, RW),
    ],
};

pub const KERNELS: &[&KernelDef] = &[&BODY_STEP, &PLACE_MEMBERS];

fn dof_code(d: Dof) -> u32 {
    match d {
        Dof::TranslateZ => abi::DOF_Z,
        Dof::RotateZ => abi::DOF_RZ,
        Dof::Fixed => 0,
    }
}

/// Appends the member spheres of the scene's bodies to `spheres` (after its grains) and returns
/// the bodies; a restored body continues its motion.
pub fn pack_bodies(
    s: &Scene,
    state: Option<&crate::state::State>,
    unit_m: f64,
    compensated: bool,
    spheres: &mut Spheres,
) -> Vec<Body> {
    let n_grains = s.particles.len();
    let id0 = s.particles.iter().map(|p| p.id).max().unwrap_or(0);
    let mut first = n_grains as u32;
    let mut next_id = id0 + 1; // members are numbered after the largest grain id
    let mut out = Vec::new();
    for (bi, b) in s.bodies.iter().enumerate() {
        let rs = state.map(|st| &st.bodies[bi]);
        let center = rs.map(|x| x.center_m).unwrap_or(b.center_m);
        let (ci, cf) = split_position(center, unit_m, compensated);
        let (vzi, vzf) = split_scalar(rs.map(|x| x.vz_m_s).unwrap_or(0.0), abi::VZ_UNIT);
        let (wi, wf) = split_scalar(rs.map(|x| x.omega_rad_s).unwrap_or(0.0), abi::OMEGA_UNIT);
        let (at, af) = rs.map(|x| (x.angle_turns, x.angle_frac_turns as f32)).unwrap_or((0, 0.0));
        let angle = 2.0 * std::f64::consts::PI * (at as f64 / 4294967296.0 + af as f64);
        out.push(Body {
            pos_int: [ci[0], ci[1], ci[2], 0],
            pos_frac: [cf[0], cf[1], cf[2], 0.0],
            mass_kg: b.mass_kg as f32,
            inertia_kg_m2: b.inertia_kg_m2 as f32,
            drive_torque_n_m: b.torque_n_m as f32,
            vz_int: vzi,
            vz_frac: vzf,
            omega_int: wi,
            omega_frac: wf,
            angle_turns: at,
            angle_frac_turns: af,
            dof: dof_code(b.dof),
            first,
            count: b.members.len() as u32,
            rot_sin: if b.dof == Dof::RotateZ { angle.sin() as f32 } else { 0.0 },
            rot_cos: if b.dof == Dof::RotateZ { angle.cos() as f32 } else { 1.0 },
            ..bytemuck::Zeroable::zeroed()
        });
        first += b.members.len() as u32;
        let share = b.mass_kg / b.members.len() as f64;
        for (off, rad) in &b.members {
            let off32 = off.map(|x| x as f32);
            // the member starts where place_member will put it: centre + rotated f32 offset
            let (c, sn) = if b.dof == Dof::RotateZ { (angle.cos(), angle.sin()) } else { (1.0, 0.0) };
            let o = off32.map(|x| x as f64);
            let rot = [c * o[0] - sn * o[1], sn * o[0] + c * o[1], o[2]];
            let x = [0, 1, 2].map(|a| center[a] + rot[a]);
            let props = [share as f32, b.mass_kg as f32, 0.0, f32::from_bits(b.material as u32)];
            spheres.push(next_id, split_position(x, unit_m, compensated), [0.0; 3], [0.0; 3], *rad as f32, props);
            spheres.body_of.push(bi as u32);
            spheres.local.push([off32[0], off32[1], off32[2], 0.0]);
            next_id += 1;
        }
    }
    out
}

/// A body's state as saved in a state file.
pub fn body_state(sb: &scenario::Body, gb: &Body, unit_m: f64) -> BodyState {
    BodyState {
        name: sb.name.clone(),
        members: sb.members.len(),
        center_m: [0, 1, 2].map(|a| join(gb.pos_int[a], gb.pos_frac[a], unit_m)),
        vz_m_s: join(gb.vz_int, gb.vz_frac, abi::VZ_UNIT),
        omega_rad_s: join(gb.omega_int, gb.omega_frac, abi::OMEGA_UNIT),
        angle_turns: gb.angle_turns,
        angle_frac_turns: gb.angle_frac_turns as f64,
    }
}

pub struct Rigid {
    body_step: Bound,
    place_members: Bound,
    /// bodies in all replicas
    bodies: u32,
}

impl Rigid {
    pub fn new(gpu: &Gpu, spec: &Specialisation, res: &Resources) -> Result<Self> {
        Ok(Rigid {
            body_step: Bound::new(gpu, &BODY_STEP, spec, res)?,
            place_members: Bound::new(gpu, &PLACE_MEMBERS, spec, res)?,
            bodies: spec.n_bodies * spec.n_replicas,
        })
    }

    /// One workgroup per body: what `imm.flags` asks (IMM_SECOND, IMM_FIRST; neither: only the
    /// reduction of the members' forces, for priming).
    pub fn body_step(&self, pass: &mut wgpu::ComputePass, imm: &Immediates) {
        if self.bodies > 0 {
            self.body_step.dispatch(pass, imm, [self.bodies, 1]);
        }
    }

    /// One invocation per member (`groups` cover the members of every replica): each placed
    /// from its body as `imm.flags` asks (IMM_FIRST: place and velocity, IMM_SECOND: velocity).
    pub fn place_members(&self, pass: &mut wgpu::ComputePass, imm: &Immediates, groups: [u32; 2]) {
        if self.bodies > 0 {
            self.place_members.dispatch(pass, imm, groups);
        }
    }
}
