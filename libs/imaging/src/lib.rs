//! Camera imaging, shared by the camera process and vision: a real camera's
//! calibration file and lens distortion, gray images, the three renderers of the
//! simulated camera (the chessboard, the ArUco marker walls and walls of photographs) and its sensor effects,
//! and the repository's image data.
//!
//! ```
//! use vs_geometry::{ChessboardTarget, PinholeCamera, DESIRED_POSE};
//! use vs_imaging::Renderer;
//! let renderer = Renderer::new(PinholeCamera::wide_120(), ChessboardTarget::DEFAULT_BOARD);
//! let (w, h) = renderer.size_px();
//! let mut gray = vec![0u8; w * h];
//! renderer.render_gray(&DESIRED_POSE, &mut gray);
//! assert!(gray.iter().any(|&g| g < 60) && gray.iter().any(|&g| g > 200));
//! ```
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod board_render;
pub mod calibration;
pub mod calibration_write;
pub mod distortion;
pub mod gray_image;
pub mod marker_render;
pub mod photo_render;
pub mod repo_data;
pub mod sensor;
pub mod sim_view;

pub use board_render::Renderer;
pub use calibration::CameraCalibration;
pub use gray_image::GrayImage;
pub use marker_render::MarkerTarget;
pub use photo_render::PhotoTarget;
pub use sim_view::SimView;
