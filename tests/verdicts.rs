//! The report's verdicts on sweeps of known shape (no GPU): a sweep built to obey a claim is
//! judged "holds", one built to break it "does not hold", and one whose errors swamp the
//! difference "not resolved".

use std::collections::BTreeMap;

use vibrodem::observe::analysis::Mean;
use vibrodem::report::{self, Profile, Results, VaneSweep};
use vibrodem::sweep::PointResult;

const A: f64 = 2.6e-5;
const G: f64 = 9.81;

/// How a synthetic bed responds: K(f, gamma_n, k_n, A) and the rest, each with relative error `rel`.
struct Bed {
    rel: f64,
    /// K grows as f^k_rise far below the peak (2: the paper's shape, rises and falls)
    monotone: bool,
    rate_power: f64,
}

impl Bed {
    fn peak_hz(gamma_n: f64) -> f64 {
        600.0 * (gamma_n / 2.9e7).powf(-0.2)
    }

    fn point(&self, index: usize, params: BTreeMap<String, f64>, f: f64, a: f64) -> PointResult {
        let gamma_n = params.get("gamma_n").copied().unwrap_or(2.9e7);
        let k_n = params.get("k_n").copied().unwrap_or(6.1e7);
        let x = f / Self::peak_hz(gamma_n);
        let shape = if self.monotone { x } else { x * x / (1.0 + x.powi(4)) };
        let k = 1e-4 * (k_n / 6.1e7).powf(0.3) * (a / A).powi(2) * shape;
        let m = |v: f64| Mean { mean: v, se: self.rel * v };
        let gamma = (2.0 * std::f64::consts::PI * f).powi(2) * a / G;
        let f1 = (G / a).sqrt() / (2.0 * std::f64::consts::PI);
        // the vane: still below f_1, a peak at 2 f_1 (f_2 moves with gamma_n), then decay
        let y = f / (2.0 * f1 * (gamma_n / 2.9e7).powf(-0.3));
        let k_v = if f < f1 { 1e-9 } else { 1e-6 * y * y / (1.0 + y.powi(4)) };
        PointResult {
            index,
            params,
            frequency_hz: f,
            amplitude_m: a,
            s: 0.0,
            gamma,
            k_j: m(k),
            k_plateau: true,
            k_rot_j: m(0.2 * k),
            vane_omega_rad_s: Some(m(1.0)),
            vane_k_v_j: Some(k_v),
            vane_k_v_se: Some(self.rel * k_v),
            // below Gamma = 1: a few chattering contacts a second, not the claim's regime
            floor_collisions_per_s: m(if gamma > 1.0 { 30.0 * f.powf(self.rate_power) } else { 5.0 }),
            power_in_w: m(1e-3),
            power_dissipated_w: m(1e-3),
            power_sliding_w: m(1e-4),
            lid_z_m: None,
            lid_peaks: Vec::new(),
            tau_c_s: (gamma > 1.0).then(|| 1e-2 * (f / 100.0).powf(-0.67)),
            s_c_m: None,
            v_xy_m_s: None,
            samples: 1000,
            window_s: 1.0,
            msd: Vec::new(),
        }
    }

    fn sweep(&self, outer: (&str, &[f64]), inner: (&str, &[f64])) -> Vec<PointResult> {
        let mut v = Vec::new();
        for &o in outer.1 {
            for &i in inner.1 {
                let params: BTreeMap<String, f64> = [(outer.0.to_string(), o), (inner.0.to_string(), i)].into();
                let f = params.get("f").copied().unwrap();
                let a = params.get("A").copied().unwrap_or(A);
                v.push(self.point(v.len(), params, f, a));
            }
        }
        v
    }

    fn results(&self, p: &Profile) -> Results {
        let vane = p.vane.as_ref().map(|v| self.sweep(("gamma_n", &v.gammas), ("f", &v.freqs))).unwrap_or_default();
        Results::of_sweeps(
            self.sweep(("gamma_n", &p.gammas), ("f", &p.freqs)),
            self.sweep(("k_n", &p.k_ns), ("f", &p.kn_freqs)),
            self.sweep(("f", &p.amp_freqs), ("A", &p.amps)),
            vane,
        )
    }
}

fn profile_with_vane() -> Profile {
    let mut p = report::profile("quick").unwrap();
    p.freqs = (0..12).map(|k| 25.0 * (1000f64 / 25.0).powf(k as f64 / 11.0)).collect();
    p.vane = Some(VaneSweep {
        scenario: "scenarios/paper/lid_vane.toml",
        freqs: (0..16).map(|k| 20.0 * (2000f64 / 20.0).powf(k as f64 / 15.0)).collect(),
        gammas: vec![2.9e6, 2.9e7],
    });
    p
}

