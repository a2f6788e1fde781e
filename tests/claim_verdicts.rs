//! Every claim of the report (PHYSICS.md §5, claims 1-8) judged on synthetic sweeps whose true
//! answer is known, with noise (issue 28 item 8): each claim is shown holding, not holding and
//! unresolved. The points' means are drawn about the truth with their own standard errors (a
//! seeded normal), as a sweep's block means scatter; no GPU.
//!
//! The synthetic bed is the paper's own model (PHYSICS.md §5.8): K(f) of the driven-damped
//! oscillator with alpha = 2/3 and f_k = 1895 Hz, whose damping `a` grows with gamma_n, so its
//! peak lies at 600, 300 and 150 Hz for gamma_n = 2.9e6, 2.9e7, 2.9e8 (inside the 25..1000 Hz
//! sweep). Each broken bed changes one feature, and the test asserts that claim's verdict and
//! that every other claim still holds, so a verdict that followed the wrong statistic shows.

use std::collections::BTreeMap;

use vibrodem::model::{self, Params};
use vibrodem::observe::analysis::Mean;
use vibrodem::report::{self, Profile, Results, VaneSweep};
use vibrodem::sweep::PointResult;
use vibrodem::verdict::Normal;

const A: f64 = 2.6e-5;
const G: f64 = 9.81;
const HOLDS: &str = "holds";
const FAILS: &str = "does not hold";
const UNRESOLVED: &str = "not resolved: errors too large";

#[derive(Clone)]
struct Bed {
    /// relative standard error of every mean (and the scatter of the means about the truth)
    rel: f64,
    seed: u64,
    /// the oscillator's a at gamma_n = 2.9e7, and the powers of gamma_n and k_n it grows with
    a0: f64,
    a_gamma: f64,
    a_kn: f64,
    /// K(f) rises to the end of the sweep instead (no peak)
    rising: bool,
    /// K grows as A^this
    amp_power: f64,
    /// K ~ k_n^this (the paper: higher k_n, larger K)
    kn_power: f64,
    /// a bump on K(f) at 0.45 of the model's peak, of this height (relative), 0.3 wide in ln f:
    /// the measured peak moves onto it, the model's fit does not follow
    bump: f64,
    /// K_rot / K, and the relative error of K_rot alone
    rot: f64,
    rel_rot: f64,
    /// K_v below f_1, as a fraction of its largest value on the sweep's grid
    vane_floor: f64,
    /// f_2 moves as gamma_n^-this
    vane_gamma: f64,
    /// tau_c ~ f^this, with a log-normal scatter of this relative size (tau_c has no error)
    tau_power: f64,
    tau_scatter: f64,
    /// the floor collision rate grows as f^this
    rate_power: f64,
}

const TRUE_BED: Bed = Bed {
    rel: 0.02,
    seed: 1,
    a0: 164.0,
    a_gamma: 0.5,
    a_kn: 0.0,
    rising: false,
    kn_power: 0.3,
    bump: 0.0,
    amp_power: 2.0,
    rot: 0.2,
    rel_rot: 0.02,
    vane_floor: 0.0,
    vane_gamma: 0.3,
    tau_power: -0.67,
    tau_scatter: 0.02,
    rate_power: 1.0,
};

impl Bed {
    fn params(&self, gamma_n: f64, k_n: f64) -> Params {
        Params {
            a: self.a0 * (gamma_n / 2.9e7).powf(self.a_gamma) * (k_n / 6.1e7).powf(self.a_kn),
            alpha: 2.0 / 3.0,
            f_k_hz: 11905.0 / (2.0 * std::f64::consts::PI),
            m_eff_kg: 0.9126 * (k_n / 6.1e7).powf(self.kn_power),
        }
    }

    fn k_true(&self, f: f64, gamma_n: f64, k_n: f64, a: f64) -> f64 {
        let p = self.params(gamma_n, k_n);
        let k = if self.rising { 1e-4 * (f / 100.0).powi(2) } else { model::kinetic(&p, A, f) };
        let bump = 1.0 + self.bump * (-(f / (0.45 * model::peak_hz(&p))).ln().powi(2) / (2.0 * 0.3 * 0.3)).exp();
        k * bump * (a / A).powf(self.amp_power)
    }

    /// The vane's K_v shape at f (a peak at 2 f_1, moving with gamma_n).
    fn vane_shape(&self, f: f64, gamma_n: f64, a: f64) -> f64 {
        let f1 = (G / a).sqrt() / (2.0 * std::f64::consts::PI);
        let y = f / (2.0 * f1 * (gamma_n / 2.9e7).powf(-self.vane_gamma));
        y * y / (1.0 + y.powi(4))
    }

