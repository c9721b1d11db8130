//! Target features with OpenCV, the per-frame measurement of each target, and the
//! two-view pipelines. The estimators behind them are [`vs_estimators`] (pure Rust);
//! the images come through [`vs_imaging`].
//!
//! - [`board`]: the chessboard (corners, their parity and order, the saddle-point
//!   detector, the per-frame [`board::frame_processor::FrameProcessor`]: the homography
//!   path).
//! - [`markers`]: ArUco markers on walls (detection, id correspondences, the per-frame
//!   API).
//! - [`natural`]: ORB features of natural scenes (matching, neighbourhood support,
//!   sub-pixel refinement, the dominant plane's repeats and its image alignment).
//! - [`epipolar_frame`]: the per-frame API of the markers and natural targets, through
//!   `F` (or a plane where one explains the matches).
//! - [`direct_alignment`]: a homography refined by aligning two gray images, used by the
//!   board and the natural targets.
//! - [`two_view`]: the stereo-pair pipelines behind `vservo two-view`, and real images
//!   turned, rolled or zoomed with known geometry.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod board;
pub mod direct_alignment;
pub mod epipolar_frame;
pub mod markers;
pub mod natural;
pub mod two_view;
