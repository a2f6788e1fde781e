//! `vibrodem report`: runs the paper's sweeps, fits, draws, and writes docs/reproduction.md with a
//! table of the claims of PHYSICS.md §5 and whether each holds. `--quick` uses the half-size bed
//! of scenarios/quick/lid.toml, fewer points and shorter windows (each reduction is stated in the
//! report); the full profile is the paper's bed and run lengths, for a GPU.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use crate::gpu::Gpu;
use crate::model;
use crate::state::State;
use crate::sweep::{self, Axis, PointResult, SweepInput};

pub struct Profile {
    pub name: &'static str,
    pub scenario: &'static str,
    pub freqs: Vec<f64>,
    pub gammas: Vec<f64>,
    pub k_ns: Vec<f64>,
    pub amps: Vec<f64>,
    pub amp_freqs: Vec<f64>,
    pub set: Vec<String>,
    pub notes: Vec<String>,
}

pub fn profile(quick: bool) -> Profile {
    let logspace =
        |a: f64, b: f64, n: usize| (0..n).map(|k| a * (b / a).powf(k as f64 / (n - 1) as f64)).collect::<Vec<_>>();
    if quick {
        Profile {
            name: "quick",
            scenario: "scenarios/quick/lid.toml",
            freqs: logspace(25.0, 1000.0, 8),
            gammas: vec![2.9e6, 2.9e7, 2.9e8],
            k_ns: vec![3.0e7, 1.2e8],
            amps: vec![1.4e-5, 2.6e-5, 5.3e-5],
            amp_freqs: vec![200.0, 800.0],
            set: vec!["sweep.transient_s=0.03".into(), "sweep.window_s=0.08".into()],
            notes: vec![
                "bed: half the paper's diameter (45 mm), 650 grains instead of 2600, lid 54.5 g instead of 218 g \
                 (the same bed height and lid pressure); no vane"
                    .into(),
                "each point: 0.03 s transient, 0.08 s average (the paper: 3e7 steps, 78 s)".into(),
                "f: 8 points 25..1000 Hz (log); gamma_n: 2.9e6, 2.9e7, 2.9e8; k_n: 3e7, 1.2e8 (at gamma_n = 2.9e7); \
                 A: 0.014, 0.026, 0.053 mm at 200 and 800 Hz"
                    .into(),
            ],
        }
    } else {
        Profile {
            name: "full",
            scenario: "scenarios/paper/lid.toml",
            freqs: logspace(20.0, 1000.0, 16),
            gammas: vec![2.9e5, 2.9e6, 2.9e7, 2.9e8],
            k_ns: vec![3.0e7, 6.1e7, 1.2e8],
            amps: vec![1.4e-5, 2.6e-5, 3.9e-5, 5.3e-5],
            amp_freqs: vec![200.0, 400.0, 800.0],
            set: vec!["sweep.transient_s=2.0".into(), "sweep.window_s=78.0".into()],
            notes: vec!["the paper's bed (2600 grains, lid 218 g), 2 s transient, 78 s average".into()],
        }
    }
}

/// Everything the claims are judged on.
pub struct Results {
    pub gamma_sweep: Vec<PointResult>,
    pub kn_sweep: Vec<PointResult>,
    pub amp_sweep: Vec<PointResult>,
    pub fits: String,
    pub seconds: f64,
}

fn run_sweep(
    gpu: &Gpu,
    text: &str,
    origin: &str,
    set: &[String],
    axes: &[Axis],
    state: &State,
    out: &Path,
) -> Result<Vec<PointResult>> {
    let base = Path::new(origin).parent().unwrap_or(Path::new(".")).to_path_buf();
    sweep::run(
        gpu,
        &SweepInput {
            text,
            origin,
            base_dir: &base,
            set,
            axes,
            state: Some(state),
            state_path: None,
            out_dir: out,
            batch: None,
            checkpoint_every: Some(100_000),
            shard: None,
            adapter: "",
            progress: true,
            snapshots: None,
        },
    )
}

