//! The camera process's library: the `[camera]` configuration, the video output of the
//! simulated backend (whose renderers and sensor are [`vs_imaging`]'s), the capture of
//! the `device` and `file` backends and the conversion into the loaned frame.
//! `src/main.rs` wires them to iceoryx2.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod capture;
pub mod config;
pub mod frame_fill;
pub mod image_folder;
pub mod pose_age;
pub mod ros2;
pub mod sim_camera;
pub mod video_out;

pub use config::{CameraBackend, CameraConfig, CameraFile};