fn verdicts(p: &Profile, bed: &Bed) -> Vec<String> {
    report::claims(p, &bed.results(p))
        .into_iter()
        .map(|(c, m, v)| {
            eprintln!("{c}\n    {m}\n    -> {v}");
            v
        })
        .collect()
}

#[test]
fn a_bed_that_obeys_the_claims_is_judged_to_hold_them() {
    let p = profile_with_vane();
    let v = verdicts(&p, &Bed { rel: 0.02, monotone: false, rate_power: 1.0 });
    for (i, claim) in [0, 2, 3, 4, 5, 6].into_iter().map(|i| (i, i + 1)) {
        assert_eq!(v[i], "holds", "claim {claim}");
    }
    assert_eq!(v[1], "gamma_n: holds; k_n: holds");
}

#[test]
fn a_bed_that_breaks_a_claim_is_judged_not_to_hold_it() {
    let p = profile_with_vane();
    // K rising with f to the end of the sweep: no peak (claim 1); the rate grows as f^2 (claim 7)
    let v = verdicts(&p, &Bed { rel: 0.02, monotone: true, rate_power: 2.0 });
    assert_eq!(v[0], "does not hold", "claim 1");
    assert_eq!(v[6], "does not hold", "claim 7");
}

#[test]
fn errors_that_swamp_a_claim_leave_it_unresolved() {
    let p = profile_with_vane();
    let v = verdicts(&p, &Bed { rel: 0.6, monotone: false, rate_power: 1.0 });
    assert_eq!(v[0], "not resolved: errors too large", "claim 1");
    assert_eq!(v[6], "not resolved: errors too large", "claim 7");
}

#[test]
fn the_quick_profile_says_it_cannot_judge_the_vane() {
    let p = report::profile("quick").unwrap();
    let rows = report::claims(&p, &Bed { rel: 0.02, monotone: false, rate_power: 1.0 }.results(&p));
    assert!(rows[4].1.contains("cannot judge") && rows[4].2 == "not judged", "{:?}", rows[4]);
}

/// A report written while sweeps are still running (`report --no-run`): the claims whose sweep
/// has not finished are not judged, naming the sweep, and the others are judged as usual.
#[test]
fn a_claim_whose_sweep_has_not_finished_is_not_judged() {
    let p = profile_with_vane();
    let bed = Bed { rel: 0.02, monotone: false, rate_power: 1.0 };
    let mut r = bed.results(&p);
    r.amp_sweep.truncate(r.amp_sweep.len() - 1);
    r.kn_sweep.clear();
    r.vane_sweep.truncate(7);
    let rows = report::claims(&p, &r);
    for i in [1, 2, 4] {
        assert_eq!(rows[i].2, "not judged", "claim {}: {:?}", i + 1, rows[i]);
    }
    assert!(rows[1].1.contains("k_n sweep has 0 of"), "{:?}", rows[1]);
    assert!(rows[2].1.contains("A sweep has 5 of its 6 points"), "{:?}", rows[2]);
    // the command that finishes it names the profile (without it, `report` runs the full one)
    assert!(rows[4].1.contains("vane sweep has 7 of its 32 points"), "{:?}", rows[4]);
    assert!(rows[4].1.contains("--profile quick --only vane"), "{:?}", rows[4]);
    assert_eq!(rows[0].2, "holds", "claim 1 has its sweep");
    assert_eq!(rows[3].2, "holds", "claim 4 has its sweep");
}

/// Where K_v does not fall to half its maximum within the sweep, f_2 is beyond it: the report
/// says so instead of printing NaN.
#[test]
fn an_f2_beyond_the_sweep_is_named_not_printed_as_nan() {
    let p = profile_with_vane();
    let bed = Bed { rel: 0.02, monotone: false, rate_power: 1.0 };
    let mut r = bed.results(&p);
    for x in r.vane_sweep.iter_mut().filter(|x| x.params.get("gamma_n") == Some(&2.9e6)) {
        // still rising at the last frequency
        x.vane_k_v_j = Some(1e-9 * x.frequency_hz);
        x.vane_k_v_se = Some(1e-12 * x.frequency_hz);
    }
    let rows = report::claims(&p, &r);
    assert!(!rows[4].1.contains("NaN"), "{:?}", rows[4]);
    assert!(rows[4].1.contains("f_2 = beyond 2000 Hz"), "{:?}", rows[4]);
    assert!(rows[4].1.contains("undefined, an f_2 lies beyond the sweep"), "{:?}", rows[4]);
}
