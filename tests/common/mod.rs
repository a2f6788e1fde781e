//! Shared helpers for the GPU tests: one device per test binary (lavapipe starts a thread pool
//! per device), scenes from TOML text.
#![allow(dead_code)]

use std::sync::OnceLock;

use vibrodem::gpu::Gpu;
use vibrodem::scenario::Scene;
use vibrodem::selftest::scenes;

/// The GPU every test in the binary shares. No adapter is a hard failure, never a skip.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new(None) {
        Ok(g) => {
            eprintln!("tests run on: {}", g.describe());
            g
        }
        Err(e) => panic!("GPU tests need an adapter: {e:#}"),
    })
}

pub fn scene(text: &str) -> Scene {
    scenes::scene(text).unwrap_or_else(|e| panic!("{e:#}"))
}

pub fn scene_with(text: &str, set: &[&str]) -> Scene {
    scenes::scene_with(text, set).unwrap_or_else(|e| panic!("{e:#}"))
}

#[allow(unused_imports)]
pub use vibrodem::selftest::scenes::{box_walls, material, particle, run_header, wall, GRAIN_MASS, GRAIN_R, K_N};

/// A 15 mm cylinder with a flat floor, both shaken at `f` (Hz) (A = 50 um: Gamma 4.5-72); a vane of
/// three 1.5 mm spheres along x, turning about z under a torque, among 8 grains moving towards it
/// on the floor; a lid of 2 mm spheres 2 um above 4 more grains on the floor (and 0.9 mm above
/// the vane).
#[allow(dead_code)]
pub fn lid_vane_bed(dt: f64, steps: u64, sample_every: u64, f: f64) -> String {
    let mut t = run_header(dt, steps, [0.0, 0.0, -9.81], [-0.016, -0.016, -0.001], [0.016, 0.016, 0.03]);
    t += &format!("sample_every = {sample_every}\nmax_overlap_ratio = 0.2\n");
    t += &material("grain", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    t += &material("wall", 6e7, 1.3e8, 2.9e6, 2.3e4, 0.5);
    t += &material("lid", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    t += &material("vane", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    for p in ["grain:wall", "grain:lid", "grain:vane", "lid:vane"] {
        t += &format!("[pairs.\"{p}\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = 2.9e6\ngamma_t = 2.3e4\nmu = 0.5\n");
    }
    let motion = format!("motion = {{ amplitude_m = 5e-5, frequency_hz = {f:?} }}\n");
    t += &format!("[[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nmaterial = \"wall\"\n{motion}");
    t += &format!(
        "[[walls]]\nkind = \"cylinder\"\npoint_m = [0.0, 0.0, 0.0]\nradius_m = 0.015\nmaterial = \"wall\"\n{motion}"
    );
    t += "[[bodies]]\nname = \"vane\"\nkind = \"vane\"\ncenter_m = [0.0, 0.0, 0.0016]\nsphere_radius_m = 0.0015\nrows = 1\n\
          columns = 3\nmass_kg = 1e-3\ndof = \"rot_z\"\ninertia_kg_m2 = 2e-8\ntorque_n_m = 2e-5\nmaterial = \"vane\"\n";
    t += "[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.0, 0.0, 0.006002]\nsphere_radius_m = 0.002\n\
          disc_radius_m = 0.014\nmass_kg = 0.005\ndof = \"z\"\nmaterial = \"lid\"\n";
    for (x, y) in [(-8.0, -8.0), (0.0, -8.0), (8.0, -8.0), (-8.0, 0.0), (8.0, 0.0), (-8.0, 8.0), (0.0, 8.0), (8.0, 8.0)]
    {
        let (x, y) = (x * 1e-3, y * 1e-3);
        t += &particle([x, y, GRAIN_R], [-30.0 * x, -30.0 * y, 0.0], [0.0; 3]);
    }
    // on the floor under the four lid members nearest (+-4, +-4) mm: the lid falls 2 um onto them
    let lid = &scene(&t).bodies[1];
    for (x, y) in [(-4e-3, -4e-3), (4e-3, -4e-3), (-4e-3, 4e-3), (4e-3, 4e-3)] {
        let near = lid.members.iter().map(|m| m.0).min_by(|a, b| {
            let d = |p: &[f64; 3]| (p[0] - x).hypot(p[1] - y);
            d(a).total_cmp(&d(b))
        });
        let m = near.unwrap();
        t += &particle([m[0], m[1], GRAIN_R], [0.0; 3], [0.0; 3]);
    }
    t
}
