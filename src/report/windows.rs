//! The window study: every point of the profile's sweeps whose K error did not reach its
//! block-averaging plateau, run again with a longer window (`WindowStudy::long_window_s`) from
//! the same settled state; and claim 6's cage time looked for at finer sampling and in longer
//! windows (`CageStudy`). Both are resumable sweeps under `work/windows` and `work/cage`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Result;

use super::{claims, run_sweep, settled, Profile, Results};
use crate::gpu::Gpu;
use crate::sweep::{self, Axis, PointResult};

/// What the window study of a profile runs.
pub struct WindowStudy {
    /// the window (s) the points without a plateau are rerun with
    pub long_window_s: f64,
    /// claim 6's cage study at the typical gamma_n; None where the profile has none
    pub cage: Option<CageStudy>,
}

/// Claim 6's cage time looked for where the profile's window finds none: at finer sampling
/// (`fine_every` steps between samples, a `fine_window_s` window) at `fine_freqs`, and in each of
/// `windows` (s, frequencies) at the profile's sampling.
pub struct CageStudy {
    pub fine_every: u64,
    pub fine_window_s: f64,
    pub fine_freqs: Vec<f64>,
    pub windows: Vec<(f64, Vec<f64>)>,
}

/// The reruns: each point as first run and as rerun with the longer window, by part.
pub struct Windows {
    pub reruns: Vec<(&'static str, PointResult, PointResult)>,
    /// points not rerun yet
    pub missing: usize,
    /// the cage study's runs: (what, its points)
    pub cage: Vec<(String, Vec<PointResult>)>,
    /// the longer cage runs' K by consecutive blocks of `BLOCK_S`: (what, f in Hz, block means in J)
    pub k_blocks: Vec<(String, f64, Vec<f64>)>,
}

/// The block length (s) over which the long runs' K is shown in sequence.
const BLOCK_S: f64 = 0.1;

/// K's means over consecutive whole blocks of `BLOCK_S` from a sweep point's series (t_s, K_J).
fn k_blocks(path: &Path) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col =
        |n: &str| head.iter().position(|h| *h == n).ok_or_else(|| anyhow::anyhow!("{}: no column {n}", path.display()));
    let (ct, ck) = (col("t_s")?, col("K_J")?);
    let rows: Vec<(f64, f64)> = lines
        .filter_map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            Some((v.get(ct)?.parse().ok()?, v.get(ck)?.parse().ok()?))
        })
        .collect();
    let Some(&(t0, _)) = rows.first() else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    let mut k = 0;
    loop {
        let blk: Vec<f64> = rows
            .iter()
            .filter(|(t, _)| *t >= t0 + k as f64 * BLOCK_S && *t < t0 + (k + 1) as f64 * BLOCK_S)
            .map(|x| x.1)
            .collect();
        // whole blocks only: the last, cut by the window's end, is left out
        let dt = rows.get(1).map(|r| r.0 - t0).unwrap_or(BLOCK_S);
        if (blk.len() as f64) < 0.99 * BLOCK_S / dt {
            break;
        }
        out.push(blk.iter().sum::<f64>() / blk.len() as f64);
        k += 1;
    }
    Ok(out)
}

const PARTS: [&str; 4] = ["gamma_n", "k_n", "A", "vane"];

fn part_of<'a>(r: &'a Results, part: &str) -> &'a [PointResult] {
    match part {
        "gamma_n" => &r.gamma_sweep,
        "k_n" => &r.kn_sweep,
        "A" => &r.amp_sweep,
        _ => &r.vane_sweep,
    }
}

fn rerun_dir(work: &Path, part: &str, index: usize) -> PathBuf {
    work.join("windows").join(part).join(format!("p{index:04}"))
}

/// The profile's `--set` with the window replaced (and the sampling, where `every` is given).
fn with_window(set: &[String], window_s: f64, every: Option<u64>) -> Vec<String> {
    let mut s: Vec<String> = set
        .iter()
        .filter(|x| !x.starts_with("sweep.window_s=") && !x.starts_with("run.sample_every="))
        .cloned()
        .collect();
    s.push(format!("sweep.window_s={window_s}"));
    if let Some(e) = every {
        s.push(format!("run.sample_every={e}"));
    }
    s
}

/// One run of the cage study: what it is, its folder under work/cage, its window (s), its
/// sampling (steps; None: the profile's) and its frequencies.
type CageRun = (String, String, f64, Option<u64>, Vec<f64>);