pub fn run(gpu: &Gpu, p: &Profile, work: &Path) -> Result<Results> {
    let t0 = Instant::now();
    std::fs::create_dir_all(work)?;
    let text = std::fs::read_to_string(p.scenario).with_context(|| format!("cannot read {}", p.scenario))?;
    let state_path = work.join("bed.state");
    if !state_path.exists() {
        let scene = crate::scenario::load_file(Path::new(p.scenario), &p.set)?;
        crate::prepare::prepare(gpu, &scene, &state_path, true)?;
    }
    let state = State::load(&state_path)?;
    let ax = |k: &str, v: &[f64]| Axis { key: k.into(), values: v.to_vec() };
    let gamma_sweep = run_sweep(
        gpu,
        &text,
        p.scenario,
        &p.set,
        &[ax("gamma_n", &p.gammas), ax("f", &p.freqs)],
        &state,
        &work.join("gamma_n"),
    )?;
    let kn_sweep =
        run_sweep(gpu, &text, p.scenario, &p.set, &[ax("k_n", &p.k_ns), ax("f", &p.freqs)], &state, &work.join("k_n"))?;
    let amp_sweep =
        run_sweep(gpu, &text, p.scenario, &p.set, &[ax("f", &p.amp_freqs), ax("A", &p.amps)], &state, &work.join("A"))?;
    let fits = model::fit_points_csv(
        &work.join("gamma_n").join("points.csv"),
        Some(2.0 / 3.0),
        Some(11905.0 / (2.0 * std::f64::consts::PI)),
    )?;
    for d in ["gamma_n", "k_n", "A"] {
        crate::plot::plot_dir(&work.join(d))?;
    }
    Ok(Results { gamma_sweep, kn_sweep, amp_sweep, fits, seconds: t0.elapsed().as_secs_f64() })
}

fn group<'a>(rs: &'a [PointResult], key: &str, v: f64) -> Vec<&'a PointResult> {
    let mut g: Vec<&PointResult> =
        rs.iter().filter(|r| r.params.get(key).map(|x| (x / v - 1.0).abs() < 1e-9).unwrap_or(false)).collect();
    g.sort_by(|a, b| a.frequency_hz.partial_cmp(&b.frequency_hz).unwrap());
    g
}

fn peak(g: &[&PointResult]) -> f64 {
    let f: Vec<f64> = g.iter().map(|r| r.frequency_hz).collect();
    let k: Vec<f64> = g.iter().map(|r| r.k_j.mean).collect();
    model::measured_peak_hz(&f, &k).unwrap_or(f64::NAN)
}

/// Least-squares slope of ln y against ln x over the points where both are positive.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let (lx, ly): (Vec<f64>, Vec<f64>) =
        x.iter().zip(y).filter(|(a, b)| **a > 0.0 && **b > 0.0).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum::<f64>() / lx.iter().map(|a| (a - mx).powi(2)).sum::<f64>()
}

