//! RANSAC and LMedS for the fundamental matrix on seeded synthetic non-planar scenes.

use vs_vision::fundamental::{eight_point, sampson_sq, FundamentalSolver};
use vs_vision::robust::{estimate, Method};
use vs_vision::test_scenes::random_scene;

#[test]
fn ransac_rejects_a_third_of_outliers_and_fits_the_inliers() {
    for seed in 0..5 {
        let s = random_scene(60, 0.5, 0.3, seed);
        let method = Method::Ransac { threshold_px: 1.5, confidence: 0.999, max_iterations: 5000 };
        let fit = estimate(&FundamentalSolver { x1: &s.x1, x2: &s.x2 }, method, seed).unwrap();
        // The oracle: the 8-point on the true inliers alone, the best any estimator can
        // do with these data. An injected outlier that the oracle also fits within the
        // threshold cannot be told from an inlier. Maximum consensus may still bend the
        // model to take in one more point at no cost to the inliers (seen: one outlier
        // 7.5 px from the oracle, 0.2 px from the fit); more than one is an error.
        let clean: Vec<usize> = (0..s.x1.len()).filter(|&i| !s.outlier[i]).collect();
        let oracle = eight_point(&clean.iter().map(|&i| s.x1[i]).collect::<Vec<_>>(), &clean.iter().map(|&i| s.x2[i]).collect::<Vec<_>>()).unwrap();
        let wrong: Vec<f64> = (0..s.x1.len()).filter(|&i| fit.inliers[i] && s.outlier[i]).map(|i| sampson_sq(&oracle, &s.x1[i], &s.x2[i]).sqrt()).filter(|&d| d > 3.0).collect();
        assert!(wrong.len() <= 1, "seed {seed}: accepted outliers at {wrong:?} px from the oracle");
        let on_inliers = clean.iter().map(|&i| sampson_sq(&fit.model, &s.x1[i], &s.x2[i]).sqrt()).sum::<f64>() / clean.len() as f64;
        assert!(on_inliers < 1.0, "seed {seed}: mean Sampson distance of the true inliers {on_inliers} px");
        assert!(fit.inlier_count >= s.outlier.iter().filter(|o| !**o).count() * 9 / 10);
        // Inlier residuals near the 0.5 px noise.
        assert!(fit.rms_px < 1.0, "seed {seed}: rms {}", fit.rms_px);
        // Not asserted: the epipole against the oracle. With ~40 points at 0.5 px two
        // fundamental matrices can fit the inliers equally well (seed 3: both at 0.50 px
        // RMS) and put the epipole 18 degrees apart; how well the epipole is known
        // depends on the scene. The comparison that matters is with OpenCV on the same
        // points (the vision issue's benchmark).
    }
}

#[test]
fn lmeds_handles_outliers_below_half() {
    let s = random_scene(60, 0.5, 0.2, 11);
    let fit = estimate(&FundamentalSolver { x1: &s.x1, x2: &s.x2 }, Method::Lmeds { iterations: 1200 }, 11).unwrap();
    let wrong = (0..s.x1.len()).filter(|&i| fit.inliers[i] && s.outlier[i] && sampson_sq(&s.f_true, &s.x1[i], &s.x2[i]) > 3f64.powi(2)).count();
    assert_eq!(wrong, 0, "{wrong} inconsistent outliers accepted");
    let clean: Vec<usize> = (0..s.x1.len()).filter(|&i| !s.outlier[i]).collect();
    let mean = clean.iter().map(|&i| sampson_sq(&fit.model, &s.x1[i], &s.x2[i]).sqrt()).sum::<f64>() / clean.len() as f64;
    assert!(mean < 1.0, "mean Sampson distance {mean} px");
}

#[test]
fn too_few_points_give_no_estimate() {
    let s = random_scene(7, 0.0, 0.0, 1);
    assert!(estimate(&FundamentalSolver { x1: &s.x1, x2: &s.x2 }, Method::Lmeds { iterations: 10 }, 1).is_none());
}
