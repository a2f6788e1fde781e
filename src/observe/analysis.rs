//! Reductions of sampled series into the paper's observables (PHYSICS.md §4): block-averaged
//! means with standard errors, the tracers' XY mean-squared displacement with the cage size and
//! trapping time, and power spectra.

use rustfft::{num_complex::Complex, FftPlanner};

/// A mean and its standard error. An unmeasured one is NaN, which JSON writes as null: null
/// reads back as NaN.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mean {
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub se: f64,
}

fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Mean with a block-averaging standard error (Flyvbjerg & Petersen 1989): the series is halved
/// into pair averages level after level; at each level with at least 16 blocks the naive error of
/// the block means is computed, and the largest of these is returned (the plateau, or a
/// conservative bound when the series is too short to reach it).
pub fn block_mean(x: &[f64]) -> Mean {
    let n = x.len();
    if n == 0 {
        return Mean { mean: f64::NAN, se: f64::NAN };
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Mean { mean, se: f64::NAN };
    }
    let mut level: Vec<f64> = x.to_vec();
    let mut best: f64 = 0.0;
    loop {
        let m = level.len();
        if m < 16 && best > 0.0 {
            break;
        }
        let mu = level.iter().sum::<f64>() / m as f64;
        let var = level.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (m as f64 - 1.0);
        best = best.max((var / m as f64).sqrt());
        if m < 32 {
            break;
        }
        level = level.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
    }
    Mean { mean, se: best }
}

/// Has the block-averaging error of `x` reached its plateau? The errors of successive levels
/// (as in `block_mean`) grow while the blocks are shorter than the correlation time and level
/// off once they are longer; the plateau is taken as reached when the last level's error exceeds
/// the one before by less than its own statistical uncertainty, e / sqrt(2 (m - 1)) for m
/// blocks. A series too short for two levels of at least 16 blocks has not reached it.
pub fn block_plateau(x: &[f64]) -> bool {
    let mut level: Vec<f64> = x.to_vec();
    let mut errs: Vec<(f64, usize)> = Vec::new();
    while level.len() >= 16 {
        let m = level.len();
        let mu = level.iter().sum::<f64>() / m as f64;
        let var = level.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (m as f64 - 1.0);
        errs.push(((var / m as f64).sqrt(), m));
        level = level.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
    }
    match errs.as_slice() {
        [.., (prev, _), (last, m)] => last - prev < last / (2.0 * (*m as f64 - 1.0)).sqrt(),
        _ => false,
    }
}

/// Log-spaced lags 1, 2, 3, 4, 6, 8, 11, ... up to `max` (in samples).
pub fn log_lags(max: usize) -> Vec<usize> {
    let mut v = Vec::new();
    let mut l = 1.0f64;
    while (l as usize) <= max {
        let k = l as usize;
        if v.last() != Some(&k) {
            v.push(k);
        }
        l *= 1.33;
    }
    v
}

/// XY mean-squared displacement <|r(t0 + lag) - r(t0)|^2>, averaged over every time origin and
/// every tracer. `xy[tracer][sample]`, samples `dt_s` apart. Returns (lag in s, MSD in m^2).
pub fn msd(xy: &[Vec<[f64; 2]>], dt_s: f64) -> Vec<(f64, f64)> {
    let n = xy.iter().map(|t| t.len()).min().unwrap_or(0);
    let mut out = Vec::new();
    for lag in log_lags(n / 2) {
        let mut sum = 0.0;
        let mut cnt = 0usize;
        for tr in xy {
            for t0 in 0..n - lag {
                let (a, b) = (tr[t0], tr[t0 + lag]);
                sum += (b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2);
                cnt += 1;
            }
        }
        out.push((lag as f64 * dt_s, sum / cnt.max(1) as f64));
    }
    out
}

/// The end of the ballistic regime: the first lag where the local slope d ln MSD / d ln t falls
/// below 1 (ballistic is 2, diffusive 1, caged 0). Returns (tau_c in s, S_c = sqrt(MSD) in m), the
/// point found by log-linear interpolation of the slope between lags. None if the slope never
/// falls below 1 in the window (the cage is not resolved).
pub fn cage(msd: &[(f64, f64)]) -> Option<(f64, f64)> {
    let mut prev: Option<(f64, f64, f64)> = None; // (ln t mid, slope, ln msd mid)
    for w in msd.windows(2) {
        let (t0, m0) = w[0];
        let (t1, m1) = w[1];
        if m0 <= 0.0 || m1 <= 0.0 {
            continue;
        }
        let s = (m1 / m0).ln() / (t1 / t0).ln();
        let lt = 0.5 * (t0.ln() + t1.ln());
        let lm = 0.5 * (m0.ln() + m1.ln());
        if s < 1.0 {
            let (lt, lm) = match prev {
                Some((pt, ps, pm)) if ps >= 1.0 => {
                    let u = (ps - 1.0) / (ps - s);
                    (pt + u * (lt - pt), pm + u * (lm - pm))
                }
                _ => (lt, lm),
            };
            return Some((lt.exp(), lm.exp().sqrt()));
        }
        prev = Some((lt, s, lm));
    }
    None
}

/// One-sided amplitude spectrum of `x` sampled every `dt_s` (mean removed, rectangular window):
/// (frequency in Hz, amplitude) with a sinusoid of amplitude a on a bin showing a.
pub fn amplitude_spectrum(x: &[f64], dt_s: f64) -> Vec<(f64, f64)> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = x.iter().map(|v| Complex::new(v - mean, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    (1..=n / 2).map(|k| (k as f64 / (n as f64 * dt_s), 2.0 * buf[k].norm() / n as f64)).collect()
}

/// The `k` largest local maxima of a spectrum, highest first.
pub fn peaks(spec: &[(f64, f64)], k: usize) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = (1..spec.len().saturating_sub(1))
        .filter(|&i| spec[i].1 > spec[i - 1].1 && spec[i].1 >= spec[i + 1].1)
        .map(|i| spec[i])
        .collect();
    p.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap());
    p.truncate(k);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unmeasured_mean_survives_json() {
        let m = Mean { mean: f64::NAN, se: 0.5 };
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(text, r#"{"mean":null,"se":0.5}"#);
        let back: Mean = serde_json::from_str(&text).unwrap();
        assert!(back.mean.is_nan() && back.se == 0.5);
    }
}
