//! The container's outline as line segments (m), from the scene's walls at rest.
//!
//! Side and cutaway views look along +y: they draw the section of the walls by the plane y = 0
//! (the cylinder's sides, the cone's profile) and the back half (y >= 0) of the rims, so that no
//! line crosses the front of the bed. The top view draws the whole rims and the sections by
//! x = 0 and y = 0. Planes are drawn as their outline inside the domain box (clipped to y >= 0
//! in side views). Lines are depth-tested against the spheres.

use crate::scenario::{Wall, WallKind};

use super::View;

pub type Segment = ([f64; 3], [f64; 3]);

const CIRCLE_SEGMENTS: usize = 96;

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt().max(1e-300);
    a.map(|x| x / l)
}

/// Two unit vectors completing `axis` to a right-handed frame (e1 along x when it can be).
fn frame(axis: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let a = unit(axis);
    let seed = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = unit(cross(cross(a, seed), a));
    (e1, cross(a, e1))
}

/// A point at height `z` along the axis through `p`, radius `rho`, azimuth `phi` (rad).
fn at(p: [f64; 3], axis: [f64; 3], z: f64, rho: f64, phi: f64) -> [f64; 3] {
    let a = unit(axis);
    let (e1, e2) = frame(a);
    let (s, c) = phi.sin_cos();
    [0, 1, 2].map(|k| p[k] + z * a[k] + rho * (c * e1[k] + s * e2[k]))
}

/// Clips a segment to y >= 0 (None when wholly in front).
fn clip_back(s: Segment) -> Option<Segment> {
    let (a, b) = s;
    match (a[1] >= -1e-12, b[1] >= -1e-12) {
        (true, true) => Some(s),
        (false, false) => None,
        _ => {
            let t = a[1] / (a[1] - b[1]);
            let m = [0, 1, 2].map(|k| a[k] + t * (b[k] - a[k]));
            Some(if a[1] >= 0.0 { (a, m) } else { (m, b) })
        }
    }
}

fn circle(out: &mut Vec<Segment>, p: [f64; 3], axis: [f64; 3], z: f64, rho: f64) {
    let step = std::f64::consts::TAU / CIRCLE_SEGMENTS as f64;
    for k in 0..CIRCLE_SEGMENTS {
        out.push((at(p, axis, z, rho, k as f64 * step), at(p, axis, z, rho, (k + 1) as f64 * step)));
    }
}

