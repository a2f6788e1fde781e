//! `vibrodem plot DIR`: PNG figures of a sweep (points.json, and fit.json when present): axes
//! with units, log scales where the paper uses them, error bars of one standard error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

use crate::model::{self, Params};
use crate::sweep::PointResult;

pub(crate) const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSansMono.ttf");
const W: u32 = 900;
const H: u32 = 640;

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One data series: label, points (x, y, y error).
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
}

pub struct Figure<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
    pub log_y: bool,
    pub data: Vec<Series>,
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

/// Compact tick labels: plain for 0.01..1e4, else 1.0e-5 style.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (0.01..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.1e}")
    }
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        vals.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.08 * (hi - lo).max(hi.abs() * 1e-3).max(1e-30);
    (lo - pad, hi + pad)
}

/// Renders a figure to a PNG file. Log axes are drawn as linear axes of log10 of the value,
/// labelled with the value itself, so every axis gets several readable ticks.
pub fn render(fig: &Figure, path: &Path) -> Result<()> {
    register_font();
    let tx = |v: f64| if fig.log_x { v.log10() } else { v };
    let ty = |v: f64| if fig.log_y { v.log10() } else { v };
    let ok = |x: f64, y: f64| x.is_finite() && y.is_finite() && (!fig.log_x || x > 0.0) && (!fig.log_y || y > 0.0);
    // per series: label, points (x, y, y_lo, y_hi) in plot coordinates
    type Points = Vec<(f64, f64, f64, f64)>;
    let data: Vec<(String, Points)> = fig
        .data
        .iter()
        .map(|s| {
            (
                s.label.clone(),
                s.points
                    .iter()
                    .filter(|p| ok(p.0, p.1))
                    .map(|&(x, y, e)| {
                        let lo = if fig.log_y { (y - e).max(y * 1e-3) } else { y - e };
                        (tx(x), ty(y), ty(lo), ty(y + e))
                    })
                    .collect(),
            )
        })
        .collect();
    let curves: Vec<(String, Vec<(f64, f64)>)> = fig
        .curves
        .iter()
        .map(|(l, c)| (l.clone(), c.iter().filter(|p| ok(p.0, p.1)).map(|p| (tx(p.0), ty(p.1))).collect()))
        .collect();
    let xs =
        data.iter().flat_map(|s| s.1.iter().map(|p| p.0)).chain(curves.iter().flat_map(|c| c.1.iter().map(|p| p.0)));
    let ys = data
        .iter()
        .flat_map(|s| s.1.iter().flat_map(|p| [p.2, p.3]))
        .chain(curves.iter().flat_map(|c| c.1.iter().map(|p| p.1)));
    let (x0, x1) = range(xs);
    let (y0, y1) = range(ys);
    let fx = |v: &f64| tick(if fig.log_x { 10f64.powf(*v) } else { *v });
    let fy = |v: &f64| tick(if fig.log_y { 10f64.powf(*v) } else { *v });
    let mut buf = vec![0u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(fig.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(100)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc(fig.x_label)
            .y_desc(fig.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        for (k, (label, pts)) in data.iter().enumerate() {
            let c = Palette99::pick(k).to_rgba();
            chart
                .draw_series(
                    pts.iter().map(|&(x, y, lo, hi)| ErrorBar::new_vertical(x, lo, y, hi, c.stroke_width(1), 6)),
                )
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), c.stroke_width(1)))
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, c.filled())))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(label.clone())
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
        }
        for (k, (label, pts)) in curves.iter().enumerate() {
            // a model curve of a data series ("model <series label>") takes that series' colour
            let of = data.iter().position(|(l, _)| label.strip_prefix("model ") == Some(l.as_str()));
            let c = Palette99::pick(of.unwrap_or(k + data.len())).to_rgba();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    let img = image::RgbImage::from_raw(W, H, buf).ok_or_else(|| anyhow!("plot buffer"))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    crate::files::write_atomic(path, &png)
}

/// Groups points by the swept keys other than f (one curve per group), sorted by f.
fn groups(rs: &[PointResult]) -> BTreeMap<String, Vec<&PointResult>> {
    let mut g: BTreeMap<String, Vec<&PointResult>> = BTreeMap::new();
    for r in rs {
        let key = r
            .params
            .iter()
            .filter(|(k, _)| k.as_str() != "f")
            .map(|(k, v)| format!("{k}={v:.3e}"))
            .collect::<Vec<_>>()
            .join(" ");
        g.entry(if key.is_empty() { "all points".into() } else { key }).or_default().push(r);
    }
    for v in g.values_mut() {
        v.sort_by(|a, b| a.frequency_hz.partial_cmp(&b.frequency_hz).unwrap());
    }
    g
}

