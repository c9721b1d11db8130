//! Relative pose and epipoles of two images of a non-planar scene, for
//! `vservo two-view --target markers | natural`: correspondences from ArUco markers
//! (by id) or ORB features (by descriptor), then the general two-view pose of
//! [`vs_estimators::essential_pose`]. Planar points or no baseline leave `F` undetermined:
//! they are reported with the method that does explain them (the plane's
//! homography), its pose, and the reason `F` was not used.

use crate::epipolar_frame::gray_of;
use crate::epipolar_frame::ORB_FEATURES;
use crate::markers::detection::{correspondences, detect};
use crate::natural::orb_matcher::{CommonMotion, OrbMatcher};
use crate::natural::plane_alignment::align_plane;
use crate::natural::plane_repeats::{PairView, PlaneRepeatCheck};
use crate::two_view::chessboard_pair::{pixel, TwoView};
use crate::two_view::upright_view::{turned_back, upright_view, MAX_UNSCALED, MAX_UNTURNED_DEG};
use nalgebra::{Matrix3, Point2};
use opencv::core::Mat;
use vs_estimators::dominant_plane::{fit_plane, model_scores, plane_pose, ModelScores, PlaneFit};
use vs_estimators::essential_pose::general_pose;
use vs_estimators::no_measurement::NoMeasurement;
use vs_estimators::pose_error::rotation_rows;
use vs_estimators::robust::Correspondences;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::distortion::undistort;

/// RANSAC threshold on the Sampson distance for real images, pixels.
pub const REAL_IMAGE_THRESHOLD_PX: f64 = 1.0;

/// Where a two-view pair's correspondences come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointSource {
    /// ArUco markers (`DICT_4X4_50`), matched by id and corner.
    Markers,
    /// ORB features, matched by descriptor.
    Natural,
}

