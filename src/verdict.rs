//! Verdicts with statistics: a claim of the paper is judged from a 95% confidence interval of
//! the statistic it is about, never from a bare number. A claim "x lies in [a, b]" holds when the
//! whole interval lies inside, does not hold when the interval lies wholly outside, and is not
//! resolved when the interval straddles an edge: the errors are then too large to say.
//!
//! Intervals come from a parametric bootstrap over the sweep's points: each point's mean is
//! redrawn from a normal distribution of its block-averaged standard error (different points
//! come from different runs, so their errors are independent), the statistic is recomputed, and
//! the 2.5% and 97.5% quantiles of the draws bound it. Where a point has no error of its own
//! (the cage time), the ordinary least-squares interval (Student t) is used instead.

use crate::scenario::insert::Rng;

/// Draws per bootstrap: the 2.5% quantile is then estimated from 100 draws below it.
pub const DRAWS: usize = 4000;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Holds,
    DoesNotHold,
    NotResolved,
}

impl Verdict {
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NotResolved => "not resolved: errors too large",
        }
    }

    /// Both parts of a claim: it holds if both hold, fails if either fails.
    pub fn and(self, other: Verdict) -> Verdict {
        match (self, other) {
            (Verdict::DoesNotHold, _) | (_, Verdict::DoesNotHold) => Verdict::DoesNotHold,
            (Verdict::Holds, Verdict::Holds) => Verdict::Holds,
            _ => Verdict::NotResolved,
        }
    }
}

/// A statistic and its two-sided 95% interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    /// The claim "the statistic lies in [a, b]".
    pub fn within(&self, a: f64, b: f64) -> Verdict {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            Verdict::NotResolved
        } else if self.lo >= a && self.hi <= b {
            Verdict::Holds
        } else if self.hi < a || self.lo > b {
            Verdict::DoesNotHold
        } else {
            Verdict::NotResolved
        }
    }

    /// The claim "the statistic exceeds a".
    pub fn above(&self, a: f64) -> Verdict {
        self.within(a, f64::MAX)
    }

    /// The claim "the statistic is below b".
    pub fn below(&self, b: f64) -> Verdict {
        self.within(f64::MIN, b)
    }

    /// "1.02 [0.95, 1.09]": `digits` significant digits of the largest of the three, the same
    /// decimals for all (scientific notation below 1e-2 and from 1e4).
    pub fn show(&self, digits: usize) -> String {
        let big = [self.value, self.lo, self.hi].iter().filter(|x| x.is_finite()).fold(0.0f64, |m, x| m.max(x.abs()));
        if big == 0.0 || (1e-2..1e4).contains(&big) {
            let mag = if big == 0.0 { 0 } else { big.log10().floor() as i32 };
            let d = (digits as i32 - 1 - mag).max(0) as usize;
            format!("{:.d$} [{:.d$}, {:.d$}]", self.value, self.lo, self.hi)
        } else {
            let p = digits.saturating_sub(1);
            format!("{:.p$e} [{:.p$e}, {:.p$e}]", self.value, self.lo, self.hi)
        }
    }
}

/// Standard normal draws (Box-Muller on SplitMix64): the same numbers for the same seed on
/// every platform, so a report's intervals are reproducible.
pub struct Normal {
    rng: Rng,
    spare: Option<f64>,
}

impl Normal {
    pub fn new(seed: u64) -> Self {
        Normal { rng: Rng::new(seed), spare: None }
    }

    pub fn draw(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u = 1.0 - self.rng.uniform(); // (0, 1]: ln is finite
        let v = self.rng.uniform();
        let r = (-2.0 * u.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * v).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let p = q * (sorted.len() - 1) as f64;
    let (i, t) = (p.floor() as usize, p - p.floor());
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - t) + sorted[i + 1] * t
    } else {
        sorted[i]
    }
}

