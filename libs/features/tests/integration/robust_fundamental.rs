//! RANSAC and LMedS for the fundamental matrix on seeded synthetic non-planar scenes.

use vs_estimators::fundamental::{eight_point, sampson_sq, FundamentalSolver};
use vs_estimators::robust::{estimate, Method};
use vs_estimators::test_scenes::random_scene;

/// OpenCV's `findFundamentalMat` (FM_RANSAC) on the same points: its F and inlier mask.
fn opencv_ransac(
    x1: &[nalgebra::Point2<f64>],
    x2: &[nalgebra::Point2<f64>],
    threshold_px: f64,
) -> (nalgebra::Matrix3<f64>, Vec<bool>) {
    use opencv::core::{Mat, Point2f, Vector};
    use opencv::prelude::*;
    let cv = |p: &[nalgebra::Point2<f64>]| {
        p.iter()
            .map(|q| Point2f::new(q.x as f32, q.y as f32))
            .collect::<Vector<Point2f>>()
    };
    let mut mask = Mat::default();
    let f = opencv::calib3d::find_fundamental_mat(
        &cv(x1),
        &cv(x2),
        opencv::calib3d::FM_RANSAC,
        threshold_px,
        0.999,
        5000,
        &mut mask,
    )
    .unwrap();
    let data = f.data_typed::<f64>().unwrap();
    let inliers = mask
        .data_typed::<u8>()
        .unwrap()
        .iter()
        .map(|&m| m != 0)
        .collect();
    (nalgebra::Matrix3::from_row_slice(&data[..9]), inliers)
}

/// Over 20 seeded scenes with 30% outliers and 0.5 px noise: our RANSAC fits the true
/// inliers at least as well as OpenCV's on average, and accepts about as few outliers
/// inconsistent with the scene. Per scene either may win: F is weakly determined by
/// ~40 points in some scenes (measured: ours worse on seeds 3 and 5, better on 17 of
/// 20), so the claim is the aggregate.
#[test]
fn ransac_does_at_least_as_well_as_opencv_with_a_third_of_outliers() {
    let (mut ours_bad, mut cv_bad, mut ours_sampson, mut cv_sampson) = (0, 0, 0.0, 0.0);
    let seeds = 20;
    for seed in 0..seeds {
        let s = random_scene(60, 0.5, 0.3, seed);
        let method = Method::Ransac {
            threshold_px: 1.5,
            confidence: 0.999,
            max_iterations: 5000,
        };
        let fit = estimate(
            &FundamentalSolver {
                x1: &s.x1,
                x2: &s.x2,
            },
            method,
            seed,
        )
        .unwrap();
        let (f_cv, inl_cv) = opencv_ransac(&s.x1, &s.x2, 1.5);
        let clean: Vec<usize> = (0..s.x1.len()).filter(|&i| !s.outlier[i]).collect();
        // The oracle: the 8-point on the true inliers alone. An injected outlier more
        // than twice the threshold from it is inconsistent with the scene.
        let oracle = eight_point(
            &clean.iter().map(|&i| s.x1[i]).collect::<Vec<_>>(),
            &clean.iter().map(|&i| s.x2[i]).collect::<Vec<_>>(),
        )
        .unwrap();
        let bad = |inl: &[bool]| {
            (0..s.x1.len())
                .filter(|&i| {
                    inl[i] && s.outlier[i] && sampson_sq(&oracle, &s.x1[i], &s.x2[i]) > 9.0
                })
                .count()
        };
        ours_bad += bad(&fit.inliers);
        cv_bad += bad(&inl_cv);
        let mean_on_clean = |f: &nalgebra::Matrix3<f64>| {
            clean
                .iter()
                .map(|&i| sampson_sq(f, &s.x1[i], &s.x2[i]).sqrt())
                .sum::<f64>()
                / clean.len() as f64
        };
        ours_sampson += mean_on_clean(&fit.model) / f64::from(seeds as u32);
        cv_sampson += mean_on_clean(&f_cv) / f64::from(seeds as u32);
        let recall = clean.iter().filter(|&&i| fit.inliers[i]).count();
        assert!(
            recall * 10 >= clean.len() * 8,
            "seed {seed}: {recall} of {} true inliers kept",
            clean.len()
        );
    }
    eprintln!("RANSAC, 30% outliers: mean Sampson of the true inliers ours {ours_sampson:.3} px, OpenCV {cv_sampson:.3} px; inconsistent outliers accepted ours {ours_bad}, OpenCV {cv_bad}");
    assert!(ours_sampson <= cv_sampson, "mean Sampson distance of the true inliers: ours {ours_sampson:.3} px, OpenCV {cv_sampson:.3} px");
    assert!(
        ours_bad <= cv_bad + 2,
        "inconsistent outliers accepted: ours {ours_bad}, OpenCV {cv_bad}"
    );
}