    fn point(&self, noise: &mut Normal, index: usize, params: BTreeMap<String, f64>, f: f64, a: f64) -> PointResult {
        let gamma_n = params.get("gamma_n").copied().unwrap_or(2.9e7);
        let k_n = params.get("k_n").copied().unwrap_or(6.1e7);
        let rel = self.rel;
        let m = |noise: &mut Normal, v: f64| Mean { mean: v * (1.0 + rel * noise.draw()), se: rel * v };
        let k = self.k_true(f, gamma_n, k_n, a);
        let gamma = (2.0 * std::f64::consts::PI * f).powi(2) * a / G;
        let f1 = (G / a).sqrt() / (2.0 * std::f64::consts::PI);
        // the vane: below f_1 a floor (a fraction of the largest K_v on the grid)
        let top = vane_freqs().iter().map(|&x| self.vane_shape(x, gamma_n, a)).fold(0.0, f64::max);
        let k_v = 1e-6 * if f < f1 { self.vane_floor * top } else { self.vane_shape(f, gamma_n, a) };
        let k_j = m(noise, k);
        let k_rot_j =
            Mean { mean: self.rot * k * (1.0 + self.rel_rot * noise.draw()), se: self.rel_rot * self.rot * k };
        let omega = m(noise, 1.0);
        let k_v_drawn = m(noise, k_v);
        let rate = m(noise, if gamma > 1.0 { 30.0 * f.powf(self.rate_power) } else { 5.0 });
        let tau =
            (gamma > 1.0).then(|| 1e-2 * (f / 100.0).powf(self.tau_power) * (self.tau_scatter * noise.draw()).exp());
        PointResult {
            index,
            params,
            frequency_hz: f,
            amplitude_m: a,
            s: 0.0,
            gamma,
            k_j,
            k_plateau: true,
            k_rot_j,
            vane_omega_rad_s: Some(omega),
            vane_k_v_j: Some(k_v_drawn.mean),
            vane_k_v_se: Some(k_v_drawn.se),
            floor_collisions_per_s: rate,
            power_in_w: Mean { mean: 1e-3, se: 1e-5 },
            power_dissipated_w: Mean { mean: 1e-3, se: 1e-5 },
            power_sliding_w: Mean { mean: 1e-4, se: 1e-6 },
            lid_z_m: None,
            lid_peaks: Vec::new(),
            tau_c_s: tau,
            s_c_m: None,
            v_xy_m_s: None,
            samples: 1000,
            window_s: 1.0,
            msd: Vec::new(),
        }
    }

    fn sweep(&self, noise: &mut Normal, outer: (&str, &[f64]), inner: (&str, &[f64])) -> Vec<PointResult> {
        let mut v = Vec::new();
        for &o in outer.1 {
            for &i in inner.1 {
                let params: BTreeMap<String, f64> = [(outer.0.to_string(), o), (inner.0.to_string(), i)].into();
                let f = params["f"];
                let a = params.get("A").copied().unwrap_or(A);
                v.push(self.point(noise, v.len(), params, f, a));
            }
        }
        v
    }

    fn results(&self, p: &Profile) -> Results {
        let mut noise = Normal::new(self.seed);
        let v = p.vane.as_ref().unwrap();
        // drawn in this order: the noise sequence is the bed's
        let gamma = self.sweep(&mut noise, ("gamma_n", &p.gammas), ("f", &p.freqs));
        let kn = self.sweep(&mut noise, ("k_n", &p.k_ns), ("f", &p.kn_freqs));
        let amp = self.sweep(&mut noise, ("f", &p.amp_freqs), ("A", &p.amps));
        let vane = self.sweep(&mut noise, ("gamma_n", &v.gammas), ("f", &v.freqs));
        Results::of_sweeps(gamma, kn, amp, vane)
    }
}

fn vane_freqs() -> Vec<f64> {
    (0..16).map(|k| 20.0 * (2000f64 / 20.0).powf(k as f64 / 15.0)).collect()
}

fn profile() -> Profile {
    let mut p = report::profile("quick").unwrap();
    p.freqs = (0..12).map(|k| 25.0 * (1000f64 / 25.0).powf(k as f64 / 11.0)).collect();
    p.kn_freqs = p.freqs.clone();
    p.vane =
        Some(VaneSweep { scenario: "scenarios/paper/lid_vane.toml", freqs: vane_freqs(), gammas: vec![2.9e6, 2.9e7] });
    p
}

/// The verdicts of claims 1-8 (claim 2 as "gamma_n: ..; k_n: ..").
fn verdicts(what: &str, bed: &Bed) -> Vec<String> {
    let p = profile();
    report::claims(&p, &bed.results(&p))
        .into_iter()
        .map(|(c, m, v)| {
            eprintln!("[{what}] {c}\n    {m}\n    -> {v}");
            v
        })
        .collect()
}

