//! The f64 CPU twin of the engine: the same contact law, walls and velocity Verlet, written as
//! plain loops over all pairs (O(N^2), no neighbour list, no shortcuts). Tests use it as the
//! oracle for the GPU kernels; keep it simple rather than fast.

pub mod contact;

use std::collections::HashMap;

use glam::DVec3;

use crate::drive::DrivePhase;
use crate::observe::{self, field, Sample};
use crate::scenario::Scene;
use contact::{contact_force, energy_terms, Contact};

pub struct Reference {
    pub scene: Scene,
    pub x: Vec<DVec3>,
    pub v: Vec<DVec3>,
    pub w: Vec<DVec3>,
    pub f: Vec<DVec3>,
    pub tau: Vec<DVec3>,
    m: Vec<f64>,
    rad: Vec<f64>,
    inv_i: Vec<f64>,
    /// Tangential history of pair (a, b), a < b, as seen from a.
    hist: HashMap<(usize, usize), DVec3>,
    wall_hist: HashMap<(usize, usize), DVec3>,
    drive: Vec<DrivePhase>,
    pub step: u64,
    // per-step observables of the last force evaluation
    contacts: usize,
    max_overlap: f64,
    u_elastic: f64,
    wall_contacts: usize,
    wall_force: Vec<DVec3>,
    /// Energy since the start (J), as the GPU's `work`: injected by moving walls, normal
    /// damping, tangential forces, of which Coulomb sliding.
    pub work_j: [f64; 4],
    /// Grain-floor (wall 0) contacts begun since the start.
    pub floor_collisions: u64,
}

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

impl Reference {
    /// Panics for a scene with rigid bodies: the twin covers grains and walls only.
    pub fn new(scene: &Scene) -> Self {
        assert!(scene.bodies.is_empty(), "the f64 reference does not model rigid bodies");
        let s = scene.clone();
        let ps = &s.particles;
        let rot = s.effects.rotation;
        let drive = s
            .walls
            .iter()
            .map(|w| match &w.motion {
                Some(m) => DrivePhase::new(m.frequency_hz, m.phase_rad, s.dt_s),
                None => DrivePhase::REST,
            })
            .collect();
        let mut r = Reference {
            x: ps.iter().map(|p| v3(p.x_m)).collect(),
            v: ps.iter().map(|p| v3(p.v_m_s)).collect(),
            w: ps.iter().map(|p| if rot { v3(p.w_rad_s) } else { DVec3::ZERO }).collect(),
            f: vec![DVec3::ZERO; ps.len()],
            tau: vec![DVec3::ZERO; ps.len()],
            m: ps.iter().map(|p| p.mass_kg).collect(),
            rad: ps.iter().map(|p| p.radius_m).collect(),
            inv_i: ps
                .iter()
                .map(|p| if rot { 1.0 / (0.4 * p.mass_kg * p.radius_m * p.radius_m) } else { 0.0 })
                .collect(),
            hist: HashMap::new(),
            wall_hist: HashMap::new(),
            drive,
            step: 0,
            contacts: 0,
            max_overlap: 0.0,
            u_elastic: 0.0,
            wall_contacts: 0,
            wall_force: vec![DVec3::ZERO; s.walls.len()],
            work_j: [0.0; 4],
            floor_collisions: 0,
            scene: s,
        };
        r.forces(false);
        r
    }

    fn wall_state(&self, k: usize, level: u64) -> (DVec3, DVec3) {
        let w = &self.scene.walls[k];
        match &w.motion {
            None => (DVec3::ZERO, DVec3::ZERO),
            Some(m) => {
                let ph = self.drive[k].phase_at(level);
                let om = 2.0 * std::f64::consts::PI * m.frequency_hz;
                (v3(m.axis) * (m.amplitude_m * ph.sin()), v3(m.axis) * (m.amplitude_m * om * ph.cos()))
            }
        }
    }

    fn add_work(&mut self, terms: [f64; 4], update: bool) {
        if update {
            for (w, t) in self.work_j.iter_mut().zip(terms) {
                *w += t;
            }
        }
    }

