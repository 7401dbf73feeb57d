//! The core's error type. Every fallible public function returns [`FusionError`]; the binding
//! maps each variant onto one Python exception class, once (see `fusion-py/src/errors.rs`).

use thiserror::Error;

/// Everything the core can refuse.
#[derive(Debug, Error)]
pub enum FusionError {
    /// An input array or parameter is malformed (wrong shape, NaN coordinates, …).
    #[error("{0}")]
    InvalidInput(String),
    /// A triangle mesh could not be built.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// The caller asked to stop.
    #[error("cancelled")]
    Cancelled,
}

/// Shorthand for results of the core.
pub type Result<T> = std::result::Result<T, FusionError>;
