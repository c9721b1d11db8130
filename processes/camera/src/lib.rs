//! The camera process's library: the `[camera]` configuration, the chessboard renderer
//! of the simulated backend, and sensor effects. `src/main.rs` wires them to iceoryx2.
#![warn(missing_docs)]

pub mod config;
pub mod render;
pub mod sensor;

pub use config::{CameraBackend, CameraConfig, CameraFile};
pub use render::Renderer;