    fn forces(&mut self, update: bool) {
        let n = self.x.len();
        let (fric, rot, dt) = (self.scene.effects.friction, self.scene.effects.rotation, self.scene.dt_s);
        self.f.iter_mut().for_each(|f| *f = DVec3::ZERO);
        self.tau.iter_mut().for_each(|t| *t = DVec3::ZERO);
        self.contacts = 0;
        self.max_overlap = 0.0;
        self.u_elastic = 0.0;
        self.wall_contacts = 0;
        for a in 0..n {
            for b in a + 1..n {
                let d = self.x[a] - self.x[b];
                let rsum = self.rad[a] + self.rad[b];
                let dist = d.length();
                if dist >= rsum {
                    self.hist.remove(&(a, b));
                    continue;
                }
                let c = Contact {
                    n: d / dist,
                    xi: rsum - dist,
                    r_eff: self.rad[a] * self.rad[b] / rsum,
                    m_eff: self.m[a] * self.m[b] / (self.m[a] + self.m[b]),
                    vr: self.v[a] - self.v[b],
                    w_sum: self.rad[a] * self.w[a] + self.rad[b] * self.w[b],
                };
                let pc = self.scene.pair(self.scene.particles[a].material, self.scene.particles[b].material);
                let sh = self.hist.entry((a, b)).or_insert(DVec3::ZERO);
                let cf = contact_force(&pc, &c, sh, dt, update, fric, rot);
                let nxft = c.n.cross(cf.ft);
                self.f[a] += cf.f;
                self.f[b] -= cf.f;
                self.tau[a] -= self.rad[a] * nxft;
                self.tau[b] -= self.rad[b] * nxft;
                self.contacts += 1;
                self.max_overlap = self.max_overlap.max(c.xi);
                self.u_elastic += cf.energy_j;
                self.add_work(energy_terms(&cf, 0.0, dt), update);
            }
        }
        let level = self.step;
        self.wall_force.iter_mut().for_each(|f| *f = DVec3::ZERO);
        for k in 0..self.scene.walls.len() {
            let (disp, wv) = self.wall_state(k, level);
            for i in 0..n {
                let wall = &self.scene.walls[k];
                let (h, nrm, r_eff) = wall.gap((self.x[i] - v3(wall.point_m) - disp).to_array(), self.rad[i]);
                let xi = self.rad[i] - h;
                if xi <= 0.0 {
                    self.wall_hist.remove(&(i, k));
                    continue;
                }
                let c = Contact {
                    n: v3(nrm),
                    xi,
                    r_eff,
                    m_eff: self.m[i],
                    vr: self.v[i] - wv,
                    w_sum: self.rad[i] * self.w[i],
                };
                let pc = self.scene.pair(self.scene.particles[i].material, wall.material);
                if k == 0 && update && !self.wall_hist.contains_key(&(i, k)) {
                    self.floor_collisions += 1;
                }
                let sh = self.wall_hist.entry((i, k)).or_insert(DVec3::ZERO);
                let cf = contact_force(&pc, &c, sh, dt, update, fric, rot);
                self.tau[i] -= self.rad[i] * c.n.cross(cf.ft);
                self.f[i] += cf.f;
                self.wall_force[k] -= cf.f;
                self.wall_contacts += 1;
                self.u_elastic += cf.energy_j;
                self.add_work(energy_terms(&cf, cf.f.dot(wv), dt), update);
            }
        }
    }

    fn accel(&self, i: usize) -> DVec3 {
        let g = if self.scene.effects.gravity { v3(self.scene.gravity_m_s2) } else { DVec3::ZERO };
        self.f[i] / self.m[i] + g
    }

    /// One velocity-Verlet step (PHYSICS.md §2).
    pub fn step(&mut self) {
        let dt = self.scene.dt_s;
        let rot = self.scene.effects.rotation;
        for i in 0..self.x.len() {
            let a = self.accel(i);
            self.v[i] += 0.5 * dt * a;
            self.x[i] += dt * self.v[i];
            if rot {
                self.w[i] += 0.5 * dt * self.tau[i] * self.inv_i[i];
            }
        }
        self.step += 1;
        self.forces(true);
        for i in 0..self.x.len() {
            let a = self.accel(i);
            self.v[i] += 0.5 * dt * a;
            if rot {
                self.w[i] += 0.5 * dt * self.tau[i] * self.inv_i[i];
            }
        }
    }

    pub fn run(&mut self, steps: u64) {
        for _ in 0..steps {
            self.step();
        }
    }

    /// The observables of the current state, in the GPU's record layout.
    pub fn sample(&self) -> Sample {
        let mut v = vec![0.0f64; observe::stride(self.scene.walls.len(), 0, 0)];
        let g = if self.scene.effects.gravity { v3(self.scene.gravity_m_s2) } else { DVec3::ZERO };
        for i in 0..self.x.len() {
            let (m, vi, wi) = (self.m[i], self.v[i], self.w[i]);
            v[field::K] += 0.5 * m * vi.length_squared();
            let inertia = if self.inv_i[i] > 0.0 { 1.0 / self.inv_i[i] } else { 0.0 };
            v[field::K_ROT] += 0.5 * inertia * wi.length_squared();
            for a in 0..3 {
                v[field::PX + a] += m * vi[a];
                v[field::SPIN_X + a] += inertia * wi[a];
            }
            v[field::U_GRAV] -= m * g.dot(self.x[i]);
        }
        v[field::CONTACTS] = self.contacts as f64;
        v[field::MAX_OVERLAP] = self.max_overlap;
        v[field::U_ELASTIC] = self.u_elastic;
        v[field::WALL_CONTACTS] = self.wall_contacts as f64;
        for (k, f) in self.wall_force.iter().enumerate() {
            for a in 0..3 {
                v[observe::field::wall_force(k) + a] = f[a];
            }
        }
        Sample { step: self.step, t_s: self.step as f64 * self.scene.dt_s, values: v }
    }
}
