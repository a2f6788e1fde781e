//! Time-step check: the Hertz contact time of the stiffest, lightest pair at the fastest
//! expected impact must span enough steps, and the normal damping must stay explicit-stable.

use super::Scene;

/// Fewest steps a Hertz contact may last (LAMMPS practice is tens of steps; 1% accuracy of
/// Verlet on a Hertz collision needs about this many).
pub const MIN_STEPS_PER_CONTACT: f64 = 20.0;
/// Largest dt times the damping rate p * gamma_n at the deepest overlap.
pub const MAX_DAMPING_STEP: f64 = 0.5;

pub struct Report {
    pub ok: bool,
    pub dt_max_s: f64,
    pub contact_time_s: f64,
    pub impact_speed_m_s: f64,
    pub message: String,
}

/// Contact time of F = k sqrt(R) xi^1.5 at approach speed v (PHYSICS.md §1).
pub fn hertz_contact_time(m_eff: f64, k_n: f64, r_eff: f64, v: f64) -> f64 {
    3.21807 * (m_eff / (k_n * r_eff.sqrt())).powf(0.4) * v.powf(-0.2)
}

pub fn hertz_max_overlap(m_eff: f64, k_n: f64, r_eff: f64, v: f64) -> f64 {
    1.09336 * (m_eff * v * v / (k_n * r_eff.sqrt())).powf(0.4)
}

/// Fastest impact the scene is expected to see: initial speeds, wall drive speeds, and a free
/// fall across the domain under gravity.
pub fn expected_impact_speed(s: &Scene) -> f64 {
    let mut v: f64 = 0.0;
    for p in &s.particles {
        v = v.max((p.v_m_s.iter().map(|x| x * x).sum::<f64>()).sqrt() * 2.0);
        v = v.max(p.w_rad_s.iter().map(|x| x * x).sum::<f64>().sqrt() * p.radius_m * 2.0);
    }
    for w in &s.walls {
        if let Some(m) = &w.motion {
            v = v.max(2.0 * std::f64::consts::PI * m.frequency_hz * m.amplitude_m * 2.0);
        }
    }
    let g = s.gravity_m_s2.iter().map(|x| x * x).sum::<f64>().sqrt();
    let h = (0..3).map(|a| s.domain_hi_m[a] - s.domain_lo_m[a]).fold(0.0, f64::max);
    v = v.max((2.0 * g * h).sqrt());
    v.max(1e-3)
}

pub fn check(s: &Scene, impact_speed: Option<f64>) -> Report {
    let v = impact_speed.unwrap_or_else(|| expected_impact_speed(s));
    let mut worst_tc = f64::INFINITY;
    let mut worst_damp: f64 = 0.0;
    let mut what = String::new();
    let mut used = vec![false; s.n_types()];
    let (mut r_min_t, mut m_min_t) = (vec![f64::INFINITY; s.n_types()], vec![f64::INFINITY; s.n_types()]);
    for p in &s.particles {
        used[p.material] = true;
        r_min_t[p.material] = r_min_t[p.material].min(p.radius_m);
        m_min_t[p.material] = m_min_t[p.material].min(p.mass_kg);
    }
    let mut consider = |label: String, m_eff: f64, r_eff: f64, k_n: f64, gamma_n: f64| {
        let tc = hertz_contact_time(m_eff, k_n, r_eff, v);
        let xi = hertz_max_overlap(m_eff, k_n, r_eff, v);
        let damp = gamma_n * (r_eff * xi).sqrt();
        if tc < worst_tc {
            worst_tc = tc;
            what = label;
        }
        worst_damp = worst_damp.max(damp);
    };
    for a in 0..s.n_types() {
        for b in a..s.n_types() {
            if used[a] && used[b] {
                let pc = s.pair(a, b);
                let (ra, rb, ma, mb) = (r_min_t[a], r_min_t[b], m_min_t[a], m_min_t[b]);
                consider(
                    format!("{}-{}", s.materials[a], s.materials[b]),
                    ma * mb / (ma + mb),
                    ra * rb / (ra + rb),
                    pc.k_n,
                    pc.gamma_n,
                );
            }
        }
    }
    for b in &s.bodies {
        let rm = b.members.iter().map(|m| m.1).fold(f64::INFINITY, f64::min);
        for a in 0..s.n_types() {
            if used[a] {
                let pc = s.pair(a, b.material);
                let (ra, ma) = (r_min_t[a], m_min_t[a]);
                consider(
                    format!("{}-{}", s.materials[a], b.name),
                    ma * b.mass_kg / (ma + b.mass_kg),
                    ra * rm / (ra + rm),
                    pc.k_n,
                    pc.gamma_n,
                );
            }
        }
    }
    for w in &s.walls {
        for a in 0..s.n_types() {
            if used[a] {
                let pc = s.pair(a, w.material);
                consider(
                    format!("{}-wall({})", s.materials[a], s.materials[w.material]),
                    m_min_t[a],
                    r_min_t[a],
                    pc.k_n,
                    pc.gamma_n,
                );
            }
        }
    }
    let dt_tc = worst_tc / MIN_STEPS_PER_CONTACT;
    let dt_damp = if worst_damp > 0.0 { MAX_DAMPING_STEP / worst_damp } else { f64::INFINITY };
    let dt_max = dt_tc.min(dt_damp);
    let ok = s.dt_s <= dt_max;
    let message = format!(
        "the {what} contact lasts {:.3e} s at an impact speed of {v:.3e} m/s ({:.1} steps of {:.3e} s; at least {MIN_STEPS_PER_CONTACT} are needed), \
         and dt times the largest damping rate is {:.3} (at most {MAX_DAMPING_STEP})",
        worst_tc, worst_tc / s.dt_s, s.dt_s, s.dt_s * worst_damp
    );
    Report { ok, dt_max_s: dt_max, contact_time_s: worst_tc, impact_speed_m_s: v, message }
}
