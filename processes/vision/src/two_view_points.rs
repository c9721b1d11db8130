//! Relative pose and epipoles of two images of a non-planar scene, for
//! `vservo two-view --target markers | natural`: correspondences from ArUco markers
//! (by id) or ORB features (by descriptor), then the general two-view pose of
//! [`crate::essential_pose`]. Planar points or no baseline leave `F` undetermined:
//! they are reported with the method that does explain them and a reason, not as a
//! pose.

use crate::calibration::CameraCalibration;
use crate::chessboard::undistort;
use crate::epipolar_frame::ORB_FEATURES;
use crate::essential_pose::general_pose;
use crate::frame::NoMeasurement;
use crate::homography::HomographySolver;
use crate::marker_target::{correspondences, detect};
use crate::natural_scene::OrbMatcher;
use crate::robust::{estimate, Correspondences, Method};
use crate::two_view::TwoView;
use nalgebra::{Matrix3, Point2, Vector3};
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;

/// RANSAC threshold on the Sampson distance for real images, pixels.
pub const REAL_IMAGE_THRESHOLD_PX: f64 = 1.0;

/// Points are called planar (or without baseline) when one homography keeps this
/// share of `F`'s inliers within twice `F`'s threshold (it has a two-dimensional
/// residual against `F`'s one).
pub const PLANAR_INLIER_SHARE: f64 = 0.95;

/// Where a two-view pair's correspondences come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointSource {
    /// ArUco markers (`DICT_4X4_50`), matched by id and corner.
    Markers,
    /// ORB features, matched by descriptor.
    Natural,
}

fn gray(image: &Mat) -> opencv::Result<Mat> {
    if image.channels() == 1 {
        return Ok(image.clone());
    }
    let mut g = Mat::default();
    imgproc::cvt_color(image, &mut g, imgproc::COLOR_BGR2GRAY, 0)?;
    Ok(g)
}

/// Raw (distorted) pixel correspondences `(left, right)` of a pair.
pub fn raw_correspondences(
    left: &Mat,
    right: &Mat,
    source: PointSource,
) -> Result<Correspondences, NoMeasurement> {
    let bad = |e: opencv::Error| NoMeasurement::BadFrame(e.to_string());
    let (l, r) = (gray(left).map_err(bad)?, gray(right).map_err(bad)?);
    match source {
        PointSource::Markers => {
            let (a, b) = (detect(&l).map_err(bad)?, detect(&r).map_err(bad)?);
            let (x1, x2, ids) = correspondences(&a, &b);
            if ids.is_empty() {
                return Err(NoMeasurement::NoTarget);
            }
            Ok((x1, x2))
        }
        PointSource::Natural => {
            let mut m = OrbMatcher::new(&l, ORB_FEATURES).map_err(bad)?;
            let (x1, x2) = m.matches(&r).map_err(bad)?;
            if x1.is_empty() {
                return Err(NoMeasurement::NoTarget);
            }
            Ok((x1, x2))
        }
    }
}

fn pixel(e: &Vector3<f64>) -> Option<[f64; 2]> {
    (e.z.abs() > 1e-12 * e.norm()).then(|| [e.x / e.z, e.y / e.z])
}

fn failed(reason: &NoMeasurement, method: Option<&str>, inliers: usize) -> TwoView {
    TwoView {
        detected: false,
        method: method.map(str::to_string),
        rotation: None,
        translation_dir: None,
        epipole_left_px: None,
        epipole_right_px: None,
        inliers,
        rms_px: None,
        reason: Some(reason.to_string()),
    }
}

/// The pose of a pair from undistorted correspondences.
pub fn pose_of_points(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k_left: &Matrix3<f64>,
    k_right: &Matrix3<f64>,
) -> TwoView {
    let pose = match general_pose(x1, x2, k_left, k_right, REAL_IMAGE_THRESHOLD_PX) {
        Ok(p) => p,
        Err(e) => return failed(&e, None, 0),
    };
    let h = estimate(
        &HomographySolver { x1, x2 },
        Method::Ransac {
            threshold_px: 2.0 * REAL_IMAGE_THRESHOLD_PX,
            confidence: 0.999,
            max_iterations: 2000,
        },
        5,
    );
    let h_share = h.as_ref().map_or(0.0, |h| {
        let both = h
            .inliers
            .iter()
            .zip(&pose.inliers)
            .filter(|(a, b)| **a && **b)
            .count();
        both as f64 / pose.inlier_count.max(1) as f64
    });
    if h_share >= PLANAR_INLIER_SHARE {
        return failed(
            &NoMeasurement::Degenerate(format!(
                "one homography explains {:.0}% of F's inliers: the points are planar or there is no baseline, F is undetermined",
                100.0 * h_share
            )),
            Some("homography"),
            h.map_or(0, |h| h.inlier_count),
        );
    }
    let (r, t) = (pose.r, pose.t);
    let centre_right_in_left = -(r.transpose() * t);
    TwoView {
        detected: true,
        method: Some("fundamental".into()),
        rotation: Some([
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ]),
        translation_dir: Some([t.x, t.y, t.z]),
        epipole_left_px: pixel(&(k_left * centre_right_in_left)),
        epipole_right_px: pixel(&(k_right * t)),
        inliers: pose.inlier_count,
        rms_px: Some(pose.rms_px),
        reason: None,
    }
}

/// Estimates the relative pose of a pair of a non-planar scene.
pub fn points_pair(
    left: &Mat,
    right: &Mat,
    cal_left: &CameraCalibration,
    cal_right: &CameraCalibration,
    source: PointSource,
) -> TwoView {
    let (r1, r2) = match raw_correspondences(left, right, source) {
        Ok(x) => x,
        Err(e) => return failed(&e, None, 0),
    };
    let (Ok(x1), Ok(x2)) = (undistort(&r1, cal_left), undistort(&r2, cal_right)) else {
        return failed(
            &NoMeasurement::BadFrame("undistortion failed".into()),
            None,
            0,
        );
    };
    pose_of_points(&x1, &x2, &cal_left.k, &cal_right.k)
}
