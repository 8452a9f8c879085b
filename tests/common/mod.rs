//! An independent float64 model of raylit's user-facing contract, used by the integration
//! tests: scenes described in Rust and written out as TOML/OBJ/MTL/PNG, the lighting sum of
//! `docs/lighting.md`, the camera, ray intersection, and helpers that run the binary and read
//! what it wrote. Nothing here calls raylit's library.
// Each test binary uses only part of this module.
#![allow(dead_code, unused_imports)]

mod lighting;
mod reference;
mod run;
mod scene;

pub use lighting::*;
pub use reference::*;
pub use run::*;
pub use scene::*;

/// Absolute tolerance per channel for rendered images (away from silhouettes).
pub const RENDER_TOL: f64 = 2e-4;