/// Where a plane cuts the box [lo, hi]: the polygon's edges.
fn plane_in_box(w: &Wall, lo: [f64; 3], hi: [f64; 3]) -> Vec<Segment> {
    let n = unit(w.normal);
    let corner = |i: usize| [0, 1, 2].map(|a| if i >> a & 1 == 1 { hi[a] } else { lo[a] });
    let mut pts = Vec::new();
    for i in 0..8 {
        for a in 0..3 {
            let j = i | 1 << a;
            if j == i {
                continue;
            }
            let (p, q) = (corner(i), corner(j));
            let (dp, dq) = (dot(n, p) - dot(n, w.point_m), dot(n, q) - dot(n, w.point_m));
            if (dp <= 0.0 && dq >= 0.0 || dp >= 0.0 && dq <= 0.0) && dp != dq {
                let t = dp / (dp - dq);
                pts.push([0, 1, 2].map(|k| p[k] + t * (q[k] - p[k])));
            } else if dp == 0.0 && dq == 0.0 {
                pts.push(p);
                pts.push(q);
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    let c = pts.iter().fold([0.0; 3], |s, p| [0, 1, 2].map(|k| s[k] + p[k] / pts.len() as f64));
    let (e1, e2) = frame(n);
    let ang = |p: &[f64; 3]| {
        let d = [0, 1, 2].map(|k| p[k] - c[k]);
        dot(d, e2).atan2(dot(d, e1))
    };
    pts.sort_by(|a, b| ang(a).total_cmp(&ang(b)));
    pts.dedup_by(|a, b| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12));
    (0..pts.len()).map(|k| (pts[k], pts[(k + 1) % pts.len()])).collect()
}

/// The outline's segments for `view`. `z_top` is the height (along the cylinder's axis, from
/// its point) where the cylinder's drawn wall ends; `lo`, `hi` the domain box for planes.
pub fn outline(walls: &[Wall], view: View, z_top: f64, lo: [f64; 3], hi: [f64; 3]) -> Vec<Segment> {
    let cyl = walls.iter().find_map(|w| match w.kind {
        WallKind::Cylinder { radius_m } => Some((w, radius_m)),
        _ => None,
    });
    let phis: &[f64] = match view {
        View::Top => &[0.0, 0.5, 1.0, 1.5],
        View::Side | View::Cutaway => &[0.0, 1.0],
    };
    let phis: Vec<f64> = phis.iter().map(|x| x * std::f64::consts::PI).collect();
    let mut out = Vec::new();
    // the cone first: the cylinder's wall starts where the cone meets it
    let mut z_bottom = None;
    for w in walls {
        if let WallKind::Cone { slope_rad, apex_up } = w.kind {
            let o = if apex_up { 1.0 } else { -1.0 };
            let r = cyl.map(|c| c.1).unwrap_or_else(|| (hi[0] - lo[0]).max(hi[1] - lo[1]) / 2.0);
            let z_rim = -o * r * slope_rad.tan();
            for &phi in &phis {
                out.push((at(w.point_m, w.normal, 0.0, 0.0, phi), at(w.point_m, w.normal, z_rim, r, phi)));
            }
            circle(&mut out, w.point_m, w.normal, z_rim, r);
            // the rim's height in the cylinder's frame
            if let Some((c, _)) = cyl {
                let rim = at(w.point_m, w.normal, z_rim, r, 0.0);
                z_bottom = Some(dot([0, 1, 2].map(|k| rim[k] - c.point_m[k]), unit(c.normal)));
            }
        }
    }
    if let Some((c, r)) = cyl {
        let z0 = z_bottom.unwrap_or_else(|| {
            // a flat floor: the lowest plane across the axis, else the domain's bottom
            let a = unit(c.normal);
            walls
                .iter()
                .filter(|w| w.kind == WallKind::Plane && dot(unit(w.normal), a).abs() > 0.99)
                .map(|w| dot([0, 1, 2].map(|k| w.point_m[k] - c.point_m[k]), a))
                .fold(f64::INFINITY, f64::min)
                .min(dot([0, 1, 2].map(|k| lo[k] - c.point_m[k]), a))
        });
        for &phi in &phis {
            out.push((at(c.point_m, c.normal, z0, r, phi), at(c.point_m, c.normal, z_top, r, phi)));
        }
        circle(&mut out, c.point_m, c.normal, z0, r);
        circle(&mut out, c.point_m, c.normal, z_top, r);
    }
    for w in walls.iter().filter(|w| w.kind == WallKind::Plane) {
        out.extend(plane_in_box(w, lo, hi));
    }
    match view {
        View::Top => out,
        View::Side | View::Cutaway => out.into_iter().filter_map(clip_back).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(kind: WallKind, point_m: [f64; 3], normal: [f64; 3]) -> Wall {
        Wall { kind, point_m, normal, material: 0, motion: None }
    }

    #[test]
    fn cone_and_cylinder_meet_at_the_rim_and_side_views_keep_the_back() {
        let slope = (19.0f64 / 45.0).atan();
        let walls = [
            wall(WallKind::Cone { slope_rad: slope, apex_up: true }, [0.0; 3], [0.0, 0.0, 1.0]),
            wall(WallKind::Cylinder { radius_m: 0.045 }, [0.0; 3], [0.0, 0.0, 1.0]),
        ];
        let s = outline(&walls, View::Side, 0.05, [-0.05; 3], [0.05; 3]);
        assert!(s.iter().all(|(a, b)| a[1] >= -1e-12 && b[1] >= -1e-12), "side views draw only y >= 0");
        // the cone's profile: apex to the rim at x = +-R, z = -19 mm
        for x in [0.045, -0.045] {
            assert!(s.iter().any(|(a, b)| a == &[0.0; 3] && (b[0] - x).abs() < 1e-12 && (b[2] + 0.019).abs() < 1e-9));
            // the cylinder's side from the rim up to z_top
            assert!(s.iter().any(|(a, b)| (a[0] - x).abs() < 1e-12
                && (a[2] + 0.019).abs() < 1e-9
                && (b[0] - x).abs() < 1e-12
                && (b[2] - 0.05).abs() < 1e-12));
        }
        let t = outline(&walls, View::Top, 0.05, [-0.05; 3], [0.05; 3]);
        assert!(t.iter().any(|(a, _)| a[1] < -0.04), "the top view draws whole rims");
    }

    #[test]
    fn a_plane_is_its_polygon_in_the_box() {
        let w = wall(WallKind::Plane, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        let s = plane_in_box(&w, [-1.0; 3], [1.0; 3]);
        assert_eq!(s.len(), 4);
        assert!(s.iter().all(|(a, b)| a[2] == 0.0 && b[2] == 0.0 && a[0].abs() == 1.0 && a[1].abs() == 1.0));
    }
}
