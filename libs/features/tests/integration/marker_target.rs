//! The non-planar marker target: rendering, detection, id-based correspondences that
//! survive partial visibility, and the fundamental-matrix path on them.

use nalgebra::Matrix3;
use vs_estimators::fundamental::{epipoles, FundamentalSolver};
use vs_estimators::robust::{estimate, Method};
use vs_features::markers::detection::{correspondences, detect};
use vs_geometry::{PinholeCamera, Pose2, DESIRED_POSE};
use vs_imaging::marker_render::MarkerTarget;

fn k(cam: &PinholeCamera) -> Matrix3<f64> {
    Matrix3::new(
        cam.fx_px, 0.0, cam.cx_px, 0.0, cam.fy_px, cam.cy_px, 0.0, 0.0, 1.0,
    )
}

#[test]
fn detected_corners_match_the_projected_target() {
    let cam = PinholeCamera::paper_kinect();
    let target = MarkerTarget::three_walls(4.0);
    let pose = Pose2::new(0.6, -1.0, 0.55 * std::f64::consts::PI);
    let found = detect(&target.render(&cam, &pose).unwrap()).unwrap();
    assert_eq!(found.len(), 9);
    let mut worst: f64 = 0.0;
    for m in &target.markers {
        for (c, d) in m.corners.iter().zip(&found[&m.id]) {
            let p = cam.project_px(&pose.camera_from_world(c)).unwrap();
            worst = worst.max((p - d).norm());
        }
    }
    assert!(worst < 1.0, "largest corner error {worst} px");
}

#[test]
fn the_epipole_of_the_non_planar_target_is_recovered() {
    let cam = PinholeCamera::paper_kinect();
    let target = MarkerTarget::three_walls(4.0);
    let desired = detect(&target.render(&cam, &DESIRED_POSE).unwrap()).unwrap();
    for pose in [
        Pose2::new(0.6, -1.0, 0.55 * std::f64::consts::PI),
        Pose2::new(-0.8, -0.5, 0.45 * std::f64::consts::PI),
    ] {
        let current = detect(&target.render(&cam, &pose).unwrap()).unwrap();
        let (x1, x2, ids) = correspondences(&desired, &current);
        assert!(ids.len() >= 6, "{} common markers", ids.len());
        let fit = estimate(
            &FundamentalSolver { x1: &x1, x2: &x2 },
            Method::Ransac {
                threshold_px: 1.0,
                confidence: 0.999,
                max_iterations: 2000,
            },
            1,
        )
        .unwrap();
        // Epipole in the desired image: the current camera centre seen from the desired one.
        let (e1, _) = epipoles(&fit.model).unwrap();
        let truth = DESIRED_POSE.camera_from_world(&pose.camera_centre());
        let ray = (k(&cam).try_inverse().unwrap() * e1).normalize();
        let angle = ray
            .dot(&truth.normalize())
            .abs()
            .clamp(0.0, 1.0)
            .acos()
            .to_degrees();
        assert!(angle < 3.0, "{pose:?}: epipole ray off by {angle} deg");
        eprintln!(
            "{pose:?}: {} of {} inliers, rms {:.3} px, epipole ray error {angle:.2} deg",
            fit.inlier_count,
            x1.len(),
            fit.rms_px
        );
        // The locally optimised refit keeps corners within 2.5 robust sigma (0.2 px RMS).
        assert!(fit.inlier_count * 4 >= x1.len() * 3);
    }
}