fn claim2(gamma: &str, kn: &str) -> String {
    format!("gamma_n: {gamma}; k_n: {kn}")
}

/// `claim` (1-based) has `want`; every other claim holds (all of them where `claim` is 0).
fn only(what: &str, v: &[String], claim: usize, want: &str) {
    for (i, got) in v.iter().enumerate() {
        let expect = if i + 1 == claim {
            want.to_string()
        } else if i == 1 {
            claim2(HOLDS, HOLDS)
        } else {
            HOLDS.to_string()
        };
        assert_eq!(got, &expect, "{what}: claim {}", i + 1);
    }
}

/// Claims 3-7, which do not read the shape of K(f) at gamma_n = 2.9e7, all hold.
fn three_to_seven_hold(what: &str, v: &[String]) {
    for (i, got) in v.iter().enumerate().take(7).skip(2) {
        assert_eq!(got, HOLDS, "{what}: claim {}", i + 1);
    }
}

/// The a (at gamma_n = 2.9e7) for which K at the sweep's last two frequencies is equal: the
/// largest interior K then exceeds the ends by exactly 0, claim 1's criterion.
fn a0_at_claim_1_edge() -> f64 {
    let f = profile().freqs;
    let n = f.len();
    let diff = |a0: f64| {
        let b = Bed { a0, ..TRUE_BED };
        b.k_true(f[n - 2], 2.9e7, 6.1e7, A) - b.k_true(f[n - 1], 2.9e7, 6.1e7, A)
    };
    let (mut lo, mut hi) = (5.0, 164.0);
    assert!(diff(lo) < 0.0 && diff(hi) > 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if diff(mid) > 0.0 {
            hi = mid
        } else {
            lo = mid
        }
    }
    lo
}

#[test]
fn a_noisy_bed_that_obeys_every_claim_is_judged_to_hold_all_eight() {
    // three draws of the 2% noise: the verdict does not hang on one draw
    for seed in [1, 2, 3] {
        let what = format!("true bed, seed {seed}");
        only(&what, &verdicts(&what, &Bed { seed, ..TRUE_BED }), 0, "");
    }
}

#[test]
fn a_bed_that_breaks_one_claim_is_judged_not_to_hold_that_claim_alone() {
    let t = TRUE_BED;
    // 1: K rises to the end of the sweep (claims 2 and 8, about K's peak, cannot hold then)
    let v = verdicts("claim 1 broken", &Bed { rising: true, ..t.clone() });
    assert_eq!(v[0], FAILS, "claim 1");
    three_to_seven_hold("claim 1 broken", &v);
    let cases: [(&str, Bed, usize, String); 8] = [
        // 2: the peak stays put as gamma_n grows (a fixed); or it moves with k_n (a ~ k_n)
        ("claim 2 broken (gamma_n)", Bed { a_gamma: 0.0, ..t.clone() }, 2, claim2(FAILS, HOLDS)),
        ("claim 2 broken (k_n)", Bed { a_kn: 1.0, ..t.clone() }, 2, claim2(HOLDS, FAILS)),
        // 3: K falls as A grows
        ("claim 3 broken", Bed { amp_power: -1.0, ..t.clone() }, 3, FAILS.into()),
        // 4: K_rot is 0.8 K
        ("claim 4 broken", Bed { rot: 0.8, ..t.clone() }, 4, FAILS.into()),
        // 5: the vane below f_1 moves as much as at its peak
        ("claim 5 broken", Bed { vane_floor: 1.0, ..t.clone() }, 5, FAILS.into()),
        // 6: tau_c ~ f^-0.2
        ("claim 6 broken", Bed { tau_power: -0.2, ..t.clone() }, 6, FAILS.into()),
        // 7: the collision rate grows as f^2
        ("claim 7 broken", Bed { rate_power: 2.0, ..t.clone() }, 7, FAILS.into()),
        // 8: a bump on K at 0.45 of the model's peak: the measured peak moves onto it, the
        // oscillator's fit (alpha and f_k held) does not follow
        ("claim 8 broken", Bed { bump: 1.5, ..t.clone() }, 8, FAILS.into()),
    ];
    for (what, bed, claim, want) in cases {
        only(what, &verdicts(what, &bed), claim, &want);
    }
}