fn cage_runs(c: &CageStudy) -> Vec<CageRun> {
    let mut v = vec![(
        format!("sampled every {} steps, {} s window", c.fine_every, c.fine_window_s),
        format!("fine_{}", c.fine_every),
        c.fine_window_s,
        Some(c.fine_every),
        c.fine_freqs.clone(),
    )];
    for (w, f) in &c.windows {
        v.push((format!("sampled as the profile, {w} s window"), format!("window_{w}"), *w, None, f.clone()));
    }
    v
}

/// Runs (or resumes, or reads back) the window study of `p`, after the sweeps it reruns.
pub fn run(gpu: &Gpu, p: &Profile, work: &Path) -> Result<Option<Windows>> {
    let Some(study) = &p.windows else { return Ok(None) };
    // the sweeps' points only: `finished` would also redraw their figures and refit
    let part = |d: &str| sweep::finished_points(&work.join(d));
    let r = Results::of_sweeps(part("gamma_n")?, part("k_n")?, part("A")?, part("vane")?);
    // the cage study first: it is the cheaper, and claim 6 hangs on it
    if let Some(c) = &study.cage {
        let st = settled(gpu, p.scenario, &p.set, &work.join("bed.state"))?;
        for (what, dir, window, every, freqs) in cage_runs(c) {
            let set = with_window(&p.set, window, every);
            let axes = [
                Axis { key: "gamma_n".into(), values: vec![super::TYPICAL_GAMMA_N] },
                Axis { key: "f".into(), values: freqs },
            ];
            eprintln!("cage study: {what}");
            run_sweep(gpu, p.scenario, &set, &axes, &st, &work.join("cage").join(&dir), p.checkpoint_every)?;
        }
    }
    for part in PARTS {
        let (scenario, state) = match part {
            "vane" => match &p.vane {
                Some(v) => (v.scenario, "vane.state"),
                None => continue,
            },
            _ => (p.scenario, "bed.state"),
        };
        let set = with_window(&p.set, study.long_window_s, None);
        let st = settled(gpu, scenario, &p.set, &work.join(state))?;
        for pt in part_of(&r, part).iter().filter(|x| !x.k_plateau) {
            let axes: Vec<Axis> = pt.params.iter().map(|(k, v)| Axis { key: k.clone(), values: vec![*v] }).collect();
            eprintln!("window study: {part} point {} {:?}, window {} s", pt.index, pt.params, study.long_window_s);
            run_sweep(gpu, scenario, &set, &axes, &st, &rerun_dir(work, part, pt.index), p.checkpoint_every)?;
        }
    }
    finished(p, work, &r)
}

/// The window study's runs finished so far (None where the profile has none or none has run).
pub fn finished(p: &Profile, work: &Path, r: &Results) -> Result<Option<Windows>> {
    let Some(study) = &p.windows else { return Ok(None) };
    let mut w = Windows { reruns: Vec::new(), missing: 0, cage: Vec::new(), k_blocks: Vec::new() };
    for part in PARTS {
        for pt in part_of(r, part).iter().filter(|x| !x.k_plateau) {
            match sweep::finished_points(&rerun_dir(work, part, pt.index))?.into_iter().next() {
                Some(long) => w.reruns.push((part, pt.clone(), long)),
                None => w.missing += 1,
            }
        }
    }
    if let Some(c) = &study.cage {
        for (what, dir, _, _, freqs) in cage_runs(c) {
            let pts = sweep::finished_points(&work.join("cage").join(&dir))?;
            if pts.len() == freqs.len() {
                if pts.first().is_some_and(|x| x.window_s >= 4.0 * BLOCK_S) {
                    for x in &pts {
                        let series = work.join("cage").join(&dir).join("series").join(format!("p{:04}.csv", x.index));
                        w.k_blocks.push((what.clone(), x.frequency_hz, k_blocks(&series)?));
                    }
                }
                w.cage.push((what, pts));
            }
        }
    }
    Ok((!w.reruns.is_empty() || !w.cage.is_empty()).then_some(w))
}

/// The results with each rerun point in place of its first run.
fn substituted(r: &Results, w: &Windows) -> Results {
    let swap = |part: &str, v: &[PointResult]| -> Vec<PointResult> {
        v.iter()
            .map(|x| {
                w.reruns
                    .iter()
                    .find(|(pp, first, _)| *pp == part && first.index == x.index)
                    .map(|(_, _, long)| PointResult { index: x.index, ..long.clone() })
                    .unwrap_or_else(|| x.clone())
            })
            .collect()
    };
    Results::of_sweeps(
        swap("gamma_n", &r.gamma_sweep),
        swap("k_n", &r.kn_sweep),
        swap("A", &r.amp_sweep),
        swap("vane", &r.vane_sweep),
    )
}