/// The claims table: (claim, measured, verdict).
pub fn claims(p: &Profile, r: &Results) -> Vec<(String, String, String)> {
    let mut rows = Vec::new();
    let verdict = |ok: bool| if ok { "holds".to_string() } else { "does not hold".to_string() };
    let typical = 2.9e7;
    let g = group(&r.gamma_sweep, "gamma_n", typical);
    // 1. non-monotonic K(f)
    let k: Vec<f64> = g.iter().map(|x| x.k_j.mean).collect();
    let imax = (0..k.len()).max_by(|&a, &b| k[a].partial_cmp(&k[b]).unwrap()).unwrap_or(0);
    let se = g.get(imax).map(|x| x.k_j.se).unwrap_or(0.0);
    let interior = imax > 0 && imax + 1 < k.len() && k[imax] - 2.0 * se > k[0] && k[imax] - 2.0 * se > k[k.len() - 1];
    rows.push((
        "1. K(f) at fixed A rises, peaks, falls".into(),
        format!(
            "gamma_n = 2.9e7: K from {:.3e} J at {:.0} Hz to a maximum {:.3e} J at {:.0} Hz, {:.3e} J at {:.0} Hz",
            k[0],
            g[0].frequency_hz,
            k[imax],
            g[imax].frequency_hz,
            k[k.len() - 1],
            g[k.len() - 1].frequency_hz
        ),
        verdict(interior),
    ));
    // 2. peak vs gamma_n, not k_n
    let peaks: Vec<(f64, f64)> = p.gammas.iter().map(|&gm| (gm, peak(&group(&r.gamma_sweep, "gamma_n", gm)))).collect();
    let falls = peaks.windows(2).all(|w| w[1].1 <= w[0].1 * 1.05)
        && peaks.first().map(|a| a.1).unwrap_or(0.0) > peaks.last().map(|a| a.1).unwrap_or(0.0);
    let kp: Vec<(f64, f64, f64)> = p
        .k_ns
        .iter()
        .map(|&kn| {
            let gk = group(&r.kn_sweep, "k_n", kn);
            (kn, peak(&gk), gk.iter().map(|x| x.k_j.mean).fold(0.0, f64::max))
        })
        .collect();
    let step = (p.freqs[1] / p.freqs[0]).ln();
    let kn_still = kp.windows(2).all(|w| (w[1].1 / w[0].1).ln().abs() < step);
    let kn_scales = kp.windows(2).all(|w| w[1].2 > w[0].2);
    rows.push((
        "2. the peak moves to lower f as gamma_n grows; k_n does not move it, only scales K".into(),
        format!(
            "peak f by gamma_n: {}; by k_n: {} (max K {})",
            peaks.iter().map(|(g, f)| format!("{g:.1e}: {f:.0} Hz")).collect::<Vec<_>>().join(", "),
            kp.iter().map(|(k, f, _)| format!("{k:.1e}: {f:.0} Hz")).collect::<Vec<_>>().join(", "),
            kp.iter().map(|(_, _, m)| format!("{m:.2e} J")).collect::<Vec<_>>().join(", ")
        ),
        format!("gamma_n: {}; k_n: {}", verdict(falls), verdict(kn_still && kn_scales)),
    ));
    // 3. K grows with A at fixed f
    let mut mono = true;
    let mut txt = Vec::new();
    for &f in &p.amp_freqs {
        let mut ga: Vec<&PointResult> = group(&r.amp_sweep, "f", f);
        ga.sort_by(|a, b| a.amplitude_m.partial_cmp(&b.amplitude_m).unwrap());
        mono &= ga.windows(2).all(|w| w[1].k_j.mean > w[0].k_j.mean);
        txt.push(format!(
            "{f:.0} Hz: {}",
            ga.iter().map(|x| format!("{:.2e}", x.k_j.mean)).collect::<Vec<_>>().join(" < ")
        ));
    }
    rows.push((
        "3. at fixed f, K grows monotonically with A".into(),
        format!("K (J) for A = {:?} mm: {}", p.amps.iter().map(|a| a * 1e3).collect::<Vec<_>>(), txt.join("; ")),
        verdict(mono),
    ));
    // 4. K_rot << K, same shape
    let ratio = g.iter().map(|x| x.k_rot_j.mean / x.k_j.mean).fold(0.0, f64::max);
    let kr: Vec<f64> = g.iter().map(|x| x.k_rot_j.mean).collect();
    let irmax = (0..kr.len()).max_by(|&a, &b| kr[a].partial_cmp(&kr[b]).unwrap()).unwrap_or(0);
    rows.push((
        "4. K_rot << K, with the same shape".into(),
        format!(
            "largest K_rot / K = {ratio:.3}; K_rot peaks at {:.0} Hz, K at {:.0} Hz",
            g[irmax].frequency_hz, g[imax].frequency_hz
        ),
        verdict(ratio < 0.5 && (irmax as i64 - imax as i64).abs() <= 1),
    ));
    rows.push((
        "5. vane: K_v ~ 0 below f_1, peaks, decays; f_2 ruled by gamma_n".into(),
        if p.name == "quick" {
            "not run in the quick profile (no vane; see scenarios/paper/lid_vane.toml)".into()
        } else {
            "not yet evaluated by the report".into()
        },
        "not judged".into(),
    ));
    // 6. tau_c ~ f^-0.67
    let tc: Vec<(f64, f64)> = g.iter().filter_map(|x| x.tau_c_s.map(|t| (x.frequency_hz, t))).collect();
    let s6 = if tc.len() >= 3 {
        Some(slope(&tc.iter().map(|a| a.0).collect::<Vec<_>>(), &tc.iter().map(|a| a.1).collect::<Vec<_>>()))
    } else {
        None
    };
    rows.push((
        "6. tau_c ~ f^-0.67; S_c non-monotonic; S_c / tau_c tracks sqrt(K)".into(),
        match s6 {
            Some(s) => format!("tau_c found at {} of {} points; log-log slope {s:.2}", tc.len(), g.len()),
            None => {
                format!("cage resolved at {} of {} points (sampling too coarse or window too short)", tc.len(), g.len())
            }
        },
        match s6 {
            Some(s) => verdict((s + 0.67).abs() < 0.2),
            None => "not judged".into(),
        },
    ));
    // 7. collision rate ~ linear in f
    let fr: Vec<f64> = g.iter().map(|x| x.frequency_hz).collect();
    let cr: Vec<f64> = g.iter().map(|x| x.floor_collisions_per_s.mean).collect();
    let s7 = slope(&fr, &cr);
    rows.push((
        "7. the grain-floor collision rate grows almost linearly with f".into(),
        format!(
            "rate from {:.3e} /s at {:.0} Hz to {:.3e} /s at {:.0} Hz; log-log slope {s7:.2}",
            cr[0],
            fr[0],
            cr[cr.len() - 1],
            fr[fr.len() - 1]
        ),
        verdict(s7 > 0.7 && s7 < 1.3),
    ));
    rows.push((
        "8. the driven-damped oscillator fits K(f) and its peak".into(),
        r.fits.lines().filter(|l| !l.starts_with("wrote")).collect::<Vec<_>>().join("<br>"),
        "see fit".into(),
    ));
    rows
}

