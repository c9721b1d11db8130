//! The natural-scene two-view path on real pairs with known geometry, against
//! OpenCV's 5-point `findEssentialMat` + `recoverPose` on the same matches: the
//! Middlebury Motorcycle and Aloe pairs (`data/middlebury-motorcycle`,
//! `data/middlebury-aloe`, rectified), the same pairs with their right view turned
//! about the camera centre by known rotations or zoomed ([`vs_features::two_view::turned_view`]),
//! and the 25 stereo-chessboard pairs, as they are and rolled. Issue 12's bound:
//! rotation within 0.5 degrees, translation direction within 2, and neither error
//! above OpenCV's.
//!
//! The figures for more turns and refinement windows: `cargo run --release -p vs-vision
//! --example score_natural`.

use nalgebra::{Matrix3, Vector3};
use vs_estimators::pose_error::{direction_error_deg, rotation_error_deg};
use vs_features::two_view::opencv_reference::opencv_pose;
use vs_features::two_view::point_pairs::natural_pose_of_pair;
use vs_features::two_view::rolled_view::roll_view;
use vs_features::two_view::turned_view::{camera_rotation, turned_view, zoomed_view};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::calibration::{read_extrinsics, read_intrinsics};

/// The natural path's view of a pair (as `vservo two-view` takes it), and the
/// undistorted matches it used (OpenCV is given the same).
fn natural_pose(
    left: &opencv::core::Mat,
    right: &opencv::core::Mat,
    cal1: &CameraCalibration,
    cal2: &CameraCalibration,
) -> (
    vs_features::two_view::chessboard_pair::TwoView,
    vs_estimators::robust::Correspondences,
) {
    natural_pose_of_pair(left, right, (cal1, cal2)).unwrap()
}

#[test]
fn the_natural_path_is_within_the_bounds_and_no_worse_than_opencv_on_real_pairs() {
    check_rectified_pair(
        "middlebury-motorcycle",
        ("left.png", "right.png"),
        &[
            (0.0, 0.0, 0.0),
            (-4.0, 0.0, 0.0),
            (0.0, 0.0, 10.0),
            (-3.0, 1.5, -8.0),
            (0.0, 0.0, 90.0),
            (2.0, -1.0, -150.0),
        ],
        &[0.6, 1.5],
    );
}

/// The Middlebury 2006 Aloe pair (`data/middlebury-aloe`), as it is, turned by a
/// quarter and zoomed.
#[test]
fn the_natural_path_is_within_the_bounds_and_no_worse_than_opencv_on_a_second_real_pair() {
    check_rectified_pair(
        "middlebury-aloe",
        ("left.jpg", "right.jpg"),
        &[(0.0, 0.0, 0.0), (0.0, 0.0, 90.0)],
        &[0.7],
    );
}

/// A rectified pair under `data/NAME` (truth in its `extrinsics.yml`), with its right
/// view turned by each `(yaw, pitch, roll)` (degrees; `(0, 0, 0)` is the pair as it
/// is) and zoomed by each scale: ours within 0.5 / 2 degrees and at most OpenCV's on
/// the same matches, every time.
fn check_rectified_pair(
    name: &str,
    (left_name, right_name): (&str, &str),
    turns: &[(f64, f64, f64)],
    zooms: &[f64],
) {
    let dir = vs_imaging::repo_data::data_dir().join(name);
    let read = |name: &str| {
        vs_imaging::repo_data::read_image(&dir.join(name), opencv::imgcodecs::IMREAD_COLOR).unwrap()
    };
    let (left, right) = (read(left_name), read(right_name));
    let cal1 = read_intrinsics(&dir.join("intrinsics.yml"), 1).unwrap();
    let cal2 = read_intrinsics(&dir.join("intrinsics.yml"), 2).unwrap();
    let (r_true, t_true) = read_extrinsics(&dir.join("extrinsics.yml")).unwrap();
    for &(yaw, pitch, roll) in turns {
        let r_w = camera_rotation(yaw, pitch, roll);
        let view = turned_view(&right, &cal2.k, &r_w).unwrap();
        let method = assert_within_and_no_worse_than_opencv(
            &format!("{name} turned ({yaw}, {pitch}, {roll}) deg"),
            (&left, &view),
            (&cal1, &cal2),
            (&(r_w * r_true), &(r_w * t_true)),
        );
        assert_eq!(
            method.as_deref(),
            Some("fundamental"),
            "{name} ({yaw}, {pitch}, {roll})"
        );
    }
    // Zoomed, the pose unchanged: the right view is brought to the left's scale first
    // (`vs_features::two_view::upright_view`).
    for &scale in zooms {
        let (view, cal_zoomed) = zoomed_view(&right, &cal2, scale).unwrap();
        assert_within_and_no_worse_than_opencv(
            &format!("{name} zoomed {scale}"),
            (&left, &view),
            (&cal1, &cal_zoomed),
            (&r_true, &t_true),
        );
    }
}

