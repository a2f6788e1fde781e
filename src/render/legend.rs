//! Colours and the legend: one colour per grain material and per body, a perceptual colormap
//! (viridis, piecewise linear in sRGB) for speed, height and spin, and the legend drawn into the
//! image after readback: the bar row by row (exact colormap values), its labels and the swatches
//! with the embedded DejaVu Sans (`glyphs`), straight onto the RGB buffer.

/// The image background (white: the figures go into papers).
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
/// The container's outline.
pub const LINE: [u8; 3] = [40, 40, 40];

/// Grain materials present, in index order.
const GRAIN_COLORS: [[u8; 3]; 8] = [
    [70, 130, 180],
    [230, 159, 0],
    [0, 158, 115],
    [204, 121, 167],
    [86, 180, 233],
    [140, 86, 75],
    [240, 228, 66],
    [100, 100, 100],
];
/// Bodies, in scenario order (a lid, a vane): distinct from the grains' colours and from viridis.
const BODY_COLORS: [[u8; 3]; 4] = [[165, 165, 175], [213, 94, 0], [0, 114, 178], [120, 60, 130]];

/// The colour of the `k`-th grain material present (in material index order).
pub fn grain_color(k: usize) -> [u8; 3] {
    GRAIN_COLORS[k % GRAIN_COLORS.len()]
}

/// The colour of body `b` (all colourings draw bodies in their own colour).
pub fn body_color(b: usize) -> [u8; 3] {
    BODY_COLORS[b % BODY_COLORS.len()]
}

/// Viridis at t = 0, 0.1, ..., 1 (matplotlib's values).
const VIRIDIS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

/// The colormap at t in [0, 1] (clamped; NaN maps to 0).
pub fn colormap(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|k| (a[k] as f64 + f * (b[k] as f64 - a[k] as f64)).round() as u8)
}

/// A number with three significant digits: plain between 1e-3 and 1e4, else 1.23e-5.
pub fn fmt_si(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// Where the legend's colour bar lies (pixels, y down) and what it spans.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    pub x0: u32,
    pub x1: u32,
    /// The row of `hi` (top) and of `lo` (bottom), both inside the bar.
    pub y_top: u32,
    pub y_bottom: u32,
    pub lo: f64,
    pub hi: f64,
    /// Label texts, top to bottom (value and unit).
    pub labels: Vec<String>,
}

impl Bar {
    /// The colormap parameter of bar row `y`.
    pub fn t_of_row(&self, y: u32) -> f64 {
        (self.y_bottom as f64 - y as f64) / (self.y_bottom - self.y_top).max(1) as f64
    }
    /// The row that shows `value`.
    pub fn row_of(&self, value: f64) -> u32 {
        let t = ((value - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        (self.y_bottom as f64 - t * (self.y_bottom - self.y_top) as f64).round() as u32
    }
}

/// A legend entry: a filled square of `color` and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct Swatch {
    /// x0, y0, x1, y1 (pixels, exclusive ends)
    pub rect: [u32; 4],
    pub color: [u8; 3],
    pub label: String,
}

/// What the legend shows, and where (tests read it back from the image).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Legend {
    pub title: Vec<String>,
    pub bar: Option<Bar>,
    pub swatches: Vec<Swatch>,
}

/// Font size (px) for an image of height `h`.
pub fn font_px(h: u32) -> u32 {
    (h / 42).clamp(10, 40)
}

/// Lays the legend out in the strip `x0..width` of a `width` x `height` image: the title
/// lines, then a bar for a colormap (`bar = Some((lo, hi, unit))`), then one swatch per entry.
pub fn layout(
    x0: u32,
    width: u32,
    height: u32,
    title: Vec<String>,
    bar: Option<(f64, f64, &str)>,
    entries: &[(String, [u8; 3])],
) -> Legend {
    let fs = font_px(height);
    let m = (height / 40).max(4);
    let line = fs + fs / 3;
    let mut y = m + title.len() as u32 * line + m / 2;
    let left = x0 + m;
    let bar = bar.map(|(lo, hi, unit)| {
        let reserved = entries.len() as u32 * line + 2 * m;
        let y_top = y + fs / 2;
        let y_bottom = height.saturating_sub(reserved + fs / 2).max(y_top + 2);
        y = y_bottom + fs / 2 + m;
        let mid = 0.5 * (lo + hi);
        Bar {
            x0: left,
            x1: (left + (width - x0) / 5).max(left + 4).min(width),
            y_top,
            y_bottom,
            lo,
            hi,
            labels: [hi, mid, lo].iter().map(|v| format!("{} {unit}", fmt_si(*v))).collect(),
        }
    });
    let swatches = entries
        .iter()
        .map(|(label, color)| {
            let s = Swatch { rect: [left, y, left + fs, y + fs], color: *color, label: label.clone() };
            y += line;
            s
        })
        .collect();
    Legend { title, bar, swatches }
}