#[test]
fn correspondences_survive_markers_leaving_the_view() {
    let cam = PinholeCamera::paper_kinect();
    let target = MarkerTarget::three_walls(4.0);
    let desired = detect(&target.render(&cam, &DESIRED_POSE).unwrap()).unwrap();
    // Turned to the right: the left wall leaves the narrow (55 degree) view.
    let pose = Pose2::new(0.3, 0.5, 0.38 * std::f64::consts::PI);
    let current = detect(&target.render(&cam, &pose).unwrap()).unwrap();
    assert!(
        current.len() < 9 && current.len() >= 3,
        "{} markers in view",
        current.len()
    );
    let (x1, x2, ids) = correspondences(&desired, &current);
    assert_eq!(x1.len(), 4 * ids.len());
    // Every pair is the same physical corner: check against the projected truth.
    for (i, id) in ids.iter().enumerate() {
        let m = target.markers.iter().find(|m| m.id == *id).unwrap();
        for c in 0..4 {
            let p = cam
                .project_px(&pose.camera_from_world(&m.corners[c]))
                .unwrap();
            let q = cam
                .project_px(&DESIRED_POSE.camera_from_world(&m.corners[c]))
                .unwrap();
            assert!((p - x2[4 * i + c]).norm() < 1.0 && (q - x1[4 * i + c]).norm() < 1.0);
        }
    }
}

/// The per-frame API on rendered images of the marker target: the fundamental-matrix
/// path, with the heading and epipoles near the true geometry; a frame without markers
/// is a typed reason. Measured at the two poses: heading 0.025 and 0.012 degrees off,
/// epipole bearings 0.02-0.10 degrees (docs/RESULTS.md).
#[test]
fn the_marker_frame_processor_measures_the_true_geometry() {
    use vs_estimators::epipolar_measurement::{EpipolarConfig, EpipolarModel};
    use vs_estimators::no_measurement::NoMeasurement;
    use vs_features::markers::marker_frame::MarkerFrameProcessor;
    use vs_imaging::calibration::CameraCalibration;
    let cam = PinholeCamera::paper_kinect();
    let target = MarkerTarget::three_walls(4.0);
    let cfg = EpipolarConfig {
        focal_length_m: cam.focal_length_m,
        ..EpipolarConfig::default()
    };
    let desired = target.render(&cam, &DESIRED_POSE).unwrap();
    let mut p = MarkerFrameProcessor::new(CameraCalibration::ideal(&cam), &desired, cfg).unwrap();
    assert_eq!(p.desired_markers(), 9);
    for pose in [
        Pose2::new(0.6, -1.0, 0.55 * std::f64::consts::PI),
        Pose2::new(-0.8, -0.5, 0.45 * std::f64::consts::PI),
    ] {
        let out = p.process(&target.render(&cam, &pose).unwrap()).unwrap();
        let m = &out.epipolar;
        let truth = vs_geometry::epipoles::by_projection(&pose, cam.focal_length_m).unwrap();
        let bearing = |e: f64| (e / cam.focal_length_m).atan().to_degrees();
        let errors = (
            (m.heading_error_rad - pose.heading_error_rad()).to_degrees(),
            bearing(m.e_au_m.unwrap()) - bearing(truth.e_au_m),
            bearing(m.e_du_m.unwrap()) - bearing(truth.e_du_m),
        );
        eprintln!(
            "{pose:?}: {:?}, {} markers, errors (heading, e_au, e_du bearings) {errors:.3?} deg",
            m.model,
            out.common_ids.len()
        );
        assert_eq!(m.model, EpipolarModel::Fundamental);
        assert_eq!(m.desired_centre_behind, truth.desired_centre_behind);
        assert!(
            errors.0.abs() < 0.5 && errors.1.abs() < 2.0 && errors.2.abs() < 2.0,
            "{errors:?}"
        );
    }
    let blank = opencv::core::Mat::new_rows_cols_with_default(
        480,
        640,
        opencv::core::CV_8UC1,
        opencv::core::Scalar::all(255.0),
    )
    .unwrap();
    assert_eq!(p.process(&blank).unwrap_err(), NoMeasurement::NoTarget);
    let wide = opencv::core::Mat::new_rows_cols_with_default(
        480,
        640,
        opencv::core::CV_16UC1,
        opencv::core::Scalar::all(0.0),
    )
    .unwrap();
    for bad in [opencv::core::Mat::default(), wide] {
        assert!(matches!(p.process(&bad), Err(NoMeasurement::BadFrame(_))));
    }
}
