//! The generalised driven-damped oscillator of the paper (section VI, PHYSICS.md §5.8) and its
//! fit to K(f):
//!   <zdot^2>(f) = (A^2 f_k^4 (2 pi f)^2 / 2) / (4 a^2 f^(2(alpha+1)) + (f_k^2 - f^2)^2),
//!   K = m_eff <zdot^2> / 2,
//! f and f_k in Hz, A in m, a in Hz^(1-alpha). The peak solves f_k^4 - f^4 - 4 alpha a^2 f^(2(alpha+1)) = 0.

use anyhow::{bail, Result};

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    pub a: f64,
    pub alpha: f64,
    pub f_k_hz: f64,
    pub m_eff_kg: f64,
}

pub fn kinetic(p: &Params, amplitude_m: f64, f_hz: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * f_hz;
    let num = amplitude_m.powi(2) * p.f_k_hz.powi(4) * w * w / 2.0;
    let den = 4.0 * p.a * p.a * f_hz.powf(2.0 * (p.alpha + 1.0)) + (p.f_k_hz.powi(2) - f_hz * f_hz).powi(2);
    0.5 * p.m_eff_kg * num / den
}

/// The model's peak frequency (Hz), by bisection of the peak condition on (0, f_k).
pub fn peak_hz(p: &Params) -> f64 {
    let g = |f: f64| p.f_k_hz.powi(4) - f.powi(4) - 4.0 * p.alpha * p.a * p.a * f.powf(2.0 * (p.alpha + 1.0));
    let (mut lo, mut hi) = (0.0, p.f_k_hz);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Fit {
    pub params: Params,
    /// Standard errors of a, alpha (0 when fixed), f_k, m_eff.
    pub errors: [f64; 4],
    pub chi2_per_dof: f64,
    pub peak_hz: f64,
    pub iterations: usize,
}

/// Levenberg-Marquardt on ln K (the data span decades), from `start`; `fixed[i]` keeps parameter i
/// (a, alpha, f_k, m_eff) at its start value. Errors from the covariance (J^T J)^-1 scaled by the
/// residual variance.
///
/// Identifiability: when the damping term dominates the denominator at every f (the paper's
/// regime: 4 a^2 f^(2 alpha + 2) >> (f_k^2 - f^2)^2), K(f) depends on a and f_k only through
/// a / f_k^2; then fix f_k (as the paper's fit does) or the errors say the data cannot tell.
pub fn fit(f_hz: &[f64], k_j: &[f64], amplitude_m: f64, start: Params, fixed: [bool; 4]) -> Result<Fit> {
    let n = f_hz.len();
    let free: Vec<usize> = (0..4).filter(|&i| !fixed[i]).collect();
    if n <= free.len() {
        bail!("{n} points cannot fit {} parameters", free.len());
    }
    if k_j.iter().any(|k| !(*k > 0.0)) {
        bail!("K must be > 0 at every point to fit ln K");
    }
    // parameters in log space (all positive)
    let to_p = |q: &[f64; 4]| Params { a: q[0].exp(), alpha: q[1].exp(), f_k_hz: q[2].exp(), m_eff_kg: q[3].exp() };
    let mut q = [start.a.ln(), start.alpha.ln(), start.f_k_hz.ln(), start.m_eff_kg.ln()];
    let resid = |q: &[f64; 4]| -> Vec<f64> {
        let p = to_p(q);
        (0..n).map(|i| kinetic(&p, amplitude_m, f_hz[i]).ln() - k_j[i].ln()).collect()
    };
    let cost = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let mut r = resid(&q);
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    let mut it = 0;
    let m = free.len();
    let jac = |q: &[f64; 4], r: &[f64]| -> Vec<Vec<f64>> {
        free.iter()
            .map(|&j| {
                let mut qq = *q;
                let h = 1e-6 * q[j].abs().max(1.0);
                qq[j] += h;
                let r2 = resid(&qq);
                (0..n).map(|i| (r2[i] - r[i]) / h).collect()
            })
            .collect()
    };
    while it < 500 {
        it += 1;
        let jm = jac(&q, &r);
        let mut a = vec![vec![0.0; m]; m];
        let mut g = vec![0.0; m];
        for x in 0..m {
            for y in 0..m {
                a[x][y] = (0..n).map(|i| jm[x][i] * jm[y][i]).sum();
            }
            g[x] = -(0..n).map(|i| jm[x][i] * r[i]).sum::<f64>();
        }
        let mut improved = false;
        for _ in 0..30 {
            let mut aa = a.clone();
            for (x, row) in aa.iter_mut().enumerate() {
                row[x] *= 1.0 + lambda;
            }
            let Some(step) = solve(aa, g.clone()) else {
                lambda *= 10.0;
                continue;
            };
            let mut qn = q;
            for (x, &j) in free.iter().enumerate() {
                qn[j] += step[x];
            }
            let rn = resid(&qn);
            let cn = cost(&rn);
            if cn.is_finite() && cn < c {
                let done = (c - cn) < 1e-14 * c.max(1e-300);
                q = qn;
                r = rn;
                c = cn;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                if done {
                    it = 500;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    // covariance in log space -> relative errors
    let jm = jac(&q, &r);
    let mut a = vec![vec![0.0; m]; m];
    for x in 0..m {
        for y in 0..m {
            a[x][y] = (0..n).map(|i| jm[x][i] * jm[y][i]).sum();
        }
    }
    let s2 = c / (n - m) as f64;
    let p = to_p(&q);
    let vals = [p.a, p.alpha, p.f_k_hz, p.m_eff_kg];
    let mut errors = [0.0; 4];
    for (x, &j) in free.iter().enumerate() {
        let mut e = vec![0.0; m];
        e[x] = 1.0;
        let col = solve(a.clone(), e).unwrap_or(vec![f64::NAN; m]);
        errors[j] = vals[j] * (s2 * col[x]).max(0.0).sqrt();
    }
    Ok(Fit { params: p, errors, chi2_per_dof: s2, peak_hz: peak_hz(&p), iterations: it })
}

/// Gaussian elimination with partial pivoting.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().partial_cmp(&a[j][c].abs()).unwrap())?;
        if a[p][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            let (top, rest) = a.split_at_mut(r);
            for (x, y) in rest[0][c..n].iter_mut().zip(&top[c][c..n]) {
                *x -= f * y;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        x[r] = (b[r] - (r + 1..n).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    Some(x)
}

/// The measured peak: the largest K, refined by a parabola through it and its neighbours in ln f.
pub fn measured_peak_hz(f_hz: &[f64], k_j: &[f64]) -> Option<f64> {
    let i = (0..k_j.len()).max_by(|&a, &b| k_j[a].partial_cmp(&k_j[b]).unwrap())?;
    if i == 0 || i + 1 >= k_j.len() {
        return Some(f_hz[i]);
    }
    let (x0, x1, x2) = (f_hz[i - 1].ln(), f_hz[i].ln(), f_hz[i + 1].ln());
    let (y0, y1, y2) = (k_j[i - 1], k_j[i], k_j[i + 1]);
    let d = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
    if a >= 0.0 {
        return Some(f_hz[i]);
    }
    Some((-b / (2.0 * a)).exp())
}

/// Fits every group of rows of a sweep's points.csv (grouped by the swept keys other than `f`)
/// and writes fit.json beside it; returns a table for the terminal.
/// (f_hz, amplitude_m, K_J) rows by group of the other swept keys.
pub type KGroups = std::collections::BTreeMap<String, Vec<(f64, f64, f64)>>;

/// K(f) rows (f, A, K) of a sweep's points.csv, grouped by the other swept keys (the columns
/// between `index` and `frequency_hz`). Columns are found by name; a short or bad row is an
/// error naming the file, line and column.
pub fn read_k_of_f(path: &std::path::Path) -> Result<KGroups> {
    let mut rd = csv::Reader::from_path(path).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    let header: Vec<String> =
        rd.headers().map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?.iter().map(str::to_string).collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| anyhow::anyhow!("{}: no column `{name}` (a sweep's points.csv has it)", path.display()))
    };
    let (cf, ca, ck) = (col("frequency_hz")?, col("amplitude_m")?, col("K_J")?);
    // swept keys: the columns between index and frequency_hz
    let keys: Vec<usize> = (1..cf).filter(|&i| header[i] != "f").collect();
    let mut groups: KGroups = Default::default();
    for rec in rd.records() {
        let rec = rec.map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let num = |i: usize| -> Result<f64> {
            let v = rec.get(i).unwrap_or("");
            v.parse::<f64>().map_err(|_| {
                anyhow::anyhow!("{}:{line}: column `{}` = {v:?} is not a number", path.display(), header[i])
            })
        };
        let g =
            keys.iter().map(|&i| format!("{}={}", header[i], rec.get(i).unwrap_or(""))).collect::<Vec<_>>().join(" ");
        groups.entry(g).or_default().push((num(cf)?, num(ca)?, num(ck)?));
    }
    Ok(groups)
}

pub fn fit_points_csv(path: &std::path::Path, fix_alpha: Option<f64>, fix_fk_hz: Option<f64>) -> Result<String> {
    fit_groups(path, read_k_of_f(path)?, fix_alpha, fix_fk_hz)
}

/// Fits K(f) at amplitude `amp`, starting from the paper's fit with m_eff scaled to the data's
/// peak; alpha and f_k are held where given.
pub fn fit_k_of_f(f: &[f64], k: &[f64], amp: f64, fix_alpha: Option<f64>, fix_fk_hz: Option<f64>) -> Result<Fit> {
    let mp = measured_peak_hz(f, k).unwrap_or(f64::NAN);
    let mut start = Params {
        a: 100.0,
        alpha: fix_alpha.unwrap_or(2.0 / 3.0),
        f_k_hz: fix_fk_hz.unwrap_or(11905.0 / (2.0 * std::f64::consts::PI)),
        m_eff_kg: 0.9126,
    };
    let kmax = k.iter().cloned().fold(0.0, f64::max);
    let kmodel = kinetic(&start, amp, mp);
    start.m_eff_kg *= kmax / kmodel.max(1e-300);
    fit(f, k, amp, start, [false, fix_alpha.is_some(), fix_fk_hz.is_some(), false])
}

/// Fits every group of K(f) rows read from `path`; writes fit.json beside it.
pub fn fit_groups(
    path: &std::path::Path,
    groups: KGroups,
    fix_alpha: Option<f64>,
    fix_fk_hz: Option<f64>,
) -> Result<String> {
    let mut out = String::new();
    let mut js = Vec::new();
    for (g, mut rows) in groups {
        rows.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        let amp = rows[0].1;
        if rows.iter().any(|r| (r.1 - amp).abs() > 1e-12 * amp.abs().max(1e-30)) {
            bail!("group {g:?}: the amplitude varies; fit K(f) at fixed A");
        }
        let f: Vec<f64> = rows.iter().map(|r| r.0).collect();
        let k: Vec<f64> = rows.iter().map(|r| r.2).collect();
        let mp = measured_peak_hz(&f, &k).unwrap_or(f64::NAN);
        let r = fit_k_of_f(&f, &k, amp, fix_alpha, fix_fk_hz)?;
        let (p, e) = (&r.params, &r.errors);
        out += &format!(
            "{g}: a = {:.4e} +- {:.1e}, alpha = {:.4} +- {:.2}, f_k = {:.1} +- {:.1} Hz, m_eff = {:.4e} +- {:.1e} kg; ",
            p.a, e[0], p.alpha, e[1], p.f_k_hz, e[2], p.m_eff_kg, e[3]
        );
        out += &format!(
            "model peak {:.1} Hz, measured peak {mp:.1} Hz; chi2/dof (ln K) {:.3e}\n",
            r.peak_hz, r.chi2_per_dof
        );
        js.push(serde_json::json!({ "group": g, "fit": r, "measured_peak_hz": mp, "amplitude_m": amp }));
    }
    let dest = path.with_file_name("fit.json");
    crate::files::write_atomic(&dest, &serde_json::to_vec_pretty(&js)?)?;
    out += &format!("wrote {}\n", dest.display());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::insert::Rng;

    fn synthetic(truth: &Params, amp: f64, f: &[f64], seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        f.iter().map(|&x| kinetic(truth, amp, x) * (1.0 + 0.02 * (2.0 * rng.uniform() - 1.0))).collect()
    }

    /// Every free parameter within 4 sigma and within 50% of the truth, with an error below 25%
    /// of it; those in `tight` also within 5% with an error below 10% (a and alpha trade off
    /// against each other when the noise is 2%: measured 39% and 12% off, at 2 sigma).
    fn check(name: &str, p: [f64; 4], q: [f64; 4], e: [f64; 4], free: [bool; 4], tight: [bool; 4]) {
        for i in (0..4).filter(|&i| free[i]) {
            eprintln!("{name} parameter {i}: {:.5e} +- {:.1e} (true {:.5e})", p[i], e[i], q[i]);
            assert!((p[i] - q[i]).abs() < 4.0 * e[i] + 1e-9 * q[i], "{name} parameter {i} is beyond 4 sigma");
            assert!((p[i] / q[i] - 1.0).abs() < 0.5, "{name} parameter {i} is more than 50% off");
            assert!(e[i] < 0.25 * q[i], "{name} parameter {i}: its error +- {} is over 25%", e[i]);
            if tight[i] {
                assert!((p[i] / q[i] - 1.0).abs() < 0.05, "{name} parameter {i}: {} vs {}", p[i], q[i]);
                assert!(e[i] < 0.1 * q[i], "{name} parameter {i} is poorly determined: +- {}", e[i]);
            }
        }
    }

    #[test]
    fn oscillator_fit_recovers_its_parameters() {
        // Synthetic K(f) with 2% noise, 20 log-spaced frequencies, 20 Hz .. 4 kHz.
        let amp = 2.6e-5;
        let f: Vec<f64> = (0..20).map(|k| 20.0 * (200.0f64).powf(k as f64 / 19.0)).collect();
        let arr = |p: &Params| [p.a, p.alpha, p.f_k_hz, p.m_eff_kg];
        // (1) a resonance the data resolve: all four parameters free
        let truth = Params { a: 3.0, alpha: 2.0 / 3.0, f_k_hz: 500.0, m_eff_kg: 0.9126 };
        let k = synthetic(&truth, amp, &f, 5);
        let r = fit(&f, &k, amp, Params { a: 1.0, alpha: 0.5, f_k_hz: 300.0, m_eff_kg: 0.3 }, [false; 4]).unwrap();
        check("resolved", arr(&r.params), arr(&truth), r.errors, [true; 4], [false, false, true, true]);
        assert!((r.peak_hz / peak_hz(&truth) - 1.0).abs() < 0.02);
        // (2) the paper's overdamped regime (peak near 200 Hz, f_k = 1895 Hz): f_k fixed, the rest free
        let truth = Params { a: 321.0, alpha: 2.0 / 3.0, f_k_hz: 1894.7, m_eff_kg: 0.9126 };
        let k = synthetic(&truth, amp, &f[..16], 6);
        let start = Params { a: 100.0, alpha: 0.5, f_k_hz: 1894.7, m_eff_kg: 0.5 };
        let r = fit(&f[..16], &k, amp, start, [false, false, true, false]).unwrap();
        check("paper", arr(&r.params), arr(&truth), r.errors, [true, true, false, true], [false, false, false, true]);
        let mp = measured_peak_hz(&f[..16], &k).unwrap();
        eprintln!("model peak {:.1} Hz (true {:.1} Hz), measured {mp:.1} Hz", r.peak_hz, peak_hz(&truth));
        assert!((r.peak_hz / peak_hz(&truth) - 1.0).abs() < 0.03);
        assert!((mp / peak_hz(&truth) - 1.0).abs() < 0.1);
        // alpha held
        let fixed = fit(&f[..16], &k, amp, start, [false, true, true, false]).unwrap();
        assert_eq!((fixed.params.alpha, fixed.errors[1]), (0.5, 0.0));
    }

    #[test]
    fn points_csv_is_read_by_column_name_and_a_short_row_is_an_error() {
        let p = std::env::temp_dir().join(format!("vibrodem-points-{}.csv", std::process::id()));
        std::fs::write(
            &p,
            "index,gamma_n,frequency_hz,amplitude_m,S,K_J
0,2.9e7,100,2.6e-5,0.1,1e-4
1,2.9e7,200,2.6e-5,0.2,2e-4
",
        )
        .unwrap();
        let g = read_k_of_f(&p).unwrap();
        assert_eq!(g["gamma_n=2.9e7"], vec![(100.0, 2.6e-5, 1e-4), (200.0, 2.6e-5, 2e-4)]);
        std::fs::write(
            &p,
            "index,frequency_hz,amplitude_m,K_J
0,100,2.6e-5
",
        )
        .unwrap();
        let e = read_k_of_f(&p).unwrap_err().to_string();
        assert!(e.contains("vibrodem-points") && e.contains("fields"), "{e}");
        std::fs::write(
            &p,
            "index,frequency_hz,K_J
",
        )
        .unwrap();
        assert!(read_k_of_f(&p).unwrap_err().to_string().contains("no column `amplitude_m`"));
        let _ = std::fs::remove_file(&p);
    }
}
