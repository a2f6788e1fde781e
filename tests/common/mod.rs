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
