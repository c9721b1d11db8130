//! Relative pose and epipoles of two views of a chessboard (the planar, homography
//! path): what `vservo two-view` runs on a stereo pair.

use crate::calibration::CameraCalibration;
use crate::chessboard::{find_corners, undistort, BoardError, BoardSize};
use crate::homography::{
    decompose, dlt, plane_normal_from_model, refine, HomographySolver, PlanarMotion,
};
use crate::robust::{estimate, Method};
use nalgebra::{Matrix3, Point2, Vector3};
use opencv::core::Mat;
use serde::{Deserialize, Serialize};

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

/// Picks, among the physically valid decompositions, the one whose plane normal is
/// closest to `prior` (the board normal seen by the left camera alone).
pub fn choose_by_normal(candidates: &[PlanarMotion], prior: &Vector3<f64>) -> Option<PlanarMotion> {
    candidates
        .iter()
        .copied()
        .max_by(|a, b| a.n.dot(prior).total_cmp(&b.n.dot(prior)))
}

/// The relative pose of two views of a plane, with the fit's quality.
#[derive(Debug, Clone, Copy)]
pub struct HomographyPose {
    /// The chosen decomposition.
    pub motion: PlanarMotion,
    /// Correspondences consistent with the model (`method`).
    pub inliers: usize,
    /// RMS residual over the inliers, pixels: transfer error for the homography,
    /// Sampson distance for `F`.
    pub rms_px: f64,
    /// The refined homography, `x2 ~ H x1`, undistorted pixels.
    pub h_px: Matrix3<f64>,
}

/// Homography path, shared by the stereo-pair command and the per-frame API: RANSAC
/// on undistorted pixels (`x2 ~ H x1`), Levenberg-Marquardt refinement on the inliers,
/// decomposition with the intrinsics, and the physically valid solution whose plane
/// normal is closest to `normal_prior` (the plane normal seen from view 1 alone).
pub fn homography_pose(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    normal_prior: &Vector3<f64>,
    max_iterations: usize,
) -> Result<HomographyPose, String> {
    let method = Method::Ransac {
        threshold_px: 1.0,
        confidence: 0.999,
        max_iterations,
    };
    let fit = estimate(&HomographySolver { x1, x2 }, method, 1).ok_or("no homography")?;
    let (in1, in2): (Vec<_>, Vec<_>) = x1
        .iter()
        .zip(x2)
        .zip(&fit.inliers)
        .filter(|(_, &k)| k)
        .map(|((a, b), _)| (*a, *b))
        .unzip();
    let h = refine(&fit.model.h, &in1, &in2);
    let candidates = decompose(&h, k1, k2, &in1);
    let motion = choose_by_normal(&candidates, normal_prior).ok_or_else(|| {
        format!(
            "no physically valid decomposition ({} candidates)",
            candidates.len()
        )
    })?;
    Ok(HomographyPose {
        motion,
        inliers: fit.inlier_count,
        rms_px: fit.rms_px,
        h_px: h,
    })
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

/// A rotation as rows, as the JSON results and the wire carry it.
pub fn rotation_rows(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
    ]
}

/// Angle between two rotations, degrees.
pub fn rotation_error_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let c = ((a * b.transpose()).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Angle between two directions, degrees.
pub fn direction_error_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a.normalize().dot(&b.normalize()))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}
