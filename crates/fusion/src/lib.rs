//! thermogis fusion core: camera projection, visibility, thermal fusion and rendering.
//!
//! Pure Rust, no Python: the binding crate `fusion-py` converts arrays and releases the GIL.
//! Coordinates are f64 in a local frame (the project CRS minus an offset).

pub mod camera;
pub mod error;
pub mod mesh;
pub mod render;

pub use camera::{Camera, Intrinsics, Projection};
pub use error::{FusionError, Result};
pub use mesh::{Hit, MeshScene};
