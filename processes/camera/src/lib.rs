//! The camera process's library: the `[camera]` configuration; the renderers (the chessboard, the marker walls),
//! sensor effects and video output of the simulated backend; the capture of the
//! `device` and `file` backends. `src/main.rs` wires them to iceoryx2.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod capture;
pub mod config;
pub mod frame_fill;
pub mod image_folder;
pub mod render;
pub mod sensor;
pub mod sim_view;
pub mod video_out;

pub use config::{CameraBackend, CameraConfig, CameraFile};
pub use render::Renderer;
pub use sim_view::SimView;
