//! The chessboard two-view pipeline on real pairs from a calibrated stereo rig
//! (`data/stereo-chessboard`), scored against the rig's calibration.

use nalgebra::{Matrix3, Vector3};
use opencv::prelude::*;
use std::path::PathBuf;
use vs_estimators::pose_error::{direction_error_deg, rotation_error_deg};
use vs_features::board::chessboard::BoardSize;
use vs_features::two_view::chessboard_pair::chessboard_pair;
use vs_imaging::calibration::{read_extrinsics, read_intrinsics};

fn data_dir() -> PathBuf {
    vs_imaging::repo_data::stereo_chessboard_dir()
}

/// Pairs 07 and 24 defeat OpenCV's fast-check flags; 10 needs the detection cascade.
#[test]
fn hard_and_easy_pairs_match_the_calibrated_rig() {
    let dir = data_dir();
    assert!(
        dir.join("intrinsics.yml").exists(),
        "data set missing at {}",
        dir.display()
    );
    let (l_cal, r_cal) = (
        read_intrinsics(&dir.join("intrinsics.yml"), 1).unwrap(),
        read_intrinsics(&dir.join("intrinsics.yml"), 2).unwrap(),
    );
    let (r_true, t_true) = read_extrinsics(&dir.join("extrinsics.yml")).unwrap();
    for pair in [1, 2, 7, 10, 17, 24] {
        let read = |side: &str| {
            vs_imaging::repo_data::read_image(
                &dir.join(format!("{side}{pair:02}.jpg")),
                opencv::imgcodecs::IMREAD_COLOR,
            )
            .unwrap_or_else(|e| panic!("{e}"))
        };
        let r = chessboard_pair(
            &read("left"),
            &read("right"),
            &l_cal,
            &r_cal,
            BoardSize {
                columns: 9,
                rows: 6,
            },
        );
        assert!(r.detected, "pair {pair}: {:?}", r.reason);
        assert_eq!(r.method.as_deref(), Some("homography"));
        let rot = Matrix3::from_row_slice(&r.rotation.unwrap().concat());
        let rot_err = rotation_error_deg(&rot, &r_true);
        let t_err = direction_error_deg(&Vector3::from(r.translation_dir.unwrap()), &t_true);
        // The reference OpenCV pipeline's worst pair: 0.64 and 4.3 degrees.
        assert!(rot_err < 0.64, "pair {pair}: rotation error {rot_err} deg");
        assert!(t_err < 4.3, "pair {pair}: translation error {t_err} deg");
        // Each epipole's ray agrees with the calibrated one (up to the projective sign)
        // as well as the translation does.
        let ray = |k: &Matrix3<f64>, e: [f64; 2]| {
            (k.try_inverse().unwrap() * Vector3::new(e[0], e[1], 1.0)).normalize()
        };
        let true_left = (-(r_true.transpose() * t_true)).normalize();
        let true_right = t_true.normalize();
        for (got, truth) in [
            (ray(&l_cal.k, r.epipole_left_px.unwrap()), true_left),
            (ray(&r_cal.k, r.epipole_right_px.unwrap()), true_right),
        ] {
            let angle = got.dot(&truth).abs().clamp(0.0, 1.0).acos().to_degrees();
            assert!(angle < 4.3, "pair {pair}: epipole ray off by {angle} deg");
        }
    }
}

#[test]
fn a_missing_calibration_key_is_named() {
    let dir = data_dir();
    let err = read_intrinsics(&dir.join("extrinsics.yml"), 1)
        .unwrap_err()
        .to_string();
    assert!(err.contains("`M1`") && err.contains("missing"), "{err}");
}

#[test]
fn an_image_without_a_board_is_reported_not_panicked() {
    let dir = data_dir();
    let cal = read_intrinsics(&dir.join("intrinsics.yml"), 1).unwrap();
    let black = opencv::core::Mat::zeros(480, 640, opencv::core::CV_8UC3)
        .unwrap()
        .to_mat()
        .unwrap();
    let r = chessboard_pair(
        &black,
        &black,
        &cal,
        &cal,
        BoardSize {
            columns: 9,
            rows: 6,
        },
    );
    assert!(!r.detected);
    assert!(r.reason.unwrap().contains("not found"));
    let empty = opencv::core::Mat::default();
    assert!(
        !chessboard_pair(
            &empty,
            &black,
            &cal,
            &cal,
            BoardSize {
                columns: 9,
                rows: 6
            }
        )
        .detected
    );
}
