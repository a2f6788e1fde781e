//! The contact model in f64, function for function the twin of shaders/contact_model.wgsl and
//! its sub-models (contact_normal_hertz, contact_damping_viscous, contact_tangential_history).

use glam::DVec3;

use crate::scenario::PairCoeffs;

pub fn hertz_factor(r_eff: f64, xi: f64) -> f64 {
    (r_eff * xi).sqrt()
}

pub fn normal_elastic(pc: &PairCoeffs, xi: f64) -> f64 {
    pc.k_n * xi
}

pub fn hertz_energy(pc: &PairCoeffs, xi: f64, p: f64) -> f64 {
    0.4 * pc.k_n * p * xi * xi
}

pub fn normal_damping(pc: &PairCoeffs, m_eff: f64, vn: f64) -> f64 {
    -(m_eff * pc.gamma_n * vn)
}

pub fn damping_power(pc: &PairCoeffs, p: f64, m_eff: f64, vn: f64) -> f64 {
    p * m_eff * pc.gamma_n * vn * vn
}

/// Tangential history update and force, in LAMMPS's order (PHYSICS.md §1). Returns F_t on
/// body 1 and whether the Coulomb limit was reached.
#[allow(clippy::too_many_arguments)]
pub fn tangential_history(
    pc: &PairCoeffs,
    p: f64,
    m_eff: f64,
    fn_abs: f64,
    vt: DVec3,
    n: DVec3,
    s: &mut DVec3,
    dt: f64,
    update: bool,
) -> (DVec3, bool) {
    let mut sh = *s;
    if update {
        sh += vt * dt;
    }
    let shrmag = sh.length();
    if update {
        sh -= sh.dot(n) * n;
    }
    let damp = m_eff * pc.gamma_t;
    let mut ft = -p * (pc.k_t * sh + damp * vt);
    let fs = ft.length();
    let fmax = pc.mu * fn_abs;
    let sliding = fs > fmax;
    if sliding {
        if shrmag != 0.0 {
            let ratio = fmax / fs;
            let c = damp / pc.k_t;
            if update {
                sh = ratio * (sh + c * vt) - c * vt;
            }
            ft *= ratio;
        } else {
            ft = DVec3::ZERO;
        }
    }
    *s = sh;
    (ft, sliding)
}

pub fn tangential_power(ft: DVec3, vt: DVec3) -> f64 {
    -ft.dot(vt)
}

/// One contact of body 1 with body 2.
pub struct Contact {
    /// unit normal from 2 towards 1
    pub n: DVec3,
    pub xi: f64,
    pub r_eff: f64,
    pub m_eff: f64,
    /// v_1 - v_2 at the centres
    pub vr: DVec3,
    /// R_1 w_1 + R_2 w_2
    pub w_sum: DVec3,
}

pub struct ContactForce {
    pub f: DVec3,
    pub ft: DVec3,
    pub energy_j: f64,
    pub p_damp_n_w: f64,
    pub p_tangential_w: f64,
    pub sliding: bool,
}

/// What the contact model computes, with the scene's effects: `friction` (tangential history)
/// and `rotation`.
pub fn contact_force(
    pc: &PairCoeffs,
    c: &Contact,
    s: &mut DVec3,
    dt: f64,
    update: bool,
    friction: bool,
    rotation: bool,
) -> ContactForce {
    let p = hertz_factor(c.r_eff, c.xi);
    let vn = c.vr.dot(c.n);
    let fn_mag = p * (normal_elastic(pc, c.xi) + normal_damping(pc, c.m_eff, vn));
    let mut out = ContactForce {
        f: fn_mag * c.n,
        ft: DVec3::ZERO,
        energy_j: hertz_energy(pc, c.xi, p),
        p_damp_n_w: damping_power(pc, p, c.m_eff, vn),
        p_tangential_w: 0.0,
        sliding: false,
    };
    if friction {
        let mut vt = c.vr - vn * c.n;
        if rotation {
            vt -= c.w_sum.cross(c.n);
        }
        let (ft, sliding) = tangential_history(pc, p, c.m_eff, fn_mag.abs(), vt, c.n, s, dt, update);
        out.ft = ft;
        out.f += ft;
        out.p_tangential_w = tangential_power(ft, vt);
        out.sliding = sliding;
    }
    out
}

/// The contact's energy terms over one step (J): in from body 2 (a moving wall), normal
/// damping, tangential force, of which Coulomb sliding.
pub fn energy_terms(cf: &ContactForce, p_in_w: f64, dt: f64) -> [f64; 4] {
    let slide = if cf.sliding { cf.p_tangential_w } else { 0.0 };
    [dt * p_in_w, dt * cf.p_damp_n_w, dt * cf.p_tangential_w, dt * slide]
}