/// The window study's section: each rerun point's K and plateau in both windows, the claims
/// judged again with the longer windows in place, and the cage study.
pub fn write_section(s: &mut String, p: &Profile, r: &Results) {
    let _ = writeln!(s, "\n## Windows: the points without a plateau, and the cage time\n");
    let Some(study) = &p.windows else {
        let _ = writeln!(s, "This profile has no window study.");
        return;
    };
    let Some(w) = &r.windows else {
        let _ = writeln!(s, "Not run: `vibrodem report --profile {} --only windows`.", p.name);
        return;
    };
    let _ = writeln!(
        s,
        "Each point whose K error had not reached its block-averaging plateau, run again from the same settled state \
         with a {} s window (the same transient), by `vibrodem report --profile {} --only windows`{}.\n",
        study.long_window_s,
        p.name,
        if w.missing > 0 { format!(" ({} points not rerun yet)", w.missing) } else { String::new() }
    );
    let _ = writeln!(
        s,
        "| sweep | point | f (Hz) | K, first window (J) | plateau | K, {} s window (J) | plateau | samples | change of K |\n|---|---|---|---|---|---|---|---|---|",
        study.long_window_s
    );
    let yn = |b: bool| if b { "yes" } else { "no" };
    let mut still = Vec::new();
    for (part, first, long) in &w.reruns {
        let params = first
            .params
            .iter()
            .filter(|(k, _)| k.as_str() != "f")
            .map(|(k, v)| format!("{k} {v:.3e}"))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            s,
            "| {part} | {params} | {:.0} | {:.4e} +- {:.1e} | {} | {:.4e} +- {:.1e} | {} | {} | {:+.1}% |",
            first.frequency_hz,
            first.k_j.mean,
            first.k_j.se,
            yn(first.k_plateau),
            long.k_j.mean,
            long.k_j.se,
            yn(long.k_plateau),
            long.samples,
            100.0 * (long.k_j.mean / first.k_j.mean - 1.0)
        );
        if !long.k_plateau {
            still.push(format!("{params} at {:.0} Hz ({part} sweep)", first.frequency_hz));
        }
    }
    let change: Vec<f64> = w.reruns.iter().map(|(_, a, b)| 100.0 * (b.k_j.mean / a.k_j.mean - 1.0)).collect();
    if !change.is_empty() {
        let _ = writeln!(
            s,
            "\nK moves by {:+.1}% .. {:+.1}% from the first window to the longer one: where \
             it falls, the bed is still settling after the {} transient (its K drifts down over the first second), and \
             a drifting mean has no plateau; such a point needs a longer transient before its window, not only a \
             longer window.",
            change.iter().cloned().fold(f64::INFINITY, f64::min),
            change.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            p.set
                .iter()
                .find(|x| x.starts_with("sweep.transient_s="))
                .map(|x| format!("{} s", &x[18..]))
                .unwrap_or("profile's".into())
        );
    }
    let _ = writeln!(
        s,
        "\n{} of {} rerun points reach the plateau in {} s.{}\n",
        w.reruns.len() - still.len(),
        w.reruns.len(),
        study.long_window_s,
        if still.is_empty() {
            String::new()
        } else {
            format!(
                " Still without it: {}; each needs a longer transient where K drifts, and a window longer than {} s \
                 (the plateau's test needs the error flat over the last two of at least four block levels of 16 or \
                 more blocks).",
                still.join("; "),
                study.long_window_s
            )
        }
    );
    if !w.reruns.is_empty() {
        let long = substituted(r, w);
        let (a, b) = (claims(p, r), claims(p, &long));
        let _ = writeln!(
            s,
            "The claims judged again with the {} rerun points in place of their first runs{}:\n\n| claim | first \
             windows | with the longer windows |\n|---|---|---|",
            w.reruns.len(),
            if w.missing > 0 { format!(" ({} points without a plateau not rerun)", w.missing) } else { String::new() }
        );
        for (x, y) in a.iter().zip(&b) {
            let _ = writeln!(s, "| {} | {} | {} |", x.0, x.2, y.2);
        }
    }
    if let Some(c) = &study.cage {
        let _ = writeln!(
            s,
            "\nClaim 6's cage time (the first lag where the XY MSD's local slope falls below 1, the end of the \
             ballistic regime), gamma_n = 2.9e7, looked for at finer sampling ({} steps = {:.2} ms) and in longer \
             windows; the local slopes at the shortest and longest lags say what the MSD does, and the slope's first \
             minimum (the end of the ballistic regime where the slope never falls below 1) is given with the drive's \
             period T = 1/f:\n\n| run | f (Hz) | tau_c (s) | S_c (m) | slope at the first lags | slope at the last lags | \
             longest lag (s) | slope's first minimum: lag (s), slope, lag / T | K (J), plateau |\n|---|---|---|---|---|---|---|---|---|",
            c.fine_every,
            c.fine_every as f64 * 2.7e-3
        );
        let mut scaling = Vec::new();
        for (what, pts) in &w.cage {
            let (i, n) = minimum_scaling(pts);
            if n >= 3 {
                scaling.push(format!("{what}: lag ~ f^{} over {n} points", i.show(2)));
            }
            for x in pts {
                let sl = slopes(&x.msd);
                let show = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ");
                let n = sl.len();
                let _ = writeln!(
                    s,
                    "| {what} | {:.0} | {} | {} | {} | {} | {:.3} | {} | {:.3e}, {} |",
                    x.frequency_hz,
                    x.tau_c_s.map(|t| format!("{t:.2e}")).unwrap_or("-".into()),
                    x.s_c_m.map(|t| format!("{t:.2e}")).unwrap_or("-".into()),
                    show(&sl[..n.min(3)]),
                    show(&sl[n.saturating_sub(3)..]),
                    x.msd.last().map(|m| m.0).unwrap_or(f64::NAN),
                    slope_minimum(&x.msd)
                        .map(|(t, k)| format!("{t:.2e}, {k:.2}, {:.2}", t * x.frequency_hz))
                        .unwrap_or("-".into()),
                    x.k_j.mean,
                    yn(x.k_plateau)
                );
            }
        }
        if !w.k_blocks.is_empty() {
            let _ = writeln!(
                s,
                "\nK (J) over consecutive {BLOCK_S} s blocks of the longer runs, from the end of the transient: how \
                 long the bed takes to settle into its driven state, and how slow its slowest swing is (a plateau \
                 needs 16 or more blocks longer than that swing):\n"
            );
            for (what, f, b) in &w.k_blocks {
                let shown: Vec<String> = b.iter().map(|k| format!("{k:.3e}")).collect();
                let _ = writeln!(s, "- {what}, {f:.0} Hz: {}", shown.join(", "));
            }
        }
        if !scaling.is_empty() {
            let _ = writeln!(
                s,
                "\nThe slope's first minimum against f (least squares, 95% Student t interval; the paper's tau_c ~ \
                 f^-0.67): {}.",
                scaling.join("; ")
            );
        }
    }
}