/// The natural path's pose of `(left, right)` within 0.5 / 2 degrees of the truth
/// and at most OpenCV's errors on the same matches. Returns the method.
fn assert_within_and_no_worse_than_opencv(
    label: &str,
    (left, right): (&opencv::core::Mat, &opencv::core::Mat),
    (cal1, cal2): (&CameraCalibration, &CameraCalibration),
    (truth_r, truth_t): (&Matrix3<f64>, &Vector3<f64>),
) -> Option<String> {
    let (ours, (x1, x2)) = natural_pose(left, right, cal1, cal2);
    let r = Matrix3::from_row_slice(&ours.rotation.expect("a rotation").concat());
    let t = Vector3::from(ours.translation_dir.expect("a translation"));
    let (our_rot, our_dir) = (
        rotation_error_deg(&r, truth_r),
        direction_error_deg(&t, truth_t),
    );
    let (cv_r, cv_t, _) = opencv_pose(&x1, &x2, &cal1.k, &cal2.k)
        .unwrap()
        .expect("OpenCV finds a pose");
    let (cv_rot, cv_dir) = (
        rotation_error_deg(&cv_r, truth_r),
        direction_error_deg(&cv_t, truth_t),
    );
    eprintln!(
        "{label}: ours {our_rot:.3} / {our_dir:.3} deg, OpenCV {cv_rot:.3} / {cv_dir:.3} deg, {} matches",
        x1.len()
    );
    assert!(
        our_rot <= 0.5 && our_dir <= 2.0,
        "{label}: {our_rot} {our_dir}"
    );
    assert!(
        our_rot <= cv_rot && our_dir <= cv_dir,
        "{label}: ours {our_rot} / {our_dir}, OpenCV {cv_rot} / {cv_dir}"
    );
    ours.method
}

/// The 25 real stereo-chessboard pairs through the natural path: the board fills the
/// view and its squares repeat, so `F` rests on a few points off the board and on
/// mismatches by one square. The neighbourhood filter drops most such mismatches
/// ([`vs_features::natural::neighbour_support`]), the plane check those the plane explains by
/// their appearance ([`vs_features::natural::plane_repeats`]); the plane then explains the
/// matches as well as `F`, and its homography, refined on the images
/// ([`vs_features::natural::plane_alignment`]), gives the pose ([`vs_estimators::dominant_plane`]).
/// Measured: 24 of 25 by the homography, 22 of them within 0.5 / 2 deg, median
/// 0.22 / 0.86 deg against OpenCV's 6.61 / 39.2 on the same matches
/// (`docs/RESULTS.md`).
#[test]
fn on_real_board_pairs_the_natural_path_takes_the_plane_and_beats_opencv() {
    let s = score_board_pairs(0.0, 0.0);
    assert!(s.by_plane >= 22, "{} of 25 by the homography", s.by_plane);
    assert!(s.within >= 20, "{} of 25 within 0.5 / 2 deg", s.within);
    s.assert_median_within_and_no_worse_than_opencv();
}

/// The same pairs with the views rolled against each other about the optical axis
/// ([`vs_features::two_view::rolled_view`]; the truth is the rolls composed with the pair's
/// extrinsics). The right view is turned upright by ORB's common turn before
/// matching ([`vs_features::two_view::upright_view`]). Without that step, none of the 25 was
/// within the bounds at a roll of 90 or 180 degrees (`docs/RESULTS.md`).
#[test]
fn on_real_board_pairs_rolled_against_each_other_the_natural_path_still_beats_opencv() {
    for (roll_left, roll_right) in [(0.0, 90.0), (30.0, -150.0)] {
        let s = score_board_pairs(roll_left, roll_right);
        assert!(
            s.within >= 19,
            "rolls ({roll_left}, {roll_right}): {} of 25 within 0.5 / 2 deg",
            s.within
        );
        s.assert_median_within_and_no_worse_than_opencv();
    }
}

