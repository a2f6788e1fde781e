//! Scenes built from TOML text, for the checks (and, through tests/common, the tests): small,
//! explicit, every number in SI.

use anyhow::Result;

use crate::scenario::{self, Scene};

pub fn scene(text: &str) -> Result<Scene> {
    scenario::load_str(text, "<selftest scene>", std::path::Path::new("."), &[])
}

pub fn scene_with(text: &str, set: &[&str]) -> Result<Scene> {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    scenario::load_str(text, "<selftest scene>", std::path::Path::new("."), &set)
}

pub const GRAIN_MASS: f64 = 2.7e-4;
pub const GRAIN_R: f64 = 2e-3;
pub const K_N: f64 = 6.1e7;

/// A [materials.grain] table with the given parameters.
pub fn material(name: &str, k_n: f64, k_t: f64, gamma_n: f64, gamma_t: f64, mu: f64) -> String {
    format!(
        "[materials.{name}]\nk_n = {k_n:e}\nk_t = {k_t:e}\ngamma_n = {gamma_n:e}\ngamma_t = {gamma_t:e}\nmu = {mu}\n"
    )
}

pub fn wall(point: [f64; 3], normal: [f64; 3], material: &str) -> String {
    format!("[[walls]]\nkind = \"plane\"\npoint_m = {point:?}\nnormal = {normal:?}\nmaterial = \"{material}\"\n")
}

/// Five walls of an open-top box [lo, hi] (floor first).
pub fn box_walls(lo: [f64; 3], hi: [f64; 3], floor: &str, side: &str) -> String {
    let mut s = wall([0.0, 0.0, lo[2]], [0.0, 0.0, 1.0], floor);
    s += &wall([lo[0], 0.0, 0.0], [1.0, 0.0, 0.0], side);
    s += &wall([hi[0], 0.0, 0.0], [-1.0, 0.0, 0.0], side);
    s += &wall([0.0, lo[1], 0.0], [0.0, 1.0, 0.0], side);
    s += &wall([0.0, hi[1], 0.0], [0.0, -1.0, 0.0], side);
    s
}

pub fn particle(x: [f64; 3], v: [f64; 3], w: [f64; 3]) -> String {
    format!("[[particles.list]]\nmaterial = \"grain\"\nx_m = {x:?}\nv_m_s = {v:?}\nw_rad_s = {w:?}\nradius_m = {GRAIN_R:e}\nmass_kg = {GRAIN_MASS:e}\n")
}

pub fn run_header(dt: f64, steps: u64, gravity: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> String {
    // [run] last, so that callers can append more run keys
    format!(
        "[domain]\nlo_m = {lo:?}\nhi_m = {hi:?}\n[run]\ndt_s = {dt:e}\nsteps = {steps}\ngravity_m_s2 = {gravity:?}\n"
    )
}
