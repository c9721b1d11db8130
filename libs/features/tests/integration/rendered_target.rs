//! The simulated camera's images, checked with the vision library: the board is found
//! where the geometry projects it, and the per-frame pipeline recovers the pose.

use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use vs_deployment::SceneConfig;
use vs_features::board::chessboard::{find_corners, BoardSize};
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_geometry::{epipoles, Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::Renderer;

fn image(r: &Renderer, pose: &Pose2) -> Mat {
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(pose, &mut px);
    let m = Mat::from_slice(&px)
        .unwrap()
        .reshape(1, h as i32)
        .unwrap()
        .try_clone()
        .unwrap();
    assert_eq!(m.typ(), CV_8UC1);
    m
}

fn scene() -> SceneConfig {
    SceneConfig::default()
}

fn calibration(s: &SceneConfig) -> CameraCalibration {
    CameraCalibration::ideal(&s.camera)
}

/// The renderer and a full-resolution per-frame processor against the desired view.
fn renderer_and_processor(s: &SceneConfig) -> (Renderer, FrameProcessor) {
    let r = Renderer::new(s.camera, s.target);
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    let cfg = FrameConfig {
        detection_downscale: 1,
        ..FrameConfig::default()
    };
    let fp = FrameProcessor::new(calibration(s), board, &image(&r, &DESIRED_POSE), cfg).unwrap();
    (r, fp)
}

/// Corners found by OpenCV on the rendered image lie within 0.15 px of the projections
/// of the board's inner corners (checked at the goal, the Table 1 start and the
/// closest approach). Measured: 0.095-0.099 px; the squares are 8.6 px at the goal.
#[test]
fn rendered_corners_are_where_they_project() {
    let s = scene();
    let r = Renderer::new(s.camera, s.target);
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    for pose in [
        DESIRED_POSE,
        s.initial_pose.pose(),
        Pose2::new(0.0, 4.9, 95f64.to_radians()),
    ] {
        let found =
            find_corners(&image(&r, &pose), board).unwrap_or_else(|e| panic!("{pose:?}: {e}"));
        let truth: Vec<_> = s
            .target
            .inner_corners()
            .iter()
            .map(|p| s.camera.project_px(&pose.camera_from_world(p)).unwrap())
            .collect();
        let mut worst = 0f64;
        for t in &truth {
            let d = found
                .iter()
                .map(|f| (f - t).norm())
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
        eprintln!("{pose:?}: worst corner error {worst:.3} px");
        assert!(worst < 0.15, "{pose:?}: worst corner {worst} px");
    }
}

/// The per-frame pipeline on rendered images recovers the epipoles and the heading
/// error of the start pose. Measured: heading 0.74 degrees off, `e_au` 5% and `e_du`
/// 2% off: a 5.2 m board 13 m away spans 30 degrees of view, which leaves the
/// homography's rotation and translation weakly separated.
#[test]
fn the_frame_pipeline_recovers_the_start_geometry() {
    let s = scene();
    let (r, mut fp) = renderer_and_processor(&s);
    let start = s.initial_pose.pose();
    let m = fp.process(&image(&r, &start)).unwrap();
    let truth = epipoles::closed_form(&start, s.camera.focal_length_m).unwrap();
    eprintln!(
        "e_au {:?} e_du {:?} heading {}; truth {truth:?} heading {}",
        m.e_au_m,
        m.e_du_m,
        m.heading_error_rad,
        start.heading_error_rad()
    );
    assert!((m.heading_error_rad - start.heading_error_rad()).abs() < 1f64.to_radians());
    assert!((m.e_au_m.unwrap() - truth.e_au_m).abs() < 0.1 * truth.e_au_m.abs());
    assert!((m.e_du_m.unwrap() - truth.e_du_m).abs() < 0.1 * truth.e_du_m.abs());
    assert_eq!(m.desired_centre_behind, truth.desired_centre_behind);
}

/// Frames of a fast rotation (step 1 at the 2 rad/s limit, 30 Hz: 3.8 degrees and
/// about 12 px per frame, more than a square) are measured correctly frame by frame:
/// tracking must not lock onto the neighbouring corners. Before the parity check it
/// did, and the heading jumped by a square's angle (2.9 degrees at 13 m). The bound,
/// 2 degrees, allows for the homography's own error with this small, distant board
/// (up to 1.4 degrees measured, detected afresh or tracked).
#[test]
fn tracking_survives_a_fast_rotation() {
    let s = scene();
    let (r, mut fp) = renderer_and_processor(&s);
    let start = s.initial_pose.pose();
    let mut tracked = 0;
    for k in 0..12 {
        let pose = Pose2::new(
            start.x_m,
            start.y_m,
            start.theta_rad + f64::from(k) * 2.0 / 30.0,
        );
        let m = fp.process(&image(&r, &pose)).unwrap();
        tracked += usize::from(m.tracked);
        let err = (m.heading_error_rad - pose.heading_error_rad())
            .abs()
            .to_degrees();
        eprintln!(
            "frame {k}: heading error {err:.2} deg, tracked {}",
            m.tracked
        );
        assert!(
            err < 2.0,
            "frame {k}: heading off by {err} degrees (tracked: {})",
            m.tracked
        );
    }
    eprintln!("{tracked} of 12 frames tracked");
}

/// At the goal position turned by 8 degrees, the baseline is zero: the per-frame path
/// reports a pure rotation and gives the heading from a rotation-only fit: 0.007
/// degrees off (the homography's decomposition: 0.31 degrees; Remark 1's case).
/// 1 cm from the goal
/// the baseline is still below what the corners can show; 50 cm from it (35 cm closer
/// to the board: a 2.5% change of scale) it is not.
#[test]
fn a_pure_rotation_is_reported_and_still_gives_the_heading() {
    let s = scene();
    let r = Renderer::new(s.camera, s.target);
    for (offset_m, turn_deg, pure) in [(0.0, 8.0, true), (0.01, 2.0, true), (0.5, 2.0, false)] {
        let mut fp = renderer_and_processor(&s).1;
        let pose = Pose2::new(
            offset_m,
            -offset_m,
            DESIRED_POSE.theta_rad + f64::to_radians(turn_deg),
        );
        let m = fp.process(&image(&r, &pose)).unwrap();
        eprintln!(
            "{offset_m} m off, turned {turn_deg} deg: rotation-only {:.3} px against the homography's {:.3} px, pure rotation {}, heading {:.3} deg",
            m.rotation_only_rms_px,
            m.rms_px,
            m.pure_rotation,
            m.heading_error_rad.to_degrees()
        );
        assert_eq!(m.pure_rotation, pure, "{offset_m} m off: {m:?}");
        assert!(
            (m.heading_error_rad - pose.heading_error_rad()).abs() < 0.5f64.to_radians(),
            "{m:?}"
        );
    }
}

/// The saddle-point detector finds the simulated board by itself, without OpenCV's
/// fallback, from the goal out to 22 m (8 m behind it), where the squares shrink from
/// 8.6 to 5.5 px.
#[test]
fn the_saddle_detector_finds_the_rendered_board_out_to_22_m() {
    use vs_features::board::saddle_grid::{find_saddle_grid, SaddleGrid};
    let s = scene();
    let r = Renderer::new(s.camera, s.target);
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    for y_m in [0.0, -2.0, -4.0, -6.0, -8.0] {
        let pose = Pose2::new(0.0, y_m, std::f64::consts::FRAC_PI_2);
        let found = find_saddle_grid(&image(&r, &pose), board, 1).unwrap();
        assert!(
            matches!(found, SaddleGrid::Found(_)),
            "from y = {y_m} m: {found:?}"
        );
    }
}