#[test]
fn lmeds_handles_outliers_below_half() {
    let s = random_scene(60, 0.5, 0.2, 11);
    let fit = estimate(
        &FundamentalSolver {
            x1: &s.x1,
            x2: &s.x2,
        },
        Method::Lmeds { iterations: 1200 },
        11,
    )
    .unwrap();
    let wrong = (0..s.x1.len())
        .filter(|&i| {
            fit.inliers[i]
                && s.outlier[i]
                && sampson_sq(&s.f_true, &s.x1[i], &s.x2[i]) > 3f64.powi(2)
        })
        .count();
    assert_eq!(wrong, 0, "{wrong} inconsistent outliers accepted");
    let clean: Vec<usize> = (0..s.x1.len()).filter(|&i| !s.outlier[i]).collect();
    let mean = clean
        .iter()
        .map(|&i| sampson_sq(&fit.model, &s.x1[i], &s.x2[i]).sqrt())
        .sum::<f64>()
        / clean.len() as f64;
    assert!(mean < 1.0, "mean Sampson distance {mean} px");
}

#[test]
fn too_few_points_give_no_estimate() {
    let s = random_scene(7, 0.0, 0.0, 1);
    assert!(estimate(
        &FundamentalSolver {
            x1: &s.x1,
            x2: &s.x2
        },
        Method::Lmeds { iterations: 10 },
        1
    )
    .is_none());
}

/// OpenCV's `findFundamentalMat` with any method on the same points, and its mask.
fn opencv_fit(
    x1: &[nalgebra::Point2<f64>],
    x2: &[nalgebra::Point2<f64>],
    method: i32,
    threshold_px: f64,
) -> Option<(nalgebra::Matrix3<f64>, Vec<bool>)> {
    use opencv::core::{Mat, Point2f, Vector};
    use opencv::prelude::*;
    let cv = |p: &[nalgebra::Point2<f64>]| {
        p.iter()
            .map(|q| Point2f::new(q.x as f32, q.y as f32))
            .collect::<Vector<Point2f>>()
    };
    let mut mask = Mat::default();
    let f = opencv::calib3d::find_fundamental_mat(
        &cv(x1),
        &cv(x2),
        method,
        threshold_px,
        0.99,
        1000,
        &mut mask,
    )
    .ok()?;
    let data = f.data_typed::<f64>().ok()?;
    let inliers = if mask.empty() {
        vec![true; x1.len()]
    } else {
        mask.data_typed::<u8>()
            .ok()?
            .iter()
            .map(|&m| m != 0)
            .collect()
    };
    (data.len() >= 9).then(|| (nalgebra::Matrix3::from_row_slice(&data[..9]), inliers))
}

/// Mean Sampson distance of the true inliers, px.
fn mean_sampson(f: &nalgebra::Matrix3<f64>, s: &vs_estimators::test_scenes::StereoScene) -> f64 {
    let clean: Vec<usize> = (0..s.x1.len()).filter(|&i| !s.outlier[i]).collect();
    clean
        .iter()
        .map(|&i| sampson_sq(f, &s.x1[i], &s.x2[i]).sqrt())
        .sum::<f64>()
        / clean.len() as f64
}

/// The 8-point on outlier-free points with 0 to 2 px of noise fits at least as well as
/// OpenCV's `FM_8POINT` (mean over 10 scenes per noise level, 5% slack).
#[test]
fn eight_point_fits_as_well_as_opencv_from_0_to_2_px() {
    for noise in [0.0, 0.5, 1.0, 2.0] {
        let (mut ours, mut cv) = (0.0, 0.0);
        for seed in 0..10 {
            let s = random_scene(50, noise, 0.0, 100 + seed);
            ours += mean_sampson(&eight_point(&s.x1, &s.x2).unwrap(), &s) / 10.0;
            cv += mean_sampson(
                &opencv_fit(&s.x1, &s.x2, opencv::calib3d::FM_8POINT, 1.0)
                    .unwrap()
                    .0,
                &s,
            ) / 10.0;
        }
        eprintln!("8-point, noise {noise} px: mean Sampson of the inliers ours {ours:.4} px, OpenCV {cv:.4} px");
        assert!(
            ours <= 1.05 * cv + 1e-6,
            "noise {noise} px: ours {ours:.4} px, OpenCV {cv:.4} px"
        );
    }
}

/// LMedS with up to 40% outliers fits the true inliers at least as well as OpenCV's
/// `FM_LMEDS` (mean over 10 scenes per outlier rate, 5% slack).
#[test]
fn lmeds_fits_as_well_as_opencv_up_to_40_percent_outliers() {
    for outliers in [0.0, 0.2, 0.4] {
        let (mut ours, mut cv) = (0.0, 0.0);
        for seed in 0..10 {
            let s = random_scene(60, 0.5, outliers, 200 + seed);
            let fit = estimate(
                &FundamentalSolver {
                    x1: &s.x1,
                    x2: &s.x2,
                },
                Method::Lmeds { iterations: 1000 },
                seed,
            )
            .unwrap();
            ours += mean_sampson(&fit.model, &s) / 10.0;
            cv += mean_sampson(
                &opencv_fit(&s.x1, &s.x2, opencv::calib3d::FM_LMEDS, 1.0)
                    .unwrap()
                    .0,
                &s,
            ) / 10.0;
        }
        eprintln!("LMedS, outliers {outliers}: mean Sampson of the true inliers ours {ours:.4} px, OpenCV {cv:.4} px");
        assert!(
            ours <= 1.05 * cv,
            "outliers {outliers}: ours {ours:.4} px, OpenCV {cv:.4} px"
        );
    }
}