/// The log-log slope of the slope's first minimum against f over a cage run's points (least
/// squares, Student t interval), and how many points have one.
pub fn minimum_scaling(pts: &[PointResult]) -> (crate::verdict::Interval, usize) {
    let (f, t): (Vec<f64>, Vec<f64>) =
        pts.iter().filter_map(|x| slope_minimum(&x.msd).map(|(t, _)| (x.frequency_hz, t))).unzip();
    (crate::verdict::loglog_slope_ols(&f, &t), f.len())
}

/// The end of the ballistic regime read where the MSD's local slope has its first local minimum
/// (the lag, s, at the geometric middle of the two lags it spans, and the slope there): the rule
/// for an MSD that never turns sub-diffusive, as here, where a slow flow of the bed keeps it
/// above 1. None where the slope only falls (no minimum inside the lags).
pub fn slope_minimum(msd: &[(f64, f64)]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = local_slopes(msd).into_iter().map(|(_, mid, k)| (mid, k)).collect();
    (1..pts.len().saturating_sub(1)).find(|&k| pts[k].1 < pts[k - 1].1 && pts[k].1 <= pts[k + 1].1).map(|k| pts[k])
}

/// The MSD's local slopes d ln MSD / d ln t between successive lags: (the first lag, the
/// lags' geometric middle, both in s; the slope), over pairs with a positive MSD.
pub fn local_slopes(msd: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
    msd.windows(2)
        .filter(|w| w[0].1 > 0.0 && w[1].1 > 0.0)
        .map(|w| (w[0].0, (w[0].0 * w[1].0).sqrt(), (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln()))
        .collect()
}

/// The local slopes alone.
fn slopes(msd: &[(f64, f64)]) -> Vec<f64> {
    local_slopes(msd).into_iter().map(|x| x.2).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observe::analysis::Mean;

    #[test]
    fn the_longer_window_replaces_the_profiles_and_keeps_its_transient() {
        let set = vec!["sweep.transient_s=0.03".to_string(), "sweep.window_s=0.15".to_string()];
        assert_eq!(with_window(&set, 0.6, None), vec!["sweep.transient_s=0.03", "sweep.window_s=0.6"]);
        let fine = with_window(&[set.clone(), vec!["run.sample_every=370".into()]].concat(), 0.05, Some(37));
        assert_eq!(fine, vec!["sweep.transient_s=0.03", "sweep.window_s=0.05", "run.sample_every=37"]);
    }

    #[test]
    fn the_slopes_first_minimum_is_where_the_ballistic_regime_ends() {
        // ballistic to tau = 1 ms, then diffusive, then a slow drift (b t^2) takes over near
        // 0.1 s: the slope falls from 2 towards 1 and rises again, its minimum between
        let msd: Vec<(f64, f64)> = (0..42)
            .map(|k| {
                let t = 1e-4 * 1.25f64.powi(k);
                (t, t * t / (1.0 + t / 1e-3) + 1e-2 * t * t)
            })
            .collect();
        let (t, k) = slope_minimum(&msd).expect("a minimum");
        assert!(t > 2e-3 && t < 5e-2 && k < 1.5, "{t} {k}");
        let power: Vec<(f64, f64)> = (1..20).map(|k| (k as f64 * 1e-3, (k as f64 * 1e-3).powf(1.6))).collect();
        assert!(slope_minimum(&power).is_none() || slope_minimum(&power).unwrap().1 > 1.59, "a power law has no dip");
    }

    #[test]
    fn local_slopes_of_a_power_law_are_its_exponent() {
        let msd: Vec<(f64, f64)> = (1..20).map(|k| (k as f64 * 1e-3, 3e-9 * (k as f64 * 1e-3).powf(1.6))).collect();
        assert!(slopes(&msd).iter().all(|s| (s - 1.6).abs() < 1e-9));
    }

    #[test]
    fn a_rerun_point_takes_its_first_runs_place_and_index() {
        let p = super::super::profile("standard").unwrap();
        let pt = |index: usize, k: f64, plateau: bool| PointResult {
            index,
            params: [("f".to_string(), 1000.0)].into(),
            frequency_hz: 1000.0,
            amplitude_m: 2.6e-5,
            s: 1.0,
            gamma: 100.0,
            k_j: Mean { mean: k, se: 1e-6 },
            k_plateau: plateau,
            k_rot_j: Mean { mean: k / 3.0, se: 1e-7 },
            vane_omega_rad_s: None,
            vane_k_v_j: None,
            vane_k_v_se: None,
            floor_collisions_per_s: Mean { mean: 1.0, se: 0.1 },
            power_in_w: Mean { mean: 1.0, se: 0.1 },
            power_dissipated_w: Mean { mean: 1.0, se: 0.1 },
            power_sliding_w: Mean { mean: 1.0, se: 0.1 },
            lid_z_m: None,
            lid_peaks: Vec::new(),
            tau_c_s: None,
            s_c_m: None,
            v_xy_m_s: None,
            samples: 151,
            window_s: 0.15,
            msd: Vec::new(),
        };
        let r = Results::of_sweeps(
            vec![pt(0, 1e-4, true), pt(1, 2e-4, false)],
            vec![pt(1, 3e-4, false)],
            Vec::new(),
            Vec::new(),
        );
        // the rerun's own sweep numbers its single point 0
        let w = Windows {
            reruns: vec![("gamma_n", r.gamma_sweep[1].clone(), pt(0, 2.5e-4, true))],
            missing: 0,
            cage: vec![],
            k_blocks: vec![],
        };
        let s = substituted(&r, &w);
        assert_eq!(s.gamma_sweep[0].k_j.mean, 1e-4);
        assert_eq!((s.gamma_sweep[1].index, s.gamma_sweep[1].k_j.mean, s.gamma_sweep[1].k_plateau), (1, 2.5e-4, true));
        assert_eq!(s.kn_sweep[0].k_j.mean, 3e-4, "the k_n sweep's point 1 is another point");
        assert!(p.windows.is_some());
    }
}
