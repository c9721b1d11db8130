//! Fundamental-matrix estimators against OpenCV's `findFundamentalMat` on the same 50
//! points (0.5 px noise; 20% outliers for the robust methods), ratios printed at the end.
//!
//! `cargo bench -p vs-features --bench estimators`

use criterion::{criterion_group, Criterion};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Vector};
use std::hint::black_box;
use vs_estimators::fundamental::{eight_point, FundamentalSolver};
use vs_estimators::robust::{estimate, Method};
use vs_estimators::test_scenes::random_scene;

fn cv_points(p: &[nalgebra::Point2<f64>]) -> Vector<Point2f> {
    p.iter()
        .map(|q| Point2f::new(q.x as f32, q.y as f32))
        .collect()
}

fn bench(c: &mut Criterion) {
    let clean = random_scene(50, 0.5, 0.0, 5);
    let dirty = random_scene(50, 0.5, 0.2, 6);
    let (c1, c2) = (cv_points(&clean.x1), cv_points(&clean.x2));
    let (d1, d2) = (cv_points(&dirty.x1), cv_points(&dirty.x2));
    let mut g = c.benchmark_group("fundamental_50_points");
    g.bench_function("ours_8point", |b| {
        b.iter(|| black_box(eight_point(&clean.x1, &clean.x2)))
    });
    g.bench_function("opencv_8point", |b| {
        b.iter(|| {
            let mut mask = Mat::default();
            black_box(
                calib3d::find_fundamental_mat(
                    &c1,
                    &c2,
                    calib3d::FM_8POINT,
                    1.0,
                    0.99,
                    1000,
                    &mut mask,
                )
                .expect("opencv"),
            )
        })
    });
    let ransac = Method::Ransac {
        threshold_px: 1.0,
        confidence: 0.99,
        max_iterations: 1000,
    };
    g.bench_function("ours_ransac", |b| {
        b.iter(|| {
            black_box(
                estimate(
                    &FundamentalSolver {
                        x1: &dirty.x1,
                        x2: &dirty.x2,
                    },
                    ransac,
                    1,
                )
                .map(|r| r.inlier_count),
            )
        })
    });
    g.bench_function("opencv_ransac", |b| {
        b.iter(|| {
            let mut mask = Mat::default();
            black_box(
                calib3d::find_fundamental_mat(
                    &d1,
                    &d2,
                    calib3d::FM_RANSAC,
                    1.0,
                    0.99,
                    1000,
                    &mut mask,
                )
                .expect("opencv"),
            )
        })
    });
    let lmeds = Method::Lmeds { iterations: 1000 };
    g.bench_function("ours_lmeds", |b| {
        b.iter(|| {
            black_box(
                estimate(
                    &FundamentalSolver {
                        x1: &dirty.x1,
                        x2: &dirty.x2,
                    },
                    lmeds,
                    1,
                )
                .map(|r| r.inlier_count),
            )
        })
    });
    g.bench_function("opencv_lmeds", |b| {
        b.iter(|| {
            let mut mask = Mat::default();
            black_box(
                calib3d::find_fundamental_mat(
                    &d1,
                    &d2,
                    calib3d::FM_LMEDS,
                    1.0,
                    0.99,
                    1000,
                    &mut mask,
                )
                .expect("opencv"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);

fn mean_ns(id: &str) -> Option<f64> {
    let dir = std::env::var("CARGO_TARGET_DIR")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../target").into());
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{dir}/criterion/{id}/new/estimates.json")).ok()?,
    )
    .ok()?;
    v["mean"]["point_estimate"].as_f64()
}

fn main() {
    // OpenCV's own threading would make the comparison unfair on a shared machine.
    let _ = opencv::core::set_num_threads(1);
    benches();
    Criterion::default().configure_from_args().final_summary();
    println!("\n| estimator | ours | OpenCV | ours / OpenCV |\n|---|---|---|---|");
    for m in ["8point", "ransac", "lmeds"] {
        if let (Some(a), Some(b)) = (
            mean_ns(&format!("fundamental_50_points/ours_{m}")),
            mean_ns(&format!("fundamental_50_points/opencv_{m}")),
        ) {
            println!(
                "| {m} | {:.1} us | {:.1} us | {:.2} |",
                a / 1e3,
                b / 1e3,
                a / b
            );
        }
    }
}
