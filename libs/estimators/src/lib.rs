//! Two-view estimators in Rust, with no OpenCV: what turns pixel correspondences into
//! the epipoles (eqs. 3-4), the rotation and step 3's features that the laws read.
//!
//! - Models: [`fundamental`] (8-point, rank 2, Sampson distance, epipoles),
//!   [`homography`] (DLT, refinement, decomposition), [`planar_motion`] (the
//!   planar-motion F of a camera whose axis stays horizontal, and its
//!   [`planar_motion_refine`]ment), [`planar_motion_homography`], [`pure_rotation`].
//! - Robust fitting: [`robust`] (RANSAC, LMedS), [`degeneracy`] (a planar point set),
//!   [`dominant_plane`] (GRIC of a plane against `F`).
//! - Poses: [`essential_pose`] (general two-view pose), [`plane_pose`] (a plane's),
//!   [`pose_error`] (how a pose is reported and scored).
//! - [`epipolar_measurement`]: the controller's measurement from matched points.
//!
//! nalgebra serves the fixed sizes and faer the dynamic ones (the design-matrix rank
//! test for planar scenes).
//!
//! ```
//! use vs_estimators::fundamental::eight_point;
//! use vs_estimators::test_scenes::random_scene;
//! let scene = random_scene(40, 0.0, 0.0, 7);
//! let f = eight_point(&scene.x1, &scene.x2).expect("40 points in general position");
//! assert!(f.determinant().abs() < 1e-9 * f.norm());
//! ```
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod degeneracy;
pub mod dominant_plane;
pub mod epipolar_measurement;
pub mod essential_pose;
pub mod fundamental;
pub mod homography;
pub mod linear;
pub mod no_measurement;
pub mod normalize;
pub mod planar_motion;
pub mod planar_motion_homography;
pub mod planar_motion_refine;
pub mod plane_pose;
pub mod pose_error;
pub mod pure_rotation;
pub mod robust;
pub mod test_scenes;

pub use no_measurement::NoMeasurement;
