//! vibrodem: a GPU discrete-element engine (wgpu/WGSL) for dense vibrated granular matter.
//! See docs/design.md for the design and the map of the code.

// Validation writes `!(x > 0.0)` on purpose: NaN fails it, where `x <= 0.0` would let NaN through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accuracy;
pub mod bench;
pub mod checkpoint;
pub mod drive;
pub mod error;
pub mod files;
pub mod glyphs;
pub mod gpu;
pub mod lammps;
pub mod model;
pub mod observe;
pub mod output;
pub mod plot;
pub mod prepare;
pub mod progress;
pub mod provenance;
pub mod reference;
pub mod render;
pub mod report;
pub mod run;
pub mod scenario;
pub mod selftest;
pub mod sim;
pub mod state;
pub mod sweep;
pub mod verdict;
