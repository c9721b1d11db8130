//! The per-frame API on real images.

use opencv::core::{Mat, Scalar, CV_8UC3};
use opencv::prelude::*;
use std::path::PathBuf;
use vs_estimators::no_measurement::NoMeasurement;
use vs_features::board::chessboard::{find_corners, BoardSize};
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_imaging::calibration::read_intrinsics;
use vs_imaging::distortion::undistort;

const BOARD: BoardSize = BoardSize {
    columns: 9,
    rows: 6,
};

fn data() -> PathBuf {
    vs_imaging::repo_data::stereo_chessboard_dir()
}

fn left(i: u32) -> Mat {
    vs_imaging::repo_data::read_image(
        &data().join(format!("left{i:02}.jpg")),
        opencv::imgcodecs::IMREAD_COLOR,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn processor(cfg: FrameConfig) -> FrameProcessor {
    let cal = read_intrinsics(&data().join("intrinsics.yml"), 1).unwrap();
    FrameProcessor::new(cal, BOARD, &left(1), cfg).unwrap()
}

#[test]
fn downscaled_detection_refines_to_full_resolution() {
    let cal = read_intrinsics(&data().join("intrinsics.yml"), 1).unwrap();
    let no_tracking = FrameConfig {
        tracking_rms_px: 0.0,
        ..FrameConfig::default()
    };
    let mut worst: f64 = 0.0;
    for i in 1..=25 {
        let img = left(i);
        let mut p = processor(no_tracking);
        let m = p
            .process(&img)
            .unwrap_or_else(|e| panic!("left{i:02}: {e}"));
        let full = undistort(&find_corners(&img, BOARD).unwrap(), &cal).unwrap();
        // The processor orders the corners like the desired image, which may be the
        // reverse of the image-based order `find_corners` returns.
        let largest = |full: &[nalgebra::Point2<f64>]| {
            m.corners_px
                .iter()
                .zip(full)
                .map(|(a, b)| (a[0] - b.x).hypot(a[1] - b.y))
                .fold(0.0, f64::max)
        };
        let reversed: Vec<_> = full.iter().rev().copied().collect();
        worst = worst.max(largest(&full).min(largest(&reversed)));
    }
    assert!(
        worst < 0.1,
        "largest corner difference to a full-resolution detection: {worst} px"
    );
}

#[test]
fn a_repeated_frame_is_tracked_and_gives_the_same_measurement() {
    let mut p = processor(FrameConfig::default());
    let a = p.process(&left(7)).unwrap();
    let b = p.process(&left(7)).unwrap();
    assert!(!a.tracked && b.tracked);
    assert!(a.inliers >= 50, "{} inliers", a.inliers);
    // Re-refining already refined corners moves them by hundredths of a pixel.
    assert!(
        (a.heading_error_rad - b.heading_error_rad).abs() < 1e-4,
        "{} vs {}",
        a.heading_error_rad,
        b.heading_error_rad
    );
    // The desired frame against itself: no rotation, no baseline.
    let mut q = processor(FrameConfig::default());
    let same = q.process(&left(1)).unwrap();
    assert!(
        same.heading_error_rad.abs() < 1e-3 && same.rms_px < 0.1,
        "{same:?}"
    );
}

#[test]
fn frames_without_the_board_or_with_bad_buffers_give_typed_reasons() {
    let mut p = processor(FrameConfig::default());
    let black = Mat::new_rows_cols_with_default(480, 640, CV_8UC3, Scalar::all(0.0)).unwrap();
    assert_eq!(p.process(&black), Err(NoMeasurement::NoTarget));
    assert!(matches!(
        p.process(&Mat::default()),
        Err(NoMeasurement::BadFrame(_))
    ));
    let truncated = vec![0u8; 640 * 480 * 3 - 1];
    assert!(
        matches!(p.process_buffer(&truncated, 640, 480, 3), Err(NoMeasurement::BadFrame(m)) if m.contains("bytes"))
    );
    assert!(matches!(
        p.process_buffer(&[0u8; 16], 4, 4, 1),
        Err(NoMeasurement::BadFrame(_))
    ));
    assert!(matches!(
        p.process_buffer(&[0u8; 64], 4, 4, 4),
        Err(NoMeasurement::BadFrame(_))
    ));
    // A real frame as an RGB buffer works.
    let img = left(3);
    let mut rgb = Mat::default();
    opencv::imgproc::cvt_color(&img, &mut rgb, opencv::imgproc::COLOR_BGR2RGB, 0).unwrap();
    let bytes = rgb.data_bytes().unwrap().to_vec();
    let m = p
        .process_buffer(&bytes, img.cols() as usize, img.rows() as usize, 3)
        .unwrap();
    assert!(m.inliers >= 50, "{} inliers", m.inliers);
}

/// Corners detected afresh are put in the desired image's order by the checker parity,
/// not by the image alone. left02-left05 against left01: the image-based order ran
/// from the board's other end, and the heading error came out 152-168 degrees; in the
/// parity's order it is 1.8-46.5 degrees.
#[test]
fn a_board_seen_from_its_other_end_is_ordered_like_the_desired_image() {
    for i in 2..=5 {
        let mut fp = processor(FrameConfig {
            tracking_rms_px: 0.0,
            ..FrameConfig::default()
        });
        let m = fp.process(&left(i)).unwrap();
        eprintln!(
            "left{i:02}: heading error {:.2} deg, residual {:.3} px",
            m.heading_error_rad.to_degrees(),
            m.rms_px
        );
        assert!(
            m.heading_error_rad.abs() < 50f64.to_radians(),
            "left{i:02}: {m:?}"
        );
        assert!(m.rms_px < 0.5, "left{i:02}: {m:?}");
    }
}
