//! Scores the natural-scene two-view path on the 25 real stereo-chessboard pairs with
//! one or both views rolled about the principal point ([`vs_features::two_view::rolled_view`]),
//! so the truth is known exactly: `R' = roll_right R roll_left^T`, `t' = roll_right t`.
//! The board path's own test of these rolls is `tests/rotated_stereo.rs`.
//!
//! `cargo run --release -p vs-features --example score_rolled_natural`
//!
//! Prints, per roll, the methods chosen, how many pairs are within 0.5 / 2 degrees
//! (rotation / translation direction) and the median errors over the pairs that
//! gave a pose.

use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use vs_estimators::pose_error::{direction_error_deg, rotation_error_deg};
use vs_features::two_view::point_pairs::{points_pair, PointSource};
use vs_features::two_view::rolled_view::roll_view;
use vs_imaging::calibration::{read_extrinsics, read_intrinsics};
use vs_imaging::repo_data::{read_image, stereo_chessboard_file};

/// Rolls (left, right), degrees.
const ROLLS_DEG: [(f64, f64); 9] = [
    (0.0, 0.0),
    (0.0, 5.0),
    (0.0, 13.0),
    (0.0, -30.0),
    (0.0, 45.0),
    (0.0, 90.0),
    (0.0, 180.0),
    (-45.0, 135.0),
    (60.0, -70.0),
];

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let intrinsics = stereo_chessboard_file("intrinsics.yml")?;
    let (cal_l, cal_r) = (
        read_intrinsics(&intrinsics, 1)?,
        read_intrinsics(&intrinsics, 2)?,
    );
    let (r_true, t_true) = read_extrinsics(&stereo_chessboard_file("extrinsics.yml")?)?;
    println!("| roll left, right (deg) | methods | within 0.5 / 2 deg | median rotation / translation error (deg) |\n|---|---|---|---|");
    for (roll_l, roll_r) in ROLLS_DEG {
        let (mut rot, mut dir, mut within) = (vec![], vec![], 0);
        let mut methods = BTreeMap::<String, usize>::new();
        for pair in 1..=25 {
            let read = |side: &str| -> Result<_, Box<dyn std::error::Error>> {
                let path = stereo_chessboard_file(&format!("{side}{pair:02}.jpg"))?;
                Ok(read_image(&path, opencv::imgcodecs::IMREAD_COLOR)?)
            };
            let l = roll_view(&read("left")?, &cal_l, roll_l * PI / 180.0)?;
            let r = roll_view(&read("right")?, &cal_r, roll_r * PI / 180.0)?;
            let expected_r = r.roll * r_true * l.roll.transpose();
            let expected_t = r.roll * t_true;
            let got = points_pair(
                &l.image,
                &r.image,
                &l.calibration,
                &r.calibration,
                PointSource::Natural,
            );
            *methods
                .entry(got.method.clone().unwrap_or_else(|| "none".into()))
                .or_default() += 1;
            let (Some(rows), Some(t)) = (got.rotation, got.translation_dir) else {
                continue;
            };
            let e_rot = rotation_error_deg(&Matrix3::from_row_slice(&rows.concat()), &expected_r);
            let e_dir = direction_error_deg(&Vector3::from(t), &expected_t);
            within += usize::from(e_rot <= 0.5 && e_dir <= 2.0);
            rot.push(e_rot);
            dir.push(e_dir);
        }
        let methods: Vec<String> = methods.iter().map(|(m, n)| format!("{m} {n}")).collect();
        println!(
            "| {roll_l}, {roll_r} | {} | {within} of 25 | {:.3} / {:.3} |",
            methods.join(", "),
            median(rot),
            median(dir)
        );
    }
    Ok(())
}