#[test]
fn a_bed_at_the_edge_of_a_claim_leaves_it_unresolved() {
    // Each bed puts one claim's true statistic on its criterion's edge (or swamps it in its
    // own errors), with the same 2% noise: the interval must straddle the edge.
    let t = TRUE_BED;
    // 1: K at the last two frequencies equal: the interior maximum exceeds the ends by 0 (the
    // peak is then at the edge for claims 2's k_n part and 8 too)
    let what = "claim 1 at its edge";
    let v = verdicts(what, &Bed { a0: a0_at_claim_1_edge(), ..t.clone() });
    assert_eq!(v[0], UNRESOLVED, "{what}");
    three_to_seven_hold(what, &v);
    let cases: [(&str, Bed, usize, String); 7] = [
        // 2: k_n does not scale K: d ln K_max / d ln k_n = 0, the criterion's edge
        ("claim 2 at its edge", Bed { kn_power: 0.0, ..t.clone() }, 2, claim2(HOLDS, UNRESOLVED)),
        // 3: K grows as A^0.05: a 3% rise per step under 2% errors
        ("claim 3 at its edge", Bed { amp_power: 0.05, ..t.clone() }, 3, UNRESOLVED.into()),
        // 4: K_rot = 0.2 K with 100% errors of its own
        ("claim 4 swamped", Bed { rel_rot: 1.0, ..t.clone() }, 4, UNRESOLVED.into()),
        // 5: K_v below f_1 at exactly 0.1 of its largest value
        ("claim 5 at its edge", Bed { vane_floor: 0.1, ..t.clone() }, 5, UNRESOLVED.into()),
        // 6: tau_c ~ f^-0.87, the edge of -0.67 +- 0.2
        ("claim 6 at its edge", Bed { tau_power: -0.87, ..t.clone() }, 6, UNRESOLVED.into()),
        // 7: the rate grows as f^1.3, the edge of 1 +- 0.3
        ("claim 7 at its edge", Bed { rate_power: 1.3, ..t.clone() }, 7, UNRESOLVED.into()),
        // 3 again: K grows as A^0.1 (a 6% rise per step): still within the errors
        ("claim 3 near its edge", Bed { amp_power: 0.1, ..t.clone() }, 3, UNRESOLVED.into()),
    ];
    for (what, bed, claim, want) in cases {
        only(what, &verdicts(what, &bed), claim, &want);
    }
    // 8: a small a puts the model's peak near f_k = 1895 Hz, beyond the sweep: the measured
    // peak is the sweep's last point, and the model cannot be judged against it (claim 1 then
    // fails: no interior peak)
    let what = "claim 8 peak beyond the sweep";
    let v = verdicts(what, &Bed { a0: 5.0, ..t.clone() });
    assert_eq!(v[7], UNRESOLVED, "{what}");
    three_to_seven_hold(what, &v);
}

/// LAMMPS's sweeps of a bed as the report holds them.
fn lammps_of(r: Results, missing: usize) -> report::lammps_claims::LammpsSweeps {
    report::lammps_claims::LammpsSweeps {
        gamma_sweep: r.gamma_sweep,
        kn_sweep: r.kn_sweep,
        amp_sweep: r.amp_sweep,
        vane_sweep: r.vane_sweep,
        loop_s: 0.0,
        missing,
    }
}

#[test]
fn lammps_verdicts_come_from_lammps_points_by_the_same_functions() {
    let p = profile();
    let ours = TRUE_BED.results(&p);
    let verdicts_of = |lammps: Bed, missing: usize| -> Vec<String> {
        let mut r = TRUE_BED.results(&p);
        r.lammps_claims = Some(lammps_of(lammps.results(&p), missing));
        report::lammps_claims::rows(&p, &r).expect("LAMMPS has run").into_iter().map(|x| x.2).collect()
    };
    assert!(report::lammps_claims::rows(&p, &ours).is_none(), "no LAMMPS points: no LAMMPS column");
    // the same points in both codes: the same verdicts, but claim 6 (no tracers in LAMMPS)
    let same = verdicts_of(TRUE_BED, 0);
    let mine: Vec<String> = report::claims(&p, &ours).into_iter().map(|x| x.2).collect();
    for i in 0..8 {
        let want = if i == 5 { "not run" } else { mine[i].as_str() };
        assert_eq!(same[i], want, "claim {}", i + 1);
    }
    // LAMMPS's points with K_rot = 0.8 K and a collision rate ~ f^2: LAMMPS's claims 4 and 7
    // fail while vibrodem's hold
    let broken = verdicts_of(Bed { rot: 0.8, rate_power: 2.0, ..TRUE_BED }, 0);
    assert_eq!((broken[3].as_str(), broken[6].as_str()), (FAILS, FAILS));
    assert_eq!((mine[3].as_str(), mine[6].as_str()), (HOLDS, HOLDS));
    assert_eq!(broken[0], HOLDS, "claim 1 reads K alone");
    // a LAMMPS sweep with points missing is not judged
    assert!(verdicts_of(TRUE_BED, 3)
        .iter()
        .enumerate()
        .all(|(i, v)| v == if i == 5 { "not run" } else { "not judged" }));
}
