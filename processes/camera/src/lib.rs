//! The camera process's library: the `[camera]` configuration, the chessboard renderer
//! of the simulated backend, and sensor effects. `src/main.rs` wires them to iceoryx2.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod render;
pub mod sensor;

pub use config::{CameraBackend, CameraConfig, CameraFile};
pub use render::Renderer;