fn series(
    rs: &[PointResult],
    x: impl Fn(&PointResult) -> f64,
    y: impl Fn(&PointResult) -> Option<(f64, f64)>,
) -> Vec<Series> {
    groups(rs)
        .into_iter()
        .map(|(label, pts)| Series {
            label,
            points: pts
                .iter()
                .filter_map(|p| y(p).map(|(v, e)| (x(p), v, if e.is_finite() { e } else { 0.0 })))
                .collect(),
        })
        .collect()
}

/// Writes every figure a sweep supports into DIR; returns the files written.
pub fn plot_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    let pj = dir.join("points.json");
    let rs: Vec<PointResult> =
        serde_json::from_slice(&std::fs::read(&pj).with_context(|| format!("cannot read {}", pj.display()))?)
            .map_err(|e| anyhow!("{}: {e}", pj.display()))?;
    let mut out = Vec::new();
    let mut put = |name: &str, fig: Figure| -> Result<()> {
        let p = dir.join(name);
        render(&fig, &p)?;
        out.push(p);
        Ok(())
    };
    let f = |r: &PointResult| r.frequency_hz;
    // model curves from fit.json
    let mut curves = Vec::new();
    if let Ok(bytes) = std::fs::read(dir.join("fit.json")) {
        let v: serde_json::Value = serde_json::from_slice(&bytes)?;
        for g in v.as_array().into_iter().flatten() {
            let p: Params = serde_json::from_value(g["fit"]["params"].clone())?;
            let amp = g["amplitude_m"].as_f64().unwrap_or(0.0);
            let (lo, hi) =
                rs.iter().map(|r| r.frequency_hz).fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
            let pts = (0..200)
                .map(|k| lo * (hi / lo).powf(k as f64 / 199.0))
                .map(|x| (x, model::kinetic(&p, amp, x)))
                .collect();
            // the fit's group "gamma_n=2900000" as the data series' label "gamma_n=2.900e6"
            let group = g["group"].as_str().unwrap_or("");
            let label = group
                .split(' ')
                .map(|kv| match kv.split_once('=').map(|(k, v)| (k, v.parse::<f64>())) {
                    Some((k, Ok(v))) => format!("{k}={v:.3e}"),
                    _ => kv.to_string(),
                })
                .collect::<Vec<_>>()
                .join(" ");
            curves.push((format!("model {label}"), pts));
        }
    }
    put(
        "K_vs_f.png",
        Figure {
            title: "Kinetic energy of the grains",
            x_label: "f (Hz)",
            y_label: "K (J)",
            log_x: true,
            log_y: true,
            data: series(&rs, f, |r| Some((r.k_j.mean, r.k_j.se))),
            curves,
        },
    )?;
    put(
        "K_vs_S.png",
        Figure {
            title: "K against input strength S = (2 pi f)^2 A^2 / (g d)",
            x_label: "S",
            y_label: "K (J)",
            log_x: true,
            log_y: true,
            data: series(&rs, |r| r.s, |r| Some((r.k_j.mean, r.k_j.se))),
            curves: vec![],
        },
    )?;
    put(
        "K_rot_vs_f.png",
        Figure {
            title: "Rotational kinetic energy",
            x_label: "f (Hz)",
            y_label: "K_rot (J)",
            log_x: true,
            log_y: true,
            data: series(&rs, f, |r| Some((r.k_rot_j.mean, r.k_rot_j.se))),
            curves: vec![],
        },
    )?;
    put(
        "collisions_vs_f.png",
        Figure {
            title: "Grain-floor collision rate",
            x_label: "f (Hz)",
            y_label: "new floor contacts (1/s)",
            log_x: true,
            log_y: false,
            data: series(&rs, f, |r| Some((r.floor_collisions_per_s.mean, r.floor_collisions_per_s.se))),
            curves: vec![],
        },
    )?;
    put(
        "power_vs_f.png",
        Figure {
            title: "Energy budget: injected and dissipated power",
            x_label: "f (Hz)",
            y_label: "P (W)",
            log_x: true,
            log_y: true,
            data: [
                series(&rs, f, |r| Some((r.power_in_w.mean, r.power_in_w.se))),
                series(&rs, f, |r| Some((r.power_dissipated_w.mean, r.power_dissipated_w.se))),
            ]
            .into_iter()
            .zip(["in", "dissipated"])
            .flat_map(|(ss, tag)| {
                ss.into_iter().map(move |s| Series { label: format!("{tag} {}", s.label), points: s.points })
            })
            .collect(),
            curves: vec![],
        },
    )?;
    if rs.iter().any(|r| r.s_c_m.is_some()) {
        put(
            "cage_vs_f.png",
            Figure {
                title: "Cage size S_c and trapping time tau_c (MSD rule: slope 1)",
                x_label: "f (Hz)",
                y_label: "S_c (m), tau_c (s)",
                log_x: true,
                log_y: true,
                data: [series(&rs, f, |r| r.s_c_m.map(|v| (v, 0.0))), series(&rs, f, |r| r.tau_c_s.map(|v| (v, 0.0)))]
                    .into_iter()
                    .zip(["S_c (m)", "tau_c (s)"])
                    .flat_map(|(ss, tag)| {
                        ss.into_iter().map(move |s| Series { label: format!("{tag} {}", s.label), points: s.points })
                    })
                    .collect(),
                curves: vec![],
            },
        )?;
    }
    if rs.iter().any(|r| !r.msd.is_empty()) {
        let msd = |scaled: bool| -> Vec<(String, Vec<(f64, f64)>)> {
            rs.iter()
                .filter(|r| !r.msd.is_empty())
                .map(|r| {
                    let (ts, ss) = match (scaled, r.tau_c_s, r.s_c_m) {
                        (true, Some(t), Some(s)) => (t, s * s),
                        _ => (1.0, 1.0),
                    };
                    (format!("f = {:.0} Hz", r.frequency_hz), r.msd.iter().map(|&(t, m)| (t / ts, m / ss)).collect())
                })
                .collect()
        };
        put(
            "msd.png",
            Figure {
                title: "Mean-squared displacement in the XY plane",
                x_label: "t (s)",
                y_label: "MSD (m^2)",
                log_x: true,
                log_y: true,
                data: vec![],
                curves: msd(false),
            },
        )?;
        if rs.iter().any(|r| r.tau_c_s.is_some()) {
            put(
                "msd_rescaled.png",
                Figure {
                    title: "MSD rescaled: MSD / S_c^2 against t / tau_c",
                    x_label: "t / tau_c",
                    y_label: "MSD / S_c^2",
                    log_x: true,
                    log_y: true,
                    data: vec![],
                    curves: msd(true).into_iter().filter(|_| true).collect(),
                },
            )?;
        }
    }
    if rs.iter().any(|r| r.vane_omega_rad_s.is_some()) {
        put(
            "vane_vs_f.png",
            Figure {
                title: "Vane: mean angular velocity",
                x_label: "f (Hz)",
                y_label: "<Omega> (rad/s)",
                log_x: true,
                log_y: false,
                data: series(&rs, f, |r| r.vane_omega_rad_s.map(|m| (m.mean, m.se))),
                curves: vec![],
            },
        )?;
        put(
            "vane_K_v_vs_f.png",
            Figure {
                title: "Vane: K_v = I (<Omega^2> - <Omega>^2) / 2",
                x_label: "f (Hz)",
                y_label: "K_v (J)",
                log_x: true,
                log_y: true,
                data: series(&rs, f, |r| r.vane_k_v_j.map(|v| (v, 0.0))),
                curves: vec![],
            },
        )?;
    }
    // lid spectra from the per-point series (column <lid>_z_m), one curve per point
    let mut spectra = Vec::new();
    for r in &rs {
        let path = dir.join("series").join(format!("p{:04}.csv", r.index));
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let (Some(zc), Some(tc)) = (
            header.iter().position(|h| h.ends_with("_z_m") && !h.starts_with("tracer")),
            header.iter().position(|h| *h == "t_s"),
        ) else {
            continue;
        };
        let rows: Vec<(f64, f64)> = lines
            .filter_map(|l| {
                let v: Vec<&str> = l.split(',').collect();
                Some((v.get(tc)?.parse().ok()?, v.get(zc)?.parse().ok()?))
            })
            .collect();
        if rows.len() < 8 {
            continue;
        }
        let dt = rows[1].0 - rows[0].0;
        let z: Vec<f64> = rows.iter().map(|p| p.1).collect();
        let sp: Vec<(f64, f64)> =
            crate::observe::analysis::amplitude_spectrum(&z, dt).into_iter().filter(|p| p.1 > 0.0).collect();
        spectra.push((
            format!(
                "f = {:.0} Hz {}",
                r.frequency_hz,
                r.params
                    .iter()
                    .filter(|(k, _)| k.as_str() != "f")
                    .map(|(k, v)| format!("{k}={v:.1e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
            sp,
        ));
    }
    if !spectra.is_empty() {
        put(
            "lid_spectra.png",
            Figure {
                title: "Lid height: amplitude spectra",
                x_label: "frequency (Hz)",
                y_label: "amplitude (m)",
                log_x: true,
                log_y: true,
                data: vec![],
                curves: spectra,
            },
        )?;
    }
    if rs.iter().any(|r| !r.lid_peaks.is_empty()) {
        put(
            "lid_peaks_vs_f.png",
            Figure {
                title: "Lid height spectrum: main peak against the drive",
                x_label: "f (Hz)",
                y_label: "lid spectral peak (Hz)",
                log_x: true,
                log_y: true,
                data: series(&rs, f, |r| r.lid_peaks.first().map(|p| (p.0, 0.0))),
                curves: vec![],
            },
        )?;
    }
    Ok(out)
}
