//! Scores the chessboard two-view pipeline on the real stereo pairs against the rig's
//! calibration: rotation and translation-direction error per pair, then median and max.
//!
//! `cargo run --release -p vs-features --example score_stereo [-- DIR]`: `DIR` defaults to
//! the repository's `data/stereo-chessboard`; any folder of the same layout (25 pairs
//! `leftNN.jpg`/`rightNN.jpg` of a 9x6 board, `intrinsics.yml`, `extrinsics.yml`) works.

use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;
use vs_estimators::pose_error::{direction_error_deg, rotation_error_deg};
use vs_features::board::chessboard::BoardSize;
use vs_features::two_view::chessboard_pair::chessboard_pair;
use vs_imaging::calibration::{read_extrinsics, read_intrinsics};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(vs_imaging::repo_data::stereo_chessboard_dir);
    let (l_cal, r_cal) = (
        read_intrinsics(&dir.join("intrinsics.yml"), 1)?,
        read_intrinsics(&dir.join("intrinsics.yml"), 2)?,
    );
    let (r_true, t_true) = read_extrinsics(&dir.join("extrinsics.yml"))?;
    let board = BoardSize {
        columns: 9,
        rows: 6,
    };
    let (mut rot, mut tra) = (vec![], vec![]);
    println!("| pair | detected | inliers | rms (px) | rotation error (deg) | translation error (deg) |\n|---|---|---|---|---|---|");
    for i in 1..=25 {
        let read = |side: &str| {
            vs_imaging::repo_data::read_image(
                &dir.join(format!("{side}{i:02}.jpg")),
                opencv::imgcodecs::IMREAD_COLOR,
            )
        };
        let r = chessboard_pair(&read("left")?, &read("right")?, &l_cal, &r_cal, board);
        match (r.rotation, r.translation_dir) {
            (Some(rm), Some(t)) => {
                let re = rotation_error_deg(&Matrix3::from_row_slice(&rm.concat()), &r_true);
                let te = direction_error_deg(&Vector3::from(t), &t_true);
                rot.push(re);
                tra.push(te);
                println!(
                    "| {i:02} | yes | {} | {:.3} | {re:.3} | {te:.3} |",
                    r.inliers,
                    r.rms_px.unwrap_or(f64::NAN)
                );
            }
            _ => println!("| {i:02} | no ({}) | | | | |", r.reason.unwrap_or_default()),
        }
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN),
            v.last().copied().unwrap_or(f64::NAN),
        )
    };
    let (rm, rx) = stats(&mut rot);
    let (tm, tx) = stats(&mut tra);
    println!("\ndetected {}/25; rotation error median {rm:.3} deg, max {rx:.3}; translation-direction error median {tm:.3} deg, max {tx:.3}", rot.len());
    Ok(())
}
