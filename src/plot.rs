//! `vibrodem plot DIR`: PNG figures of a sweep (points.json, and fit.json when present): axes
//! with units, log scales where the paper uses them, error bars of one standard error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

use crate::model::{self, Params};
use crate::sweep::PointResult;

const W: u32 = 900;
const H: u32 = 640;

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, crate::glyphs::FONT);
    });
}

mod backend {
    use plotters::prelude::{BitMapBackend, DrawingBackend};
    use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind};

    /// plotters' bitmap backend with its text set by `glyphs` (proportional, each glyph at its side
    /// bearing); everything else is the bitmap backend's.
    pub(super) struct Backend<'a>(pub BitMapBackend<'a>);

    type BackendResult = Result<(), DrawingErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

    impl DrawingBackend for Backend<'_> {
        type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

        fn get_size(&self) -> (u32, u32) {
            self.0.get_size()
        }
        fn ensure_prepared(&mut self) -> BackendResult {
            self.0.ensure_prepared()
        }
        fn present(&mut self) -> BackendResult {
            self.0.present()
        }
        fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> BackendResult {
            self.0.draw_pixel(p, c)
        }
        fn draw_line<S: BackendStyle>(&mut self, a: BackendCoord, b: BackendCoord, s: &S) -> BackendResult {
            self.0.draw_line(a, b, s)
        }
        fn draw_rect<S: BackendStyle>(&mut self, a: BackendCoord, b: BackendCoord, s: &S, fill: bool) -> BackendResult {
            self.0.draw_rect(a, b, s, fill)
        }
        fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, p: I, s: &S) -> BackendResult {
            self.0.draw_path(p, s)
        }
        fn draw_circle<S: BackendStyle>(&mut self, c: BackendCoord, r: u32, s: &S, fill: bool) -> BackendResult {
            self.0.draw_circle(c, r, s, fill)
        }
        fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            p: I,
            s: &S,
        ) -> BackendResult {
            self.0.fill_polygon(p, s)
        }
        fn blit_bitmap(&mut self, pos: BackendCoord, (w, h): (u32, u32), src: &[u8]) -> BackendResult {
            self.0.blit_bitmap(pos, (w, h), src)
        }
        fn estimate_text_size<T: BackendTextStyle>(
            &self,
            text: &str,
            style: &T,
        ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
            let px = style.size() as f32;
            let (ascent, descent) = crate::glyphs::metrics(px);
            Ok((crate::glyphs::width(text, px).ceil() as u32, (ascent - descent).ceil() as u32))
        }
        fn draw_text<T: BackendTextStyle>(&mut self, text: &str, style: &T, pos: BackendCoord) -> BackendResult {
            use plotters::style::text_anchor::{HPos, VPos};
            let color = style.color();
            let px = style.size() as f32;
            let (ascent, descent) = crate::glyphs::metrics(px);
            let (w, h) = (crate::glyphs::width(text, px), ascent - descent);
            let dx = match style.anchor().h_pos {
                HPos::Left => 0.0,
                HPos::Center => -0.5 * w,
                HPos::Right => -w,
            };
            let top = match style.anchor().v_pos {
                VPos::Top => 0.0,
                VPos::Center => -0.5 * h,
                VPos::Bottom => -h,
            };
            let trans = style.transform();
            let (cw, ch) = self.get_size();
            let mut result = Ok(());
            crate::glyphs::draw(text, px, |gx, gy, cov| {
                let (x, y) = trans.transform(gx + dx.round() as i32, gy + (top + ascent).round() as i32);
                let (x, y) = (pos.0 + x, pos.1 + y);
                if cov > 0.0 && x >= 0 && y >= 0 && (x as u32) < cw && (y as u32) < ch && result.is_ok() {
                    result =
                        self.0.draw_pixel((x, y), BackendColor { alpha: color.alpha * cov as f64, rgb: color.rgb });
                }
            });
            result
        }
    }
}
use backend::Backend;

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

/// Tick labels in plain numbers: 0.01..1e4 as decimals (trailing zeros dropped), else as
/// m×10ⁿ with the mantissa's zeros dropped (10ⁿ alone for m = 1).
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    let trim = |s: String| if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if (0.01..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        return trim(format!("{v:.decimals$}"));
    }
    let mut e = a.log10().floor() as i32;
    let mut m = v / 10f64.powi(e);
    if (m.abs() * 100.0).round() >= 1000.0 {
        e += 1;
        m /= 10.0;
    }
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let exp: String = e.abs().to_string().chars().map(|c| SUP[c as usize - '0' as usize]).collect();
    let exp = if e < 0 { format!("⁻{exp}") } else { exp };
    let mant = trim(format!("{m:.2}"));
    match mant.as_str() {
        "1" => format!("10{exp}"),
        "-1" => format!("-10{exp}"),
        _ => format!("{mant}×10{exp}"),
    }
}