/// The natural path's errors on the 25 board pairs and OpenCV's on the same matches,
/// degrees.
struct BoardScore {
    ours: Vec<(f64, f64)>,
    opencv: Vec<(f64, f64)>,
    by_plane: usize,
    within: usize,
}

impl BoardScore {
    fn medians(v: &[(f64, f64)]) -> (f64, f64) {
        let median = |pick: fn(&(f64, f64)) -> f64| {
            let mut s: Vec<f64> = v.iter().map(pick).collect();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        };
        (median(|e| e.0), median(|e| e.1))
    }

    fn assert_median_within_and_no_worse_than_opencv(&self) {
        let (our_rot, our_dir) = Self::medians(&self.ours);
        let (cv_rot, cv_dir) = Self::medians(&self.opencv);
        assert!(our_rot <= 0.35 && our_dir <= 1.25, "{our_rot} {our_dir}");
        assert!(
            our_rot <= cv_rot && our_dir <= cv_dir,
            "ours {our_rot} / {our_dir}, OpenCV {cv_rot} / {cv_dir}"
        );
    }
}

/// Scores the 25 pairs, the left view rolled by `roll_left_deg` and the right by
/// `roll_right_deg` (0 and 0: the pairs as they are).
fn score_board_pairs(roll_left_deg: f64, roll_right_deg: f64) -> BoardScore {
    let dir = vs_imaging::repo_data::data_dir().join("stereo-chessboard");
    let cal1 = read_intrinsics(&dir.join("intrinsics.yml"), 1).unwrap();
    let cal2 = read_intrinsics(&dir.join("intrinsics.yml"), 2).unwrap();
    let (r_true, t_true) = read_extrinsics(&dir.join("extrinsics.yml")).unwrap();
    let read = |name: String| {
        vs_imaging::repo_data::read_image(&dir.join(name), opencv::imgcodecs::IMREAD_COLOR).unwrap()
    };
    let mut s = BoardScore {
        ours: vec![],
        opencv: vec![],
        by_plane: 0,
        within: 0,
    };
    for i in 1..=25 {
        let (left, right) = (
            roll_view(
                &read(format!("left{i:02}.jpg")),
                &cal1,
                roll_left_deg.to_radians(),
            )
            .unwrap(),
            roll_view(
                &read(format!("right{i:02}.jpg")),
                &cal2,
                roll_right_deg.to_radians(),
            )
            .unwrap(),
        );
        let (r_true, t_true) = (
            right.roll * r_true * left.roll.transpose(),
            right.roll * t_true,
        );
        let (c1, c2) = (&left.calibration, &right.calibration);
        let (view, (x1, x2)) = natural_pose(&left.image, &right.image, c1, c2);
        s.by_plane += usize::from(view.method.as_deref() == Some("homography"));
        let r = Matrix3::from_row_slice(&view.rotation.expect("a rotation").concat());
        let t = Vector3::from(view.translation_dir.expect("a translation"));
        let err = (
            rotation_error_deg(&r, &r_true),
            direction_error_deg(&t, &t_true),
        );
        s.within += usize::from(err.0 <= 0.5 && err.1 <= 2.0);
        s.ours.push(err);
        let (cv_r, cv_t, _) = opencv_pose(&x1, &x2, &c1.k, &c2.k)
            .unwrap()
            .expect("OpenCV finds a pose");
        s.opencv.push((
            rotation_error_deg(&cv_r, &r_true),
            direction_error_deg(&cv_t, &t_true),
        ));
    }
    let ((our_rot, our_dir), (cv_rot, cv_dir)) =
        (BoardScore::medians(&s.ours), BoardScore::medians(&s.opencv));
    eprintln!(
        "25 board pairs rolled ({roll_left_deg}, {roll_right_deg}) deg: {} by the homography, {} within 0.5 / 2 deg; median ours {our_rot:.3} / {our_dir:.3} deg, OpenCV {cv_rot:.3} / {cv_dir:.3} deg",
        s.by_plane, s.within
    );
    s
}
