//! Text set in the embedded proportional font (DejaVu Sans), for plots and snapshot legends.
//! Each glyph is placed at the pen position plus its own left side bearing; plotters' ab_glyph
//! drawing drops the bearing (narrow glyphs such as `1`, `i`, `l` land against their left
//! neighbour), so plots draw their text through here (`plot::Backend`).

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

pub(crate) const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

pub fn font() -> &'static FontRef<'static> {
    static F: OnceLock<FontRef<'static>> = OnceLock::new();
    F.get_or_init(|| FontRef::try_from_slice(FONT).expect("the embedded font parses"))
}

/// Ascent and descent (px, descent negative) of the font at `px` pixels per em.
pub fn metrics(px: f32) -> (f32, f32) {
    let sf = font().as_scaled(PxScale::from(px));
    (sf.ascent(), sf.descent())
}

/// The advance width (px) of `s` at `px` pixels, kerning included.
pub fn width(s: &str, px: f32) -> f32 {
    let sf = font().as_scaled(PxScale::from(px));
    let mut w = 0.0;
    let mut prev = None;
    for c in s.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            w += sf.kern(p, id);
        }
        w += sf.h_advance(id);
        prev = Some(id);
    }
    w
}

/// Rasterises `s` at `px` pixels with the pen starting at x = 0 on the baseline y = 0: calls
/// `put(x, y, coverage)` for every pixel a glyph covers (y grows downwards; coverage 0..1).
pub fn draw(s: &str, px: f32, mut put: impl FnMut(i32, i32, f32)) {
    let f = font();
    let scale = PxScale::from(px);
    let sf = f.as_scaled(scale);
    let mut caret = 0.0;
    let mut prev = None;
    for c in s.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            caret += sf.kern(p, id);
        }
        prev = Some(id);
        let g = id.with_scale_and_position(scale, ab_glyph::point(caret, 0.0));
        caret += sf.h_advance(id);
        if let Some(og) = f.outline_glyph(g) {
            let b = og.px_bounds();
            og.draw(|gx, gy, cov| put(b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32, cov.clamp(0.0, 1.0)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each glyph starts at its side bearing: the ink of "1" in "11" begins as far into the
    /// second advance as into the first (dropping the bearing shifts both left by the same
    /// amount, so compare the first ink with the bearing itself).
    #[test]
    fn glyphs_sit_at_their_side_bearings() {
        let px = 20.0;
        let mut min_x = i32::MAX;
        draw("1", px, |x, _, c| {
            if c > 0.0 {
                min_x = min_x.min(x)
            }
        });
        let sf = font().as_scaled(PxScale::from(px));
        let lsb = sf.h_side_bearing(sf.glyph_id('1'));
        assert!(lsb > 1.0, "the digit one has a visible left bearing ({lsb} px)");
        assert!((min_x as f32 - lsb).abs() <= 1.0, "ink starts at {min_x} px, bearing {lsb} px");
        let (w1, w2) = (width("1", px), width("11", px));
        assert!((w2 - 2.0 * w1).abs() < 1e-3 && width("i", px) < width("m", px), "proportional advances");
    }
}
