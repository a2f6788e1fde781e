//! Saved states (`vibrodem prepare` writes them, every run ends with one in DIR/final.state,
//! `run --state` starts from them): the grains, the bodies, every contact's tangential history
//! and the time level, so that a run continues the packing.
//!
//! The time level (`step`, in the header) is 0 for a prepared bed (its settling is not the run's
//! time: the container was at rest). A run's final.state records the level the run reached and
//! the force and torque on every sphere there (the velocity Verlet step needs the forces of the
//! level it starts from, and the ones recomputed from the saved state differ in the last bits
//! where a contact slides at its Coulomb limit) and the grains' order in GPU memory (src/sim/
//! order.rs: the force sums run over lists sorted by it); `run --state` continues from it: the
//! walls' drive phase, the sample times and the list-build period carry on, and the grains follow
//! bitwise the path of one longer run on the same adapter. Files written before these were
//! recorded read as level 0, without forces (recomputed on loading) and without an order.
//!
//! File layout (little endian): the line `VIBRODEM-STATE <version>`, one line of JSON (counts,
//! material names, provenance), then the binary payload, then `END` and a 64-bit FNV-1a checksum of
//! the payload. Loading checks the magic, the version, every length and the checksum.

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use serde::{Deserialize, Serialize};

use crate::scenario::{Particle, Scene};

pub const MAGIC: &str = "VIBRODEM-STATE";
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq)]
pub struct BodyState {
    pub name: String,
    pub members: usize,
    pub center_m: [f64; 3],
    pub vz_m_s: f64,
    pub omega_rad_s: f64,
    /// Rotation about +z in 2^-32 turn plus a remainder (turns).
    pub angle_turns: u32,
    pub angle_frac_turns: f64,
}

/// Tangential history of the pair (a, b), a < b, layout indices (grains, then body members).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairHistory {
    pub a: u32,
    pub b: u32,
    pub s_m: [f32; 3],
}

