//! Walls (shaders/walls.wgsl): plane, the inside of a cylinder and the upper side of a cone,
//! each with its own prescribed motion; the grain-wall contacts run in contact.pair_forces.

use crate::drive::DrivePhase;
use crate::gpu::abi::{self, Wall};
use crate::scenario::{Scene, WallKind};

use super::fixed::split_position;

/// The walls of each replica, [r * N_WALLS + w].
pub fn pack_walls(scenes: &[Scene], unit_m: f64, compensated: bool) -> Vec<Wall> {
    let mut out = Vec::new();
    for s in scenes {
        for w in &s.walls {
            let (amp, omega, ph, axis) = match &w.motion {
                Some(m) => (
                    m.amplitude_m,
                    2.0 * std::f64::consts::PI * m.frequency_hz,
                    DrivePhase::new(m.frequency_hz, m.phase_rad, s.dt_s),
                    m.axis,
                ),
                None => (0.0, 0.0, DrivePhase::REST, [0.0, 0.0, 1.0]),
            };
            let v4 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32, 0.0];
            let (pi, pf) = split_position(w.point_m, unit_m, compensated);
            let (kind, shape) = match w.kind {
                WallKind::Plane => (abi::WALL_PLANE, [0.0; 4]),
                WallKind::Cylinder { radius_m } => (abi::WALL_CYLINDER, [radius_m as f32, 0.0, 0.0, 0.0]),
                WallKind::Cone { slope_rad, apex_up } => (
                    abi::WALL_CONE,
                    [slope_rad.sin() as f32, slope_rad.cos() as f32, if apex_up { 1.0 } else { -1.0 }, 0.0],
                ),
            };
            out.push(Wall {
                point_int: [pi[0], pi[1], pi[2], 0],
                point: [pf[0], pf[1], pf[2], 0.0],
                normal: v4(w.normal),
                axis: v4(axis),
                shape,
                kind,
                material: w.material as u32,
                phase0: ph.phase0,
                phase_inc: ph.phase_inc,
                amplitude_m: amp as f32,
                omega_rad_s: omega as f32,
                _p0: 0.0,
                _p1: 0.0,
            });
        }
    }
    out
}
