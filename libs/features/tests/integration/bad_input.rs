//! Bad input yields a typed reason or `None`, never a panic.

use nalgebra::Point2;
use opencv::core::{Mat, Scalar, CV_8UC1, CV_8UC3};
use opencv::prelude::*;
use proptest::prelude::*;
use vs_estimators::epipolar_measurement::{EpipolarConfig, EpipolarMeasurer};
use vs_estimators::fundamental::{eight_point, FundamentalSolver};
use vs_estimators::homography::{dlt, HomographySolver};
use vs_estimators::planar_motion::{planar_fundamental, PlanarMotionSolver};
use vs_estimators::robust::{estimate, Method};
use vs_features::board::chessboard::{find_corners, BoardError, BoardSize};

const BOARD: BoardSize = BoardSize {
    columns: 9,
    rows: 6,
};

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![8 => -1e3..1e3f64, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY), 1 => Just(0.0)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Arbitrary points, NaN and infinity included: every estimator returns, finite
    /// or `None`.
    #[test]
    fn estimators_never_panic_and_never_return_nan(pts in prop::collection::vec((coord(), coord(), coord(), coord()), 0..40)) {
        let x1: Vec<_> = pts.iter().map(|p| Point2::new(p.0, p.1)).collect();
        let x2: Vec<_> = pts.iter().map(|p| Point2::new(p.2, p.3)).collect();
        let finite = |m: &nalgebra::Matrix3<f64>| m.iter().all(|v| v.is_finite());
        if let Some(f) = eight_point(&x1, &x2) { prop_assert!(finite(&f)); }
        if let Some(h) = dlt(&x1, &x2) { prop_assert!(finite(&h)); }
        if let Some(f) = planar_fundamental(&x1, &x2) { prop_assert!(finite(&f)); }
        let ransac = Method::Ransac { threshold_px: 1.0, confidence: 0.99, max_iterations: 50 };
        let _ = estimate(&FundamentalSolver { x1: &x1, x2: &x2 }, ransac, 1);
        let _ = estimate(&HomographySolver { x1: &x1, x2: &x2 }, Method::Lmeds { iterations: 20 }, 1);
        let _ = estimate(&PlanarMotionSolver { x1: &x1, x2: &x2 }, ransac, 1);
    }

    /// The per-frame measurement from matched points: a typed reason, or finite numbers.
    #[test]
    fn the_epipolar_measurement_gives_a_reason_or_finite_numbers(pts in prop::collection::vec((coord(), coord(), coord(), coord()), 0..40)) {
        let x1: Vec<_> = pts.iter().map(|p| Point2::new(p.0, p.1)).collect();
        let x2: Vec<_> = pts.iter().map(|p| Point2::new(p.2, p.3)).collect();
        let k = nalgebra::Matrix3::new(185.0, 0.0, 320.0, 0.0, 185.0, 240.0, 0.0, 0.0, 1.0);
        let mut m = EpipolarMeasurer::new(k, EpipolarConfig::default());
        if let Ok(out) = m.measure(&x1, &x2) {
            prop_assert!(out.heading_error_rad.is_finite() && out.rms_px.is_finite());
            prop_assert!(out.rotation.iter().all(|v| v.is_finite()));
            prop_assert!(out.e_au_m.is_none_or(f64::is_finite) && out.e_du_m.is_none_or(f64::is_finite));
        }
    }

    /// Collinear points define no homography or fundamental matrix worth using: the
    /// estimators return `None` or a finite matrix, never a panic.
    #[test]
    fn collinear_points_do_not_break_the_estimators(a in -2.0..2.0f64, b in -100.0..100.0f64, n in 8usize..30) {
        let x1: Vec<_> = (0..n).map(|i| Point2::new(i as f64 * 10.0, a * i as f64 * 10.0 + b)).collect();
        let x2: Vec<_> = x1.iter().map(|p| Point2::new(p.x + 5.0, p.y - 3.0)).collect();
        for m in [eight_point(&x1, &x2), dlt(&x1, &x2)].into_iter().flatten() {
            prop_assert!(m.iter().all(|v| v.is_finite()));
        }
    }
}

fn filled(rows: i32, cols: i32, typ: i32, value: f64) -> Mat {
    Mat::new_rows_cols_with_default(rows, cols, typ, Scalar::all(value)).unwrap()
}

#[test]
fn frames_without_a_board_give_a_typed_reason() {
    let mut noise = filled(480, 640, CV_8UC1, 0.0);
    opencv::core::randu(&mut noise, &Scalar::all(0.0), &Scalar::all(255.0)).unwrap();
    for (name, frame) in [
        ("black", filled(480, 640, CV_8UC3, 0.0)),
        ("white", filled(480, 640, CV_8UC3, 255.0)),
        ("noise", noise),
    ] {
        assert_eq!(
            find_corners(&frame, BOARD),
            Err(BoardError::NotFound),
            "{name}"
        );
    }
    assert_eq!(
        find_corners(&filled(4, 4, CV_8UC1, 128.0), BOARD),
        Err(BoardError::BadImage("smaller than 32x32 pixels"))
    );
    assert_eq!(
        find_corners(&Mat::default(), BOARD),
        Err(BoardError::BadImage("empty"))
    );
    let four_channels = filled(48, 64, opencv::core::CV_8UC4, 0.0);
    assert_eq!(
        find_corners(&four_channels, BOARD),
        Err(BoardError::BadImage("expected 1 or 3 channels"))
    );
}

#[test]
fn a_board_half_out_of_view_is_not_found_rather_than_misordered() {
    let path = vs_imaging::repo_data::stereo_chessboard_dir().join("left01.jpg");
    let img = vs_imaging::repo_data::read_image(&path, opencv::imgcodecs::IMREAD_COLOR)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        find_corners(&img, BOARD).is_ok(),
        "the whole board is found in {}",
        path.display()
    );
    let corners = find_corners(&img, BOARD).unwrap();
    // Keep the left half of the image, cutting through the board.
    let mid = ((corners.iter().map(|p| p.x).fold(f64::INFINITY, f64::min)
        + corners.iter().map(|p| p.x).fold(0.0, f64::max))
        / 2.0) as i32;
    let half = Mat::roi(&img, opencv::core::Rect::new(0, 0, mid, img.rows()))
        .unwrap()
        .try_clone()
        .unwrap();
    assert_eq!(find_corners(&half, BOARD), Err(BoardError::NotFound));
}