/// The parametric bootstrap of `stat` over points with means `mean` and standard errors `se`.
/// Draws for which the statistic is not finite are left out (and counted in no quantile).
pub fn bootstrap(mean: &[f64], se: &[f64], seed: u64, stat: impl Fn(&[f64]) -> f64) -> Interval {
    let value = stat(mean);
    let mut z = Normal::new(seed);
    let mut draws: Vec<f64> = (0..DRAWS)
        .map(|_| {
            let y: Vec<f64> = mean.iter().zip(se).map(|(m, s)| m + s * z.draw()).collect();
            stat(&y)
        })
        .filter(|v| v.is_finite())
        .collect();
    if draws.len() < DRAWS / 2 {
        return Interval { value, lo: f64::NAN, hi: f64::NAN };
    }
    draws.sort_by(|a, b| a.total_cmp(b));
    Interval { value, lo: quantile(&draws, 0.025), hi: quantile(&draws, 0.975) }
}

/// Least-squares slope of ln y against ln x, weighted by `w` (all ones if None), over the points
/// where x and y are positive; NaN with fewer than two such points.
pub fn loglog_slope(x: &[f64], y: &[f64], w: Option<&[f64]>) -> f64 {
    let pts: Vec<(f64, f64, f64)> = (0..x.len())
        .filter(|&i| x[i] > 0.0 && y[i] > 0.0)
        .map(|i| (x[i].ln(), y[i].ln(), w.map(|w| w[i]).unwrap_or(1.0)))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| p.2 * (p.0 - mx) * (p.1 - my)).sum();
    sxy / sxx
}

/// The log-log slope of y(x) with its bootstrap interval; each point weighted by the inverse
/// variance of its ln y, (y / se)^2.
pub fn loglog_slope_interval(x: &[f64], y: &[f64], se: &[f64], seed: u64) -> Interval {
    let w: Vec<f64> = y.iter().zip(se).map(|(y, s)| if *s > 0.0 { (y / s).powi(2) } else { 1.0 }).collect();
    bootstrap(y, se, seed, |yy| loglog_slope(x, yy, Some(&w)))
}

/// Two-sided 97.5% quantile of Student's t with `df` degrees of freedom.
pub fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => T[df - 1],
        _ => 1.96 + 2.4 / df as f64,
    }
}