pub fn write_markdown(p: &Profile, r: &Results, work: &Path, dest: &Path, adapter: &str) -> Result<PathBuf> {
    let figdir = dest.parent().unwrap_or(Path::new(".")).join("figures");
    std::fs::create_dir_all(&figdir)?;
    let mut figs = Vec::new();
    for d in ["gamma_n", "k_n", "A"] {
        for e in std::fs::read_dir(work.join(d))? {
            let e = e?;
            let name = e.file_name().to_string_lossy().to_string();
            if name.ends_with(".png") {
                let to = figdir.join(format!("{}_{d}_{name}", p.name));
                std::fs::copy(e.path(), &to)?;
                figs.push((d, to.file_name().unwrap().to_string_lossy().to_string()));
            }
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "# Reproduction report ({} profile)\n", p.name);
    let _ = writeln!(
        s,
        "Generated by `vibrodem report{}` on {adapter}. This invocation took {:.0} s of wall time; points already \
        finished in `{}` from earlier (interrupted) invocations were reused, as a sweep resumes.\n",
        if p.name == "quick" { " --quick" } else { "" },
        r.seconds,
        work.display()
    );
    let _ = writeln!(
        s,
        "Reference: Plati et al., PRR 3, 013011 (2021); claims as listed in `../shared/PHYSICS.md` §5. \
         Scenario: `{}`.\n",
        p.scenario
    );
    let _ = writeln!(s, "Reductions from the paper in this profile:\n");
    for n in &p.notes {
        let _ = writeln!(s, "- {n}");
    }
    let _ = writeln!(s, "\n| claim | measured | verdict |\n|---|---|---|");
    for (c, m, v) in claims(p, r) {
        let _ = writeln!(s, "| {c} | {m} | {v} |");
    }
    let _ = writeln!(s, "\nPoints (K with one standard error from block averaging):\n");
    let _ = writeln!(s, "| gamma_n (1/(m s)) | f (Hz) | S | Gamma | K (J) | K_rot (J) | floor collisions (1/s) | P_in (W) | P_diss (W) |\n\
         |---|---|---|---|---|---|---|---|---|");
    for x in &r.gamma_sweep {
        let _ = writeln!(
            s,
            "| {:.1e} | {:.0} | {:.2e} | {:.2} | {:.3e} +- {:.1e} | {:.2e} | {:.3e} | {:.2e} | {:.2e} |",
            x.params["gamma_n"],
            x.frequency_hz,
            x.s,
            x.gamma,
            x.k_j.mean,
            x.k_j.se,
            x.k_rot_j.mean,
            x.floor_collisions_per_s.mean,
            x.power_in_w.mean,
            x.power_dissipated_w.mean
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (d, f) in figs {
        let _ = writeln!(s, "`{d}` sweep: ![{f}](figures/{f})\n");
    }
    crate::files::write_atomic(dest, s.as_bytes())?;
    Ok(dest.to_path_buf())
}
