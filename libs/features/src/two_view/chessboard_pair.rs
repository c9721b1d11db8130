//! Relative pose and epipoles of two views of a chessboard (the planar, homography
//! path): what `vservo two-view` runs on a stereo pair.

use crate::board::chessboard::{find_corners, BoardError, BoardSize};
use nalgebra::{Matrix3, Point2, Vector3};
use opencv::core::Mat;
use serde::{Deserialize, Serialize};
use vs_estimators::homography::{dlt, plane_normal_from_model};
use vs_estimators::plane_pose::homography_pose;
use vs_estimators::pose_error::rotation_rows;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::distortion::undistort;

/// The result of one pair, in OpenCV's stereo convention `x_right = R x_left + t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwoView {
    /// Whether a pose was estimated (on the board path: the board found in both
    /// images).
    pub detected: bool,
    /// `"homography"` (a planar target or scene), `"pure_rotation"` (no baseline) or
    /// `"fundamental"`.
    pub method: Option<String>,
    /// Rotation, row-major.
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Unit translation direction.
    pub translation_dir: Option<[f64; 3]>,
    /// Epipole in the left image (the right camera centre), undistorted pixels; `None`
    /// at infinity.
    pub epipole_left_px: Option<[f64; 2]>,
    /// Epipole in the right image (the left camera centre).
    pub epipole_right_px: Option<[f64; 2]>,
    /// Correspondences consistent with the model (`method`).
    pub inliers: usize,
    /// RMS residual over the inliers, pixels: transfer error for the homography,
    /// Sampson distance for `F`.
    pub rms_px: Option<f64>,
    /// Why nothing was detected, or why `F` was not the method (the natural and
    /// marker paths on a planar scene or without a baseline).
    pub reason: Option<String>,
}

impl TwoView {
    /// Nothing detected, for `reason`.
    pub(crate) fn failed(reason: String) -> Self {
        Self {
            detected: false,
            method: None,
            rotation: None,
            translation_dir: None,
            epipole_left_px: None,
            epipole_right_px: None,
            inliers: 0,
            rms_px: None,
            reason: Some(reason),
        }
    }
}

/// Board-plane coordinates of the inner corners in the canonical order, in squares.
fn board_model(board: BoardSize) -> Vec<Point2<f64>> {
    (0..board.rows)
        .flat_map(|r| (0..board.columns).map(move |c| Point2::new(f64::from(c), f64::from(r))))
        .collect()
}

/// A homogeneous image point in pixels; `None` at infinity.
pub(crate) fn pixel(e: &Vector3<f64>) -> Option<[f64; 2]> {
    (e.z.abs() > 1e-12 * e.norm()).then(|| [e.x / e.z, e.y / e.z])
}

/// Estimates the relative pose of a stereo pair of a chessboard.
pub fn chessboard_pair(
    left: &Mat,
    right: &Mat,
    cal_left: &CameraCalibration,
    cal_right: &CameraCalibration,
    board: BoardSize,
) -> TwoView {
    let found = |img: &Mat, side: &str| {
        find_corners(img, board).map_err(|e: BoardError| format!("{side}: {e}"))
    };
    let (raw_l, raw_r) = match (found(left, "left"), found(right, "right")) {
        (Ok(l), Ok(r)) => (l, r),
        (Err(e), _) | (_, Err(e)) => return TwoView::failed(e),
    };
    let (Ok(x1), Ok(x2)) = (undistort(&raw_l, cal_left), undistort(&raw_r, cal_right)) else {
        return TwoView::failed("undistortion failed".into());
    };
    let Some(prior) =
        dlt(&board_model(board), &x1).and_then(|h| plane_normal_from_model(&h, &cal_left.k))
    else {
        return TwoView::failed("no board pose in the left view".into());
    };
    let pose = match homography_pose(&x1, &x2, &cal_left.k, &cal_right.k, &prior, 2000) {
        Ok(p) => p,
        Err(reason) => return TwoView::failed(reason),
    };
    let best = pose.motion;
    let t = best.t_over_d;
    if !(t.norm() > 1e-12) {
        return TwoView::failed("pure rotation: no translation direction".into());
    }
    let t_dir = t.normalize();
    let r: Matrix3<f64> = best.r;
    let centre_right_in_left = -(r.transpose() * t_dir);
    TwoView {
        detected: true,
        method: Some("homography".into()),
        rotation: Some(rotation_rows(&r)),
        translation_dir: Some([t_dir.x, t_dir.y, t_dir.z]),
        epipole_left_px: pixel(&(cal_left.k * centre_right_in_left)),
        epipole_right_px: pixel(&(cal_right.k * t_dir)),
        inliers: pose.inliers,
        rms_px: Some(pose.rms_px),
        reason: None,
    }
}
