//! thermogis fusion core: camera projection, visibility, thermal fusion and rendering.
//!
//! Pure Rust, no Python: the binding crate `fusion-py` converts arrays and releases the GIL.
//! Coordinates are f64 in a local frame (the project CRS minus an offset).

pub mod accumulate;
pub mod camera;
pub mod components;
pub mod depthmap;
pub mod ept;
pub mod error;
pub mod features;
pub mod fusion;
pub mod ground;
pub mod grid;
pub mod image;
pub mod kdtree;
pub mod mesh;
pub mod neighbours;
pub mod projection;
pub mod render;
pub mod sampling;
pub mod simd;
pub mod surfel;
#[cfg(test)]
mod test_clouds;
pub mod tiles;

pub use accumulate::{FusedArrays, Observations, Stats};
pub use camera::{Camera, Intrinsics, Projection};
pub use error::{FusionError, Result};
pub use fusion::{Frame, Fuser, FusionOptions, Method};
pub use image::ImageView;
pub use mesh::{Hit, MeshScene};
