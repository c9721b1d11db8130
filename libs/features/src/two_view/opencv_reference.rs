//! OpenCV's own two-view pose, the reference the natural-scene path is scored against
//! (`examples/score_natural.rs`, `tests/natural_real_pairs.rs`): the same matches, its
//! 5-point solver.

use crate::two_view::point_pairs::REAL_IMAGE_THRESHOLD_PX;
use nalgebra::{Matrix3, Point2, Vector3};
use opencv::core::{Mat, Point2d, Vector};
use opencv::prelude::*;

/// A rotation, a unit translation and OpenCV's count of points in front.
pub type Pose = (Matrix3<f64>, Vector3<f64>, i32);

/// OpenCV's pose of view 2 relative to view 1 from undistorted pixel correspondences
/// (two cameras, one `K` each): `findEssentialMat` (5-point RANSAC, threshold
/// [`REAL_IMAGE_THRESHOLD_PX`], confidence 0.999) on normalised coordinates, then
/// `recoverPose`. `None` when OpenCV finds no single essential matrix; a singular `K`
/// is an error.
pub fn opencv_pose(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
) -> opencv::Result<Option<Pose>> {
    let norm = |pts: &[Point2<f64>], k: &Matrix3<f64>| -> opencv::Result<Vector<Point2d>> {
        let inv = k.try_inverse().ok_or_else(|| {
            opencv::Error::new(opencv::core::StsBadArg, "singular camera matrix K")
        })?;
        Ok(pts
            .iter()
            .map(|p| {
                let v = inv * Vector3::new(p.x, p.y, 1.0);
                Point2d::new(v.x / v.z, v.y / v.z)
            })
            .collect())
    };
    let (p1, p2) = (norm(x1, k1)?, norm(x2, k2)?);
    let eye = Mat::from_slice_2d(&[[1.0f64, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])?;
    let f = 0.5 * (k1[(0, 0)] + k2[(0, 0)]);
    let mut mask = Mat::default();
    let e = opencv::calib3d::find_essential_mat_matrix(
        &p1,
        &p2,
        &eye,
        opencv::calib3d::RANSAC,
        0.999,
        REAL_IMAGE_THRESHOLD_PX / f,
        &mut mask,
    )?;
    if e.rows() != 3 || e.cols() != 3 {
        return Ok(None); // none, or several stacked solutions
    }
    let (mut r, mut t) = (Mat::default(), Mat::default());
    let good =
        opencv::calib3d::recover_pose_estimated(&e, &p1, &p2, &eye, &mut r, &mut t, &mut mask)?;
    let at = |m: &Mat, i: i32, j: i32| -> opencv::Result<f64> { m.at_2d::<f64>(i, j).copied() };
    let mut rm = Matrix3::zeros();
    for i in 0..3 {
        for j in 0..3 {
            rm[(i, j)] = at(&r, i as i32, j as i32)?;
        }
    }
    let tv = Vector3::new(at(&t, 0, 0)?, at(&t, 1, 0)?, at(&t, 2, 0)?);
    Ok(Some((rm, tv, good)))
}
