//! ORB matching on a synthetic textured scene warped by a known homography.

use nalgebra::{Matrix3, Point2};
use opencv::core::{Mat, Point, Rect, Scalar, Size, CV_8UC1};
use opencv::imgproc;
use rand::{Rng, SeedableRng};
use vs_estimators::homography::HomographySolver;
use vs_estimators::normalize::apply;
use vs_estimators::robust::{estimate, Method};
use vs_features::natural::orb_matcher::OrbMatcher;

/// A seeded clutter of rectangles and circles of random gray levels.
fn texture(seed: u64) -> Mat {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut img = Mat::new_rows_cols_with_default(480, 640, CV_8UC1, Scalar::all(128.0)).unwrap();
    for _ in 0..400 {
        let (x, y) = (rng.random_range(0..640), rng.random_range(0..480));
        let gray = Scalar::all(f64::from(rng.random_range(0u8..=255)));
        if rng.random::<bool>() {
            imgproc::rectangle(
                &mut img,
                Rect::new(x, y, rng.random_range(5..40), rng.random_range(5..40)),
                gray,
                -1,
                imgproc::LINE_8,
                0,
            )
            .unwrap();
        } else {
            imgproc::circle(
                &mut img,
                Point::new(x, y),
                rng.random_range(3..20),
                gray,
                -1,
                imgproc::LINE_8,
                0,
            )
            .unwrap();
        }
    }
    img
}

#[test]
fn orb_matches_recover_a_known_homography() {
    let desired = texture(3);
    let h_true = Matrix3::new(0.95, 0.05, 20.0, -0.04, 0.97, 12.0, 2e-5, -1e-5, 1.0);
    let h_cv = Mat::from_slice_2d(&[
        [h_true[(0, 0)], h_true[(0, 1)], h_true[(0, 2)]],
        [h_true[(1, 0)], h_true[(1, 1)], h_true[(1, 2)]],
        [h_true[(2, 0)], h_true[(2, 1)], h_true[(2, 2)]],
    ])
    .unwrap();
    let mut current = Mat::default();
    imgproc::warp_perspective(
        &desired,
        &mut current,
        &h_cv,
        Size::new(640, 480),
        imgproc::INTER_LINEAR,
        opencv::core::BORDER_CONSTANT,
        Scalar::all(128.0),
    )
    .unwrap();
    let mut m = OrbMatcher::new(&desired, 1000).unwrap();
    assert!(
        m.desired_features() > 300,
        "{} features",
        m.desired_features()
    );
    let (d, c) = m.matches(&current).unwrap();
    assert!(d.len() > 100, "{} matches", d.len());
    let fit = estimate(
        &HomographySolver { x1: &d, x2: &c },
        Method::Ransac {
            threshold_px: 2.0,
            confidence: 0.999,
            max_iterations: 2000,
        },
        1,
    )
    .unwrap();
    assert!(
        fit.inlier_count * 10 >= d.len() * 7,
        "{} of {} matches are inliers",
        fit.inlier_count,
        d.len()
    );
    for p in [
        Point2::new(0.0, 0.0),
        Point2::new(639.0, 0.0),
        Point2::new(639.0, 479.0),
        Point2::new(0.0, 479.0),
    ] {
        let err = (apply(&fit.model.h, &p) - apply(&h_true, &p)).norm();
        assert!(
            err < 1.5,
            "image corner {p:?} maps {err} px away from the truth"
        );
    }
}

#[test]
fn a_featureless_frame_gives_no_matches() {
    let mut m = OrbMatcher::new(&texture(1), 500).unwrap();
    let flat = Mat::new_rows_cols_with_default(480, 640, CV_8UC1, Scalar::all(90.0)).unwrap();
    let (d, c) = m.matches(&flat).unwrap();
    assert!(d.is_empty() && c.is_empty());
}