/// Where a text's `y` lies: its top or its middle.
#[derive(Clone, Copy, PartialEq)]
enum Anchor {
    Top,
    Middle,
}

/// An RGB buffer of `width` x `height` pixels, rows top to bottom.
struct Canvas<'a> {
    rgb: &'a mut [u8],
    width: u32,
    height: u32,
}

impl Canvas<'_> {
    fn put(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let o = 3 * (y as usize * self.width as usize + x as usize);
            self.rgb[o..o + 3].copy_from_slice(&c);
        }
    }

    fn fill(&mut self, x: std::ops::Range<u32>, y: std::ops::Range<u32>, c: [u8; 3]) {
        for yy in y {
            for xx in x.clone() {
                self.put(xx, yy, c);
            }
        }
    }

    /// Text in black at (x, y) px, `px` high, blended by glyph coverage.
    fn text(&mut self, s: &str, x: u32, y: u32, anchor: Anchor, px: u32) {
        let (ascent, descent) = crate::glyphs::metrics(px as f32);
        let baseline = match anchor {
            Anchor::Top => y as f32 + ascent,
            Anchor::Middle => y as f32 + 0.5 * (ascent + descent),
        };
        let (ox, oy) = (x as i64, baseline as i64);
        crate::glyphs::draw(s, px as f32, |gx, gy, cov| {
            let (px, py) = (ox + gx as i64, oy + gy as i64);
            if px >= 0 && py >= 0 && (px as u32) < self.width && (py as u32) < self.height {
                let o = 3 * (py as usize * self.width as usize + px as usize);
                for v in &mut self.rgb[o..o + 3] {
                    *v = (*v as f32 * (1.0 - cov)).round() as u8;
                }
            }
        });
    }
}

/// Draws the legend (and an optional caption at the top left) into an RGB buffer.
pub fn draw(rgb: &mut [u8], width: u32, height: u32, legend: &Legend, caption: Option<&str>) {
    let mut cv = Canvas { rgb, width, height };
    if let Some(b) = &legend.bar {
        for y in b.y_top..=b.y_bottom {
            cv.fill(b.x0..b.x1, y..y + 1, colormap(b.t_of_row(y)));
        }
    }
    for s in &legend.swatches {
        cv.fill(s.rect[0]..s.rect[2], s.rect[1]..s.rect[3], s.color);
    }
    let fs = font_px(height);
    let m = (height / 40).max(4);
    let line = fs + fs / 3;
    let x_text = legend.bar.as_ref().map(|b| b.x0).or(legend.swatches.first().map(|s| s.rect[0])).unwrap_or(0);
    for (k, t) in legend.title.iter().enumerate() {
        cv.text(t, x_text, m + k as u32 * line, Anchor::Top, fs);
    }
    if let Some(b) = &legend.bar {
        let n = b.labels.len().max(2) as u32 - 1;
        for (k, t) in b.labels.iter().enumerate() {
            cv.text(t, b.x1 + fs / 2, b.y_top + (b.y_bottom - b.y_top) * k as u32 / n, Anchor::Middle, fs);
        }
    }
    for s in &legend.swatches {
        cv.text(&s.label, s.rect[2] + fs / 2, (s.rect[1] + s.rect[3]) / 2, Anchor::Middle, fs);
    }
    if let Some(c) = caption {
        cv.text(c, m, m, Anchor::Top, fs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colormap_ends_and_midpoint_are_viridis() {
        assert_eq!(colormap(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(colormap(1.0), [0xfd, 0xe7, 0x25]);
        assert_eq!(colormap(0.5), [0x21, 0x91, 0x8c]);
        assert_eq!(colormap(-1.0), colormap(0.0));
        assert_eq!(colormap(f64::NAN), colormap(0.0));
        // monotone in lightness (the sum of channels) for a perceptual map
        let l = |t: f64| colormap(t).iter().map(|&c| c as u32).sum::<u32>();
        assert!((1..=20).all(|k| l(k as f64 / 20.0) >= l((k - 1) as f64 / 20.0)));
    }

    #[test]
    fn numbers_keep_three_significant_digits() {
        assert_eq!(fmt_si(0.0), "0");
        assert_eq!(fmt_si(0.012345), "0.0123");
        assert_eq!(fmt_si(2.5), "2.5");
        assert_eq!(fmt_si(1234.0), "1234");
        assert_eq!(fmt_si(1.5e-5), "1.50e-5");
    }

    #[test]
    fn bar_rows_and_values_agree() {
        let l = layout(800, 1000, 600, vec!["speed".into()], Some((0.0, 2.0, "m/s")), &[]);
        let b = l.bar.unwrap();
        assert_eq!(b.row_of(2.0), b.y_top);
        assert_eq!(b.row_of(0.0), b.y_bottom);
        assert!((b.t_of_row(b.row_of(0.5)) - 0.25).abs() < 0.01);
        assert_eq!(b.labels, vec!["2 m/s", "1 m/s", "0 m/s"]);
    }
}