/// Raw (distorted) pixel correspondences `(left, right)` of a pair.
pub fn raw_correspondences(
    left: &Mat,
    right: &Mat,
    source: PointSource,
) -> Result<Correspondences, NoMeasurement> {
    let bad = |e: opencv::Error| NoMeasurement::BadFrame(e.to_string());
    let (l, r) = (gray_of(left)?, gray_of(right)?);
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

fn failed(reason: &NoMeasurement, method: Option<&str>, inliers: usize) -> TwoView {
    TwoView {
        method: method.map(str::to_string),
        inliers,
        ..TwoView::failed(reason.to_string())
    }
}

/// Below this `|t| / d` (translation over the plane's distance), the homography is
/// a rotation: no baseline, no epipoles (Remark 1's pure rotation).
pub const PURE_ROTATION_T_OVER_D: f64 = 1e-3;

/// The pose of a pair from undistorted correspondences: `F`'s (method
/// `fundamental`), or, when one plane explains the matches as well as `F` does
/// (Torr's GRIC, [`vs_estimators::dominant_plane`]), the plane's homography decomposed
/// (method `homography`, or `pure_rotation` without a baseline), with the reason `F`
/// was not used.
pub fn pose_of_points(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k_left: &Matrix3<f64>,
    k_right: &Matrix3<f64>,
) -> TwoView {
    pose_and_plane(x1, x2, k_left, k_right).view
}

/// [`pose_of_points`]'s view, with the dominant plane it fitted and the two models'
/// scores.
struct PoseAndPlane {
    view: TwoView,
    /// `None` when `F` failed before a plane was fitted, or no plane was found.
    plane: Option<PlaneFit>,
    /// `Some` when the plane won (the view is the plane's).
    plane_scores: Option<ModelScores>,
}

fn pose_and_plane(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k_left: &Matrix3<f64>,
    k_right: &Matrix3<f64>,
) -> PoseAndPlane {
    let pose = match general_pose(x1, x2, k_left, k_right, REAL_IMAGE_THRESHOLD_PX) {
        Ok(p) => p,
        Err(e) => {
            return PoseAndPlane {
                view: failed(&e, None, 0),
                plane: None,
                plane_scores: None,
            }
        }
    };
    let f = vs_estimators::essential_pose::fundamental_of_pose(&pose, k_left, k_right);
    let plane = fit_plane(x1, x2);
    let scores = plane
        .as_ref()
        .and_then(|p| model_scores(x1, x2, &f, &pose.inliers, p, pose.rms_px.max(0.1)));
    if let (Some(plane), Some(scores)) = (&plane, scores) {
        if scores.plane_wins() {
            return PoseAndPlane {
                view: plane_view(plane, &scores, x1, k_left, k_right),
                plane: Some(plane.clone()),
                plane_scores: Some(scores),
            };
        }
    }
    let (r, t) = (pose.r, pose.t);
    let centre_right_in_left = -(r.transpose() * t);
    let view = TwoView {
        detected: true,
        method: Some("fundamental".into()),
        rotation: Some(rotation_rows(&r)),
        translation_dir: Some([t.x, t.y, t.z]),
        epipole_left_px: pixel(&(k_left * centre_right_in_left)),
        epipole_right_px: pixel(&(k_right * t)),
        inliers: pose.inlier_count,
        rms_px: Some(pose.rms_px),
        reason: None,
    };
    PoseAndPlane {
        view,
        plane,
        plane_scores: None,
    }
}

/// The pair as the plane gives it, once GRIC has chosen the plane.
fn plane_view(
    plane: &PlaneFit,
    scores: &ModelScores,
    x1: &[Point2<f64>],
    k_left: &Matrix3<f64>,
    k_right: &Matrix3<f64>,
) -> TwoView {
    let why = format!(
        "one homography explains the matches as well as F (GRIC {:.0} against {:.0} over {} matches, {} homography inliers of {}): the points are planar or there is no baseline, F is undetermined",
        scores.homography,
        scores.fundamental,
        scores.scored,
        plane.inlier_count,
        x1.len()
    );
    let Some(motion) = plane_pose(plane, x1, k_left, k_right) else {
        return failed(
            &NoMeasurement::Degenerate(format!("{why}; no physically valid decomposition")),
            Some("homography"),
            plane.inlier_count,
        );
    };
    let r = motion.r;
    let baseline = motion.t_over_d.norm() >= PURE_ROTATION_T_OVER_D;
    let t = if baseline {
        Some(motion.t_over_d.normalize())
    } else {
        None
    };
    TwoView {
        detected: true,
        method: Some(
            if baseline {
                "homography"
            } else {
                "pure_rotation"
            }
            .into(),
        ),
        rotation: Some(rotation_rows(&r)),
        translation_dir: t.map(|t| [t.x, t.y, t.z]),
        epipole_left_px: t.and_then(|t| pixel(&(k_left * (-(r.transpose() * t))))),
        epipole_right_px: t.and_then(|t| pixel(&(k_right * t))),
        inliers: plane.inlier_count,
        rms_px: Some(plane.rms_px),
        reason: Some(why),
    }
}

/// The pose of a pair from its raw (distorted) correspondences: undistorted, then
/// [`pose_of_points`]. For ORB matches (`source` natural) that give `F`, the matches
/// off the dominant plane that the plane explains by their appearance are dropped
/// ([`crate::natural::plane_repeats`]: mismatches on a repeated pattern) and the pose is taken
/// again. Where the plane is the model, its homography is refined on the images
/// ([`crate::natural::plane_alignment`]) before it is decomposed. Returns the view and the
/// undistorted correspondences it used.
pub fn pose_of_pair(
    left_gray: &Mat,
    right_gray: &Mat,
    cals: (&CameraCalibration, &CameraCalibration),
    raw: (&[Point2<f64>], &[Point2<f64>]),
    source: PointSource,
) -> Result<(TwoView, Correspondences), NoMeasurement> {
    let bad = |e: opencv::Error| NoMeasurement::BadFrame(format!("undistortion: {e}"));
    let (cal_left, cal_right) = cals;
    let (x1, x2) = (
        undistort(raw.0, cal_left).map_err(bad)?,
        undistort(raw.1, cal_right).map_err(bad)?,
    );
    let first = pose_and_plane(&x1, &x2, &cal_left.k, &cal_right.k);
    let (result, used) = match (&first.plane, source, first.plane_scores) {
        // F won over the plane, on ORB matches: drop the plane's repeats, if any.
        (Some(plane), PointSource::Natural, None)
            if first.view.method.as_deref() == Some("fundamental") =>
        {
            let pair = PairView {
                left: left_gray,
                right: right_gray,
                cal_left,
                cal_right,
                raw,
                undistorted: (&x1, &x2),
            };
            let repeats = PlaneRepeatCheck::default()
                .repeats(&pair, plane)
                .map_err(|e| NoMeasurement::BadFrame(format!("plane check: {e}")))?;
            if repeats.contains(&true) {
                let kept: Correspondences = x1
                    .iter()
                    .zip(&x2)
                    .zip(&repeats)
                    .filter(|(_, r)| !**r)
                    .map(|((a, b), _)| (*a, *b))
                    .unzip();
                (
                    pose_and_plane(&kept.0, &kept.1, &cal_left.k, &cal_right.k),
                    kept,
                )
            } else {
                (first, (x1, x2))
            }
        }
        _ => (first, (x1, x2)),
    };
    let (Some(plane), Some(scores)) = (&result.plane, result.plane_scores) else {
        return Ok((result.view, used));
    };
    let aligned = align_plane(left_gray, right_gray, cals, plane, (&used.0, &used.1))
        .map_err(|e| NoMeasurement::BadFrame(format!("plane alignment: {e}")))?;
    let Some(aligned) = aligned else {
        return Ok((result.view, used));
    };
    let mut view = plane_view(&aligned.plane, &scores, &used.0, &cal_left.k, &cal_right.k);
    if let Some(reason) = view.reason.as_mut() {
        reason.push_str(&format!(
            "; the homography refined on {} pixels of the images (gray RMS {:.1})",
            aligned.pixels, aligned.gray_rms
        ));
    }
    Ok((view, used))
}

/// Estimates the relative pose of a pair of a non-planar scene.
pub fn points_pair(
    left: &Mat,
    right: &Mat,
    cal_left: &CameraCalibration,
    cal_right: &CameraCalibration,
    source: PointSource,
) -> TwoView {
    let pose = match source {
        PointSource::Natural => natural_pose_of_pair(left, right, (cal_left, cal_right)),
        PointSource::Markers => raw_correspondences(left, right, source).and_then(|raw| {
            let (l, r) = (gray_of(left)?, gray_of(right)?);
            pose_of_pair(&l, &r, (cal_left, cal_right), (&raw.0, &raw.1), source)
        }),
    };
    match pose {
        Ok((view, _)) => view,
        Err(e) => failed(&e, None, 0),
    }
}

/// The natural path's pose of a pair, and the undistorted matches it used (pixels of
/// each camera's own `K`). A right view turned against the left about the optical
/// axis by more than [`MAX_UNTURNED_DEG`], or scaled by more than [`MAX_UNSCALED`], is
/// first turned upright and to the left's scale ([`crate::two_view::upright_view`]); the pose
/// found against it, and its matches, are turned back. Without a turn, the matches
/// that measured it are the ones used.
pub fn natural_pose_of_pair(
    left: &Mat,
    right: &Mat,
    (cal_left, cal_right): (&CameraCalibration, &CameraCalibration),
) -> Result<(TwoView, Correspondences), NoMeasurement> {
    let bad = |e: opencv::Error| NoMeasurement::BadFrame(e.to_string());
    let (l, r) = (gray_of(left)?, gray_of(right)?);
    let mut matcher = OrbMatcher::new(&l, ORB_FEATURES).map_err(bad)?;
    let putative = matcher.putative(&r).map_err(bad)?;
    let needs_turning = |m: &CommonMotion| {
        m.turn_rad.abs().to_degrees() > MAX_UNTURNED_DEG || m.scale.ln().abs() > MAX_UNSCALED.ln()
    };
    let Some(motion) = putative.common_motion().filter(needs_turning) else {
        let raw = matcher.refined(&r, &putative);
        if raw.0.is_empty() {
            return Err(NoMeasurement::NoTarget);
        }
        return pose_of_pair(
            &l,
            &r,
            (cal_left, cal_right),
            (&raw.0, &raw.1),
            PointSource::Natural,
        );
    };
    let right_up = upright_view(right, cal_right, motion.turn_rad, motion.scale)
        .map_err(NoMeasurement::BadFrame)?;
    // The left view as the same kind of image, undistorted and resampled (a roll of
    // 0): sharper than the turned view, it matched and aligned worse against it.
    let left_up = upright_view(left, cal_left, 0.0, 1.0).map_err(NoMeasurement::BadFrame)?;
    let raw = raw_correspondences(&left_up.image, &right_up.image, PointSource::Natural)?;
    let (l, r) = (gray_of(&left_up.image)?, gray_of(&right_up.image)?);
    let (view, used) = pose_of_pair(
        &l,
        &r,
        (&left_up.calibration, &right_up.calibration),
        (&raw.0, &raw.1),
        PointSource::Natural,
    )?;
    let back = turned_back(view, (&left_up, &right_up), (&cal_left.k, &cal_right.k));
    let used = (
        left_up.undistorted_back(&used.0, &cal_left.k),
        right_up.undistorted_back(&used.1, &cal_right.k),
    );
    Ok((back, used))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};

    /// 150 points seen from two cameras 1 m apart, half a pixel of noise, one in five
    /// mismatched: on one plane they are reported as a homography, spread in depth as
    /// a fundamental-matrix pose.
    #[test]
    fn planar_matches_are_reported_as_such_and_deep_ones_give_a_pose() {
        let k = Matrix3::new(600.0, 0.0, 320.0, 0.0, 600.0, 240.0, 0.0, 0.0, 1.0);
        let r = nalgebra::Rotation3::from_euler_angles(0.02, -0.1, 0.01).into_inner();
        let t = Vector3::new(-1.0, 0.05, 0.1);
        let views = |depth: &dyn Fn(&mut rand_chacha::ChaCha8Rng) -> f64| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
            let proj = |v: Vector3<f64>| {
                let h = k * v;
                Point2::new(h.x / h.z, h.y / h.z)
            };
            let (mut x1, mut x2) = (vec![], vec![]);
            for i in 0..150 {
                let z = depth(&mut rng);
                let p = Vector3::new(
                    rng.random_range(-0.4..0.4) * z,
                    rng.random_range(-0.3..0.3) * z,
                    z,
                );
                let mut n = || {
                    nalgebra::Vector2::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5))
                };
                let a = proj(p) + n();
                let b = if i % 5 == 0 {
                    Point2::new(rng.random_range(0.0..640.0), rng.random_range(0.0..480.0))
                } else {
                    proj(r * p + t) + n()
                };
                x1.push(a);
                x2.push(b);
            }
            (x1, x2)
        };
        let (p1, p2) = views(&|_| 8.0);
        let plane = pose_of_points(&p1, &p2, &k, &k);
        assert_eq!(plane.method.as_deref(), Some("homography"), "{plane:?}");
        assert!(plane
            .reason
            .as_deref()
            .unwrap()
            .contains("F is undetermined"));
        let rm = Matrix3::from_row_slice(&plane.rotation.unwrap().concat());
        let tp = Vector3::from(plane.translation_dir.unwrap());
        assert!(
            vs_estimators::pose_error::rotation_error_deg(&rm, &r) < 0.3,
            "{plane:?}"
        );
        assert!(
            vs_estimators::pose_error::direction_error_deg(&tp, &t.normalize()) < 2.0,
            "{plane:?}"
        );
        let (d1, d2) = views(&|rng| rng.random_range(4.0..20.0));
        let deep = pose_of_points(&d1, &d2, &k, &k);
        assert_eq!(deep.method.as_deref(), Some("fundamental"), "{deep:?}");
        let rm = Matrix3::from_row_slice(&deep.rotation.unwrap().concat());
        assert!(vs_estimators::pose_error::rotation_error_deg(&rm, &r) < 0.3);
    }
}