impl PairHistory {
    /// The pair of spheres a and b with the displacement s_m of a relative to b, oriented a < b:
    /// swapping the ends negates the displacement (s_ba = -s_ab).
    pub fn oriented(a: u32, b: u32, s_m: [f32; 3]) -> PairHistory {
        if a < b {
            PairHistory { a, b, s_m }
        } else {
            PairHistory { a: b, b: a, s_m: s_m.map(|x| -x) }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHistory {
    pub grain: u32,
    pub wall: u32,
    pub s_m: [f32; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub materials: Vec<String>,
    pub grains: Vec<Particle>,
    pub bodies: Vec<BodyState>,
    pub pairs: Vec<PairHistory>,
    pub walls: Vec<WallHistory>,
    pub n_walls: usize,
    pub info: String,
    /// Time level of the state (t = step * run.dt_s): 0 for a prepared bed.
    pub step: u64,
    /// Force (N) and torque (N m) on every sphere (grains, then body members) at that level, as
    /// the GPU holds them (f32), or empty: recomputed from the state when a run starts.
    pub forces: Vec<[f32; 6]>,
    /// The grains' order in GPU memory when the state was written (layout position -> grain
    /// index), or empty (as listed). A run that continues the state keeps it: the force sums
    /// run over lists sorted by that position, so a fresh sort would change their last bits.
    pub order: Vec<u32>,
}

#[derive(Serialize, Deserialize)]
struct Header {
    grains: usize,
    bodies: Vec<(String, usize)>,
    pairs: usize,
    walls: usize,
    n_walls: usize,
    materials: Vec<String>,
    payload_bytes: usize,
    info: String,
    /// absent in files written before it was recorded: level 0
    #[serde(default)]
    step: u64,
    /// spheres with a force and torque after the wall histories (0: none; absent in older files)
    #[serde(default)]
    forces: usize,
    /// grains in the layout order after the forces (0: as listed; absent in older files)
    #[serde(default)]
    order: usize,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8]> {
        let s = self.b.get(self.at..self.at + n).ok_or_else(|| anyhow!("the file is truncated"))?;
        self.at += n;
        Ok(s)
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f32(&mut self) -> Result<f32> {
        Ok(f32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn v3(&mut self) -> Result<[f64; 3]> {
        Ok([self.f64()?, self.f64()?, self.f64()?])
    }
    fn v3f(&mut self) -> Result<[f32; 3]> {
        Ok([self.f32()?, self.f32()?, self.f32()?])
    }
}

impl State {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p: Vec<u8> = Vec::new();
        let f = |p: &mut Vec<u8>, x: f64| p.extend_from_slice(&x.to_le_bytes());
        for g in &self.grains {
            p.extend_from_slice(&g.id.to_le_bytes());
            p.extend_from_slice(&(g.material as u32).to_le_bytes());
            for v in g.x_m.iter().chain(&g.v_m_s).chain(&g.w_rad_s) {
                f(&mut p, *v);
            }
            f(&mut p, g.radius_m);
            f(&mut p, g.mass_kg);
        }
        for b in &self.bodies {
            for v in b.center_m {
                f(&mut p, v);
            }
            f(&mut p, b.vz_m_s);
            f(&mut p, b.omega_rad_s);
            p.extend_from_slice(&b.angle_turns.to_le_bytes());
            f(&mut p, b.angle_frac_turns);
        }
        for h in &self.pairs {
            p.extend_from_slice(&h.a.to_le_bytes());
            p.extend_from_slice(&h.b.to_le_bytes());
            for v in h.s_m {
                p.extend_from_slice(&v.to_le_bytes());
            }
        }
        for h in &self.walls {
            p.extend_from_slice(&h.grain.to_le_bytes());
            p.extend_from_slice(&h.wall.to_le_bytes());
            for v in h.s_m {
                p.extend_from_slice(&v.to_le_bytes());
            }
        }
        for f in &self.forces {
            for v in f {
                p.extend_from_slice(&v.to_le_bytes());
            }
        }
        for i in &self.order {
            p.extend_from_slice(&i.to_le_bytes());
        }
        let header = Header {
            grains: self.grains.len(),
            bodies: self.bodies.iter().map(|b| (b.name.clone(), b.members)).collect(),
            pairs: self.pairs.len(),
            walls: self.walls.len(),
            n_walls: self.n_walls,
            materials: self.materials.clone(),
            payload_bytes: p.len(),
            info: self.info.clone(),
            step: self.step,
            forces: self.forces.len(),
            order: self.order.len(),
        };
        let mut out = format!("{MAGIC} {VERSION}\n{}\n", serde_json::to_string(&header).unwrap()).into_bytes();
        let sum = fnv1a(&p);
        out.extend_from_slice(&p);
        out.extend_from_slice(b"END");
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<State> {
        let e = |m: String| anyhow!("{origin}: not a usable vibrodem state: {m}");
        let nl = bytes.iter().position(|&c| c == b'\n').ok_or_else(|| e("no header line".into()))?;
        let first = std::str::from_utf8(&bytes[..nl]).map_err(|_| e("no header line".into()))?;
        let mut it = first.split(' ');
        if it.next() != Some(MAGIC) {
            return Err(e(format!("it does not start with {MAGIC}")));
        }
        let version: u32 = it.next().and_then(|v| v.parse().ok()).ok_or_else(|| e("no version".into()))?;
        if version != VERSION {
            return Err(e(format!("version {version}, this vibrodem reads version {VERSION}; prepare the bed again")));
        }
        let rest = &bytes[nl + 1..];
        let nl2 = rest.iter().position(|&c| c == b'\n').ok_or_else(|| e("the file is truncated (header)".into()))?;
        let h: Header = serde_json::from_slice(&rest[..nl2]).map_err(|x| e(format!("bad header: {x}")))?;
        let payload = &rest[nl2 + 1..];
        if payload.len() != h.payload_bytes + 11 {
            return Err(e(format!(
                "the file is truncated or padded: {} payload bytes, the header says {}",
                payload.len().saturating_sub(11),
                h.payload_bytes
            )));
        }
        let (p, tail) = payload.split_at(h.payload_bytes);
        if &tail[..3] != b"END" || u64::from_le_bytes(tail[3..11].try_into().unwrap()) != fnv1a(p) {
            return Err(e("checksum mismatch (the file is damaged)".into()));
        }
        let mut r = Reader { b: p, at: 0 };
        let mut grains = Vec::with_capacity(h.grains);
        for _ in 0..h.grains {
            let id = r.u64()?;
            let material = r.u32()? as usize;
            if material >= h.materials.len() {
                return Err(e(format!("grain {id} has material index {material}")));
            }
            let (x, v, w) = (r.v3()?, r.v3()?, r.v3()?);
            grains.push(Particle { id, material, x_m: x, v_m_s: v, w_rad_s: w, radius_m: r.f64()?, mass_kg: r.f64()? });
        }
        let mut bodies = Vec::new();
        for (name, members) in &h.bodies {
            bodies.push(BodyState {
                name: name.clone(),
                members: *members,
                center_m: r.v3()?,
                vz_m_s: r.f64()?,
                omega_rad_s: r.f64()?,
                angle_turns: r.u32()?,
                angle_frac_turns: r.f64()?,
            });
        }
        let mut pairs = Vec::with_capacity(h.pairs);
        for _ in 0..h.pairs {
            pairs.push(PairHistory { a: r.u32()?, b: r.u32()?, s_m: r.v3f()? });
        }
        let mut walls = Vec::with_capacity(h.walls);
        for _ in 0..h.walls {
            walls.push(WallHistory { grain: r.u32()?, wall: r.u32()?, s_m: r.v3f()? });
        }
        let mut forces = Vec::with_capacity(h.forces);
        for _ in 0..h.forces {
            forces.push([r.f32()?, r.f32()?, r.f32()?, r.f32()?, r.f32()?, r.f32()?]);
        }
        let mut order = Vec::with_capacity(h.order);
        for _ in 0..h.order {
            order.push(r.u32()?);
        }
        if r.at != p.len() {
            return Err(e("payload longer than its header says".into()));
        }
        if !order.is_empty() {
            let mut seen = vec![false; grains.len()];
            let perm = order.len() == grains.len()
                && order.iter().all(|&i| (i as usize) < seen.len() && !std::mem::replace(&mut seen[i as usize], true));
            if !perm {
                return Err(e("its grain order is not a permutation of its grains".into()));
            }
        }
        Ok(State {
            materials: h.materials,
            grains,
            bodies,
            pairs,
            walls,
            n_walls: h.n_walls,
            info: h.info,
            step: h.step,
            forces,
            order,
        })
    }

    pub fn load(path: &Path) -> Result<State> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("cannot read state file {}", path.display()))
            .map_err(crate::error::bad_input)?;
        State::from_bytes(&bytes, &path.display().to_string()).map_err(crate::error::bad_input)
    }

    /// Puts this state's grains into a scene, in place of the scene's; the simulation takes the
    /// state itself for the bodies' motion and the contact histories
    /// (`Simulation::with_states`). The scene must have the same bodies, walls and materials,
    /// and (when it pours grains) the same number of grains.
    pub fn apply(&self, scene: &mut Scene, origin: &str) -> Result<()> {
        let e =
            |m: String| crate::error::bad_input(anyhow!("state {origin} does not fit scenario {}: {m}", scene.source));
        if let Some(n) = scene.expected_grains {
            if n != self.grains.len() {
                return Err(e(format!("the state has {} grains, the scenario {n}", self.grains.len())));
            }
        }
        if self.n_walls != scene.walls.len() {
            return Err(e(format!(
                "the state was made with {} walls, the scenario has {}",
                self.n_walls,
                scene.walls.len()
            )));
        }
        if self.bodies.len() != scene.bodies.len() {
            return Err(e(format!("the state has {} bodies, the scenario {}", self.bodies.len(), scene.bodies.len())));
        }
        for (a, b) in self.bodies.iter().zip(&scene.bodies) {
            if a.name != b.name || a.members != b.members.len() {
                return Err(e(format!(
                    "body {:?} with {} spheres in the state, {:?} with {} in the scenario",
                    a.name,
                    a.members,
                    b.name,
                    b.members.len()
                )));
            }
        }
        let mut grains = self.grains.clone();
        for g in &mut grains {
            let name = &self.materials[g.material];
            g.material = scene
                .materials
                .iter()
                .position(|m| m == name)
                .ok_or_else(|| e(format!("material {name:?} is not in the scenario")))?;
        }
        scene.particles = grains;
        Ok(())
    }
}

impl State {
    /// This state with every contact's tangential history at zero and no stored forces (they
    /// are recomputed when a run starts): the initial condition a LAMMPS data file gives, which
    /// carries no histories.
    pub fn without_histories(&self) -> State {
        State { pairs: Vec::new(), walls: Vec::new(), forces: Vec::new(), ..self.clone() }
    }

    /// This state without body `name`: its member spheres leave the layout, and the histories
    /// of their contacts go with them (what `bench --effects` uses to time a bed without it).
    pub fn without_body(&self, name: &str) -> Result<State> {
        let k =
            self.bodies.iter().position(|b| b.name == name).ok_or_else(|| anyhow!("no body {name:?} in the state"))?;
        let first = (self.grains.len() + self.bodies[..k].iter().map(|b| b.members).sum::<usize>()) as u32;
        let m = self.bodies[k].members as u32;
        let gone = |i: u32| (first..first + m).contains(&i);
        let shift = |i: u32| if i >= first + m { i - m } else { i };
        let mut st = self.clone();
        st.forces.clear(); // the body's members pushed on the grains
        st.bodies.remove(k);
        st.pairs.retain(|p| !gone(p.a) && !gone(p.b));
        for p in &mut st.pairs {
            (p.a, p.b) = (shift(p.a), shift(p.b));
        }
        Ok(st)
    }

    /// This state without wall `w` (walls after it move down by one).
    pub fn without_wall(&self, w: usize) -> State {
        let mut st = self.clone();
        st.forces.clear(); // the wall pushed on the grains
        st.walls.retain(|h| h.wall as usize != w);
        for h in &mut st.walls {
            if h.wall as usize > w {
                h.wall -= 1;
            }
        }
        st.n_walls -= 1;
        st
    }
}

pub fn save(path: &Path, state: &State) -> Result<()> {
    crate::files::write_atomic(path, &state.to_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_histories_keeps_all_but_the_contacts_memory() {
        let st = sample();
        let fresh = st.without_histories();
        assert!(fresh.pairs.is_empty() && fresh.walls.is_empty() && fresh.forces.is_empty());
        assert_eq!((fresh.grains, fresh.bodies, fresh.order, fresh.step), (st.grains, st.bodies, st.order, st.step));
    }

    fn sample() -> State {
        let g = |id: u64, x: f64| Particle {
            id,
            material: 1,
            x_m: [x, -x, 0.5 * x],
            v_m_s: [0.1, 0.2, -0.3],
            w_rad_s: [1.0, -2.0, 3.0],
            radius_m: 2e-3,
            mass_kg: 2.7e-4,
        };
        State {
            materials: vec!["grain".into(), "wall".into()],
            grains: vec![g(1, 0.01), g(5, 0.0123456789012345)],
            bodies: vec![BodyState {
                name: "lid".into(),
                members: 3,
                center_m: [0.0, 0.0, 0.03],
                vz_m_s: -1e-4,
                omega_rad_s: 0.0,
                angle_turns: 123,
                angle_frac_turns: 1e-12,
            }],
            pairs: vec![PairHistory { a: 0, b: 1, s_m: [1e-7, -2e-7, 3e-9] }],
            walls: vec![WallHistory { grain: 1, wall: 0, s_m: [4e-8, 0.0, 0.0] }],
            n_walls: 2,
            info: "test".into(),
            step: 4321,
            forces: vec![[1.0, -2.0, 3.5e-7, 0.0, 1e-9, -4.0]; 5],
            order: vec![1, 0],
        }
    }

    #[test]
    fn a_state_round_trips_exactly_and_damage_is_refused() {
        let st = sample();
        let bytes = st.to_bytes();
        assert_eq!(State::from_bytes(&bytes, "x").unwrap(), st);
        let e = State::from_bytes(&bytes[..bytes.len() - 5], "bed.state").unwrap_err().to_string();
        assert!(e.contains("bed.state") && e.contains("truncated"), "{e}");
        let mut bad = bytes.clone();
        let k = bad.len() - 30;
        bad[k] ^= 1;
        assert!(State::from_bytes(&bad, "bed.state").unwrap_err().to_string().contains("checksum"));
    }

    #[test]
    fn a_grain_order_that_is_not_a_permutation_is_refused() {
        for order in [vec![0, 0], vec![0, 2], vec![0]] {
            let st = State { order, ..sample() };
            let e = State::from_bytes(&st.to_bytes(), "bed.state").unwrap_err().to_string();
            assert!(e.contains("bed.state") && e.contains("not a permutation"), "{e}");
        }
        let st = State { order: Vec::new(), ..sample() };
        assert_eq!(State::from_bytes(&st.to_bytes(), "x").unwrap(), st);
    }
}