/// Tick positions at round values between lo and hi: on a log axis (lo, hi in log10 of the
/// value) the logs of 1, 2, 5 × 10ⁿ (fewer per decade over many decades, 1..9 over less than
/// 0.8 of one); on a linear axis multiples of 1, 2 or 5 × 10ⁿ, about six of them.
fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if !(hi > lo) {
        return vec![lo];
    }
    if log {
        let span = hi - lo;
        let mantissas: &[f64] = if span > 6.0 {
            &[1.0]
        } else if span > 3.0 {
            &[1.0, 3.0]
        } else if span > 0.8 {
            &[1.0, 2.0, 5.0]
        } else {
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
        };
        let mut out = Vec::new();
        for e in lo.floor() as i32..=hi.ceil() as i32 {
            for m in mantissas {
                let t = (m * 10f64.powi(e)).log10();
                if t >= lo && t <= hi {
                    out.push(t);
                }
            }
        }
        if out.len() >= 2 {
            return out;
        }
        // less than a factor between two round values: fall back to linear steps in the log
    }
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A linear plot axis (of the value, or of its log10) whose ticks are `ticks`' round values.
struct TickedAxis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl TickedAxis {
    fn new(lo: f64, hi: f64, log: bool) -> TickedAxis {
        TickedAxis { lo, hi, ticks: ticks(lo, hi, log) }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        limit.0 + ((limit.1 - limit.0) as f64 * t + 1e-3).floor() as i32
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // the bold points are the ticks; no light grid between them
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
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
        let root = Backend(BitMapBackend::with_buffer(&mut buf, (W, H))).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(fig.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(100)
            .build_cartesian_2d(TickedAxis::new(x0, x1, fig.log_x), TickedAxis::new(y0, y1, fig.log_y))
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc(fig.x_label)
            .y_desc(fig.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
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
            // every other series in open, larger circles: points that coincide stay visible
            let style = if k % 2 == 0 { c.filled() } else { c.stroke_width(2) };
            let r = if k % 2 == 0 { 4 } else { 7 };
            chart
                .draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), r, style)))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(label.clone())
                .legend(move |(x, y)| Circle::new((x, y), r, style));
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

/// A swept parameter as a legend label, with its unit: "γn = 2.9×10⁶ 1/(m s)".
fn param_label(key: &str, v: f64) -> String {
    match key {
        "gamma_n" => format!("γn = {} 1/(m s)", tick(v)),
        "k_n" => format!("kn = {} Pa", tick(v)),
        "A" => format!("A = {} mm", tick(v * 1e3)),
        _ => format!("{key} = {}", tick(v)),
    }
}

/// Groups points by the swept keys other than f (one curve per group), sorted by f.
fn groups(rs: &[PointResult]) -> BTreeMap<String, Vec<&PointResult>> {
    let mut g: BTreeMap<String, Vec<&PointResult>> = BTreeMap::new();
    for r in rs {
        let key = r
            .params
            .iter()
            .filter(|(k, _)| k.as_str() != "f")
            .map(|(k, v)| param_label(k, *v))
            .collect::<Vec<_>>()
            .join(", ");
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
            // the fit's group "gamma_n=2900000" as its data series' label
            let group = g["group"].as_str().unwrap_or("");
            let label = group
                .split(' ')
                .map(|kv| match kv.split_once('=').map(|(k, v)| (k, v.parse::<f64>())) {
                    Some((k, Ok(v))) => param_label(k, v),
                    _ => kv.to_string(),
                })
                .collect::<Vec<_>>()
                .join(", ");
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
            title: "K against input strength S = (2πf)²A²/(gd)",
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
            y_label: "Krot (J)",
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
            .zip(["in,", "dissipated,"])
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
                title: "Cage size Sc and trapping time τc (MSD rule: slope 1)",
                x_label: "f (Hz)",
                y_label: "Sc (m), τc (s)",
                log_x: true,
                log_y: true,
                data: [series(&rs, f, |r| r.s_c_m.map(|v| (v, 0.0))), series(&rs, f, |r| r.tau_c_s.map(|v| (v, 0.0)))]
                    .into_iter()
                    .zip(["Sc (m),", "τc (s),"])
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
                y_label: "MSD (m²)",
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
                    title: "MSD rescaled: MSD / Sc² against t / τc",
                    x_label: "t / τc",
                    y_label: "MSD / Sc²",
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
                y_label: "⟨Ω⟩ (rad/s)",
                log_x: true,
                log_y: false,
                data: series(&rs, f, |r| r.vane_omega_rad_s.map(|m| (m.mean, m.se))),
                curves: vec![],
            },
        )?;
        put(
            "vane_K_v_vs_f.png",
            Figure {
                title: "Vane: Kv = I (⟨Ω²⟩ − ⟨Ω⟩²) / 2",
                x_label: "f (Hz)",
                y_label: "Kv (J)",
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
                "f = {:.0} Hz, {}",
                r.frequency_hz,
                r.params
                    .iter()
                    .filter(|(k, _)| k.as_str() != "f")
                    .map(|(k, v)| param_label(k, *v))
                    .collect::<Vec<_>>()
                    .join(", ")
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(tick(31.6227766), "31.6");
        assert_eq!(tick(1000.0), "1000");
        assert_eq!(tick(2e-6), "2×10⁻⁶");
        assert_eq!(tick(1e-5), "10⁻⁵");
        assert_eq!(tick(0.05), "0.05");
        assert_eq!(tick(2.5e5), "2.5×10⁵");
        let lin: Vec<String> = ticks(0.0, 1.0, false).iter().map(|t| tick(*t)).collect();
        assert_eq!(lin, ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
        // f from 25 to 1000 Hz on a log axis: 1-2-5 values only
        let log: Vec<String> =
            ticks(25f64.log10(), 1000f64.log10(), true).iter().map(|t| tick(10f64.powf(*t))).collect();
        assert_eq!(log, ["50", "100", "200", "500", "1000"]);
        let k: Vec<String> = ticks(-6.2, -3.7, true).iter().map(|t| tick(10f64.powf(*t))).collect();
        assert_eq!(k, ["10⁻⁶", "2×10⁻⁶", "5×10⁻⁶", "10⁻⁵", "2×10⁻⁵", "5×10⁻⁵", "10⁻⁴"]);
    }
}
