//! Frames, pinhole camera, epipoles, scenes, step 3's feature error and the robot model
//! (twist, limits, actuator, unicycle): the bottom layer that the laws, the estimators,
//! imaging, the simulator and every process share.
//!
//! # Conventions (see also `ARCHITECTURE.md`)
//! - The world is the floor plane `(x, y)` plus height `z` up. A robot pose is
//!   [`Pose2`] `(x, y, theta)`, `theta` measured from the world `x` axis.
//! - The camera sits on the robot's axis at the origin of the robot frame and looks
//!   along the heading. Its frame is OpenCV's: `x` right (image `u`), `y` down
//!   (image `v`), `z` forward.
//! - The desired configuration is `(0, 0, pi/2)` ([`DESIRED_POSE`], the paper's Fig. 4):
//!   the desired camera looks along the world `+y` axis.
//! - Epipoles are in the controller's metric image-plane units: metres on an image
//!   plane at focal distance `f` (the paper's `f = 0.04 m`), `u` measured from the
//!   principal point. [`PinholeCamera`] converts to and from pixels.
//!
//! ```
//! use vs_geometry::{epipoles, Pose2};
//! let pose = Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
//! let e = epipoles::closed_form(&pose, 0.04).expect("defined away from y = 0");
//! assert!((e.e_du_m - 0.08).abs() < 1e-12); // eq. (3): f x / y
//! ```
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod camera;
pub mod chessboard_target;
pub mod epipoles;
pub mod feature_error;
pub mod marker_scene;
pub mod photo_scene;
pub mod pose;
pub mod robot;
pub mod scene;

pub use camera::{CameraError, PinholeCamera};
pub use chessboard_target::{ChessboardError, ChessboardTarget};
pub use epipoles::{Epipoles, EpipolesUndefined};
pub use feature_error::{FeatureError, FeatureNorm};
pub use marker_scene::{Marker, MarkerScene, MarkerSceneError, MarkerWall};
pub use photo_scene::{PhotoScene, PhotoSceneError, PhotoWall};
pub use pose::{parse_pose, wrap_angle, Pose2, DESIRED_POSE};
pub use robot::{unicycle, Actuator, ActuatorConfig, LimitsConfig, Twist};
pub use scene::{Region, Scene, SceneError};

/// A 3D point in the world frame, metres.
pub type Point3 = nalgebra::Point3<f64>;