/// Ordinary least-squares log-log slope with its Student-t 95% interval (the scatter of the
/// points about the line is their only error); needs three points.
pub fn loglog_slope_ols(x: &[f64], y: &[f64]) -> Interval {
    let (lx, ly): (Vec<f64>, Vec<f64>) =
        x.iter().zip(y).filter(|(a, b)| **a > 0.0 && **b > 0.0).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let n = lx.len();
    let value = loglog_slope(x, y, None);
    if n < 3 {
        return Interval { value, lo: f64::NAN, hi: f64::NAN };
    }
    let mx = lx.iter().sum::<f64>() / n as f64;
    let my = ly.iter().sum::<f64>() / n as f64;
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    let rss: f64 = lx.iter().zip(&ly).map(|(a, b)| (b - my - value * (a - mx)).powi(2)).sum();
    let se = (rss / (n - 2) as f64 / sxx).sqrt();
    let h = t975(n - 2) * se;
    Interval { value, lo: value - h, hi: value + h }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_where_the_interval_lies() {
        let i = |lo, hi| Interval { value: 0.5 * (lo + hi), lo, hi };
        assert_eq!(i(0.8, 1.2).within(0.7, 1.3), Verdict::Holds);
        assert_eq!(i(1.4, 1.6).within(0.7, 1.3), Verdict::DoesNotHold);
        assert_eq!(i(0.1, 0.5).within(0.7, 1.3), Verdict::DoesNotHold);
        assert_eq!(i(1.2, 1.4).within(0.7, 1.3), Verdict::NotResolved);
        assert_eq!(i(0.1, 0.2).above(0.0), Verdict::Holds);
        assert_eq!(i(-0.1, 0.2).above(0.0), Verdict::NotResolved);
        assert_eq!(i(f64::NAN, f64::NAN).above(0.0), Verdict::NotResolved);
        assert_eq!(Verdict::Holds.and(Verdict::NotResolved), Verdict::NotResolved);
        assert_eq!(Verdict::NotResolved.and(Verdict::DoesNotHold), Verdict::DoesNotHold);
        assert_eq!(Verdict::Holds.and(Verdict::Holds), Verdict::Holds);
    }

    #[test]
    fn intervals_print_with_common_decimals() {
        let i = |value, lo, hi| Interval { value, lo, hi };
        assert_eq!(i(-0.213, -0.25, -0.18).show(2), "-0.21 [-0.25, -0.18]");
        assert_eq!(i(598.3, 573.1, 629.0).show(3), "598 [573, 629]");
        assert_eq!(i(6e-15, -0.01, 0.012).show(2), "0.000 [-0.010, 0.012]");
        assert_eq!(i(1.57e-5, 1.41e-5, 1.81e-5).show(3), "1.57e-5 [1.41e-5, 1.81e-5]");
    }

    #[test]
    fn normal_draws_have_unit_variance() {
        let mut z = Normal::new(1);
        let v: Vec<f64> = (0..200_000).map(|_| z.draw()).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64;
        let tail = v.iter().filter(|x| x.abs() > 1.96).count() as f64 / v.len() as f64;
        assert!(m.abs() < 0.01 && (var - 1.0).abs() < 0.01 && (tail - 0.05).abs() < 0.003, "{m} {var} {tail}");
    }

    /// The bootstrap interval of a weighted slope has the width the analytic weighted
    /// least-squares error gives, and covers the true slope 95% of the time.
    #[test]
    fn bootstrap_slope_interval_has_its_stated_coverage() {
        let x: Vec<f64> = (0..8).map(|k| 25.0 * 1.7f64.powi(k)).collect();
        let truth = 0.9;
        let mut noise = Normal::new(7);
        let (mut covered, trials) = (0, 300);
        let mut width_ratio = 0.0;
        for t in 0..trials {
            let rel: Vec<f64> = (0..x.len()).map(|k| 0.02 + 0.01 * k as f64).collect();
            let y: Vec<f64> = x.iter().zip(&rel).map(|(x, r)| 3.0 * x.powf(truth) * (1.0 + r * noise.draw())).collect();
            let se: Vec<f64> = y.iter().zip(&rel).map(|(y, r)| y * r).collect();
            let i = loglog_slope_interval(&x, &y, &se, t as u64);
            covered += (i.lo <= truth && truth <= i.hi) as usize;
            // analytic: var(slope) = 1 / sum w (ln x - mean)^2 with w = 1 / rel^2
            let w: Vec<f64> = rel.iter().map(|r| 1.0 / (r * r)).collect();
            let sw: f64 = w.iter().sum();
            let mx = x.iter().zip(&w).map(|(x, w)| w * x.ln()).sum::<f64>() / sw;
            let sxx: f64 = x.iter().zip(&w).map(|(x, w)| w * (x.ln() - mx).powi(2)).sum();
            width_ratio += (i.hi - i.lo) / (2.0 * 1.96 / sxx.sqrt()) / trials as f64;
        }
        let coverage = covered as f64 / trials as f64;
        eprintln!("coverage {coverage}, width / analytic {width_ratio:.3}");
        assert!((0.91..=0.99).contains(&coverage), "coverage {coverage}");
        assert!((width_ratio - 1.0).abs() < 0.08, "width / analytic {width_ratio}");
    }

    #[test]
    fn ols_interval_has_its_stated_coverage() {
        let x: Vec<f64> = (0..5).map(|k| 100.0 * 1.5f64.powi(k)).collect();
        let truth = -0.67;
        let mut noise = Normal::new(11);
        let trials = 2000;
        let covered = (0..trials)
            .filter(|_| {
                let y: Vec<f64> = x.iter().map(|x| x.powf(truth) * (0.1 * noise.draw()).exp()).collect();
                let i = loglog_slope_ols(&x, &y);
                i.lo <= truth && truth <= i.hi
            })
            .count();
        let coverage = covered as f64 / trials as f64;
        assert!((0.935..=0.965).contains(&coverage), "coverage {coverage}");
        assert!(loglog_slope_ols(&x[..2], &x[..2]).lo.is_nan(), "two points have no interval");
    }
}
