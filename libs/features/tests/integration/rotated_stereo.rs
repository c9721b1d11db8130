//! `two-view` for any in-plane orientation of the board: every real stereo pair of
//! `data/stereo-chessboard`, with one or both images rolled about the principal point
//! ([`vs_features::two_view::rolled_view`]), so the expected relative pose is known exactly:
//! `R' = roll_right * R * roll_left^T`, `t' = roll_right * t`. Before the board-frame
//! corner order, a roll of more than about 90 degrees gave a result about 180 degrees off.

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;
use vs_estimators::pose_error::{direction_error_deg, rotation_error_deg};
use vs_features::board::chessboard::BoardSize;
use vs_features::two_view::chessboard_pair::chessboard_pair;
use vs_features::two_view::rolled_view::roll_view;
use vs_imaging::calibration::{read_extrinsics, read_intrinsics};
use vs_imaging::repo_data::{read_image, stereo_chessboard_file};

const BOARD: BoardSize = BoardSize {
    columns: 9,
    rows: 6,
};

/// Rolls (left, right) in degrees: the right image alone by 90, 135 and 180, the left
/// alone by a half turn, and both at once.
const ROLLS_DEG: [(f64, f64); 6] = [
    (0.0, 90.0),
    (0.0, 135.0),
    (0.0, 180.0),
    (180.0, 0.0),
    (-45.0, 135.0),
    (90.0, -90.0),
];

#[test]
fn two_view_recovers_the_pose_of_every_real_pair_rolled_by_up_to_a_half_turn() {
    let file = |name: &str| stereo_chessboard_file(name).unwrap_or_else(|e| panic!("{e}"));
    let intrinsics = file("intrinsics.yml");
    let (cal_l, cal_r) = (
        read_intrinsics(&intrinsics, 1).unwrap(),
        read_intrinsics(&intrinsics, 2).unwrap(),
    );
    let (r_true, t_true) = read_extrinsics(&file("extrinsics.yml")).unwrap();
    let (mut worst_rot, mut worst_dir) = (0.0f64, 0.0f64);
    let mut failures = vec![];
    println!("| pair | roll left (deg) | roll right (deg) | rotation error (deg) | translation error (deg) |\n|---|---|---|---|---|");
    for pair in 1..=25 {
        let read = |side: &str| {
            read_image(
                &file(&format!("{side}{pair:02}.jpg")),
                opencv::imgcodecs::IMREAD_COLOR,
            )
            .unwrap_or_else(|e| panic!("{e}"))
        };
        let (left, right) = (read("left"), read("right"));
        for (roll_l, roll_r) in ROLLS_DEG {
            let l = roll_view(&left, &cal_l, roll_l * PI / 180.0).unwrap();
            let r = roll_view(&right, &cal_r, roll_r * PI / 180.0).unwrap();
            let expected_r = r.roll * r_true * l.roll.transpose();
            let expected_t = r.roll * t_true;
            let got = chessboard_pair(&l.image, &r.image, &l.calibration, &r.calibration, BOARD);
            let (Some(rot), Some(dir)) = (got.rotation, got.translation_dir) else {
                failures.push(format!(
                    "pair {pair:02} rolled ({roll_l}, {roll_r}): {:?}",
                    got.reason
                ));
                continue;
            };
            let rot_err = rotation_error_deg(&Matrix3::from_row_slice(&rot.concat()), &expected_r);
            let dir_err = direction_error_deg(&Vector3::from(dir), &expected_t);
            println!("| {pair:02} | {roll_l} | {roll_r} | {rot_err:.3} | {dir_err:.3} |");
            worst_rot = worst_rot.max(rot_err);
            worst_dir = worst_dir.max(dir_err);
            if rot_err > 1.0 || dir_err > 5.0 {
                failures.push(format!(
                    "pair {pair:02} rolled ({roll_l}, {roll_r}): rotation {rot_err:.2} deg, translation {dir_err:.2} deg"
                ));
            }
        }
    }
    println!("worst: rotation {worst_rot:.3} deg, translation direction {worst_dir:.3} deg");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The same physical corner comes first whatever the roll: corner 0 of a rolled view
/// is corner 0 of the original, moved by the roll.
#[test]
fn the_first_corner_is_the_same_board_corner_in_every_rolled_view() {
    let cal = read_intrinsics(&stereo_chessboard_file("intrinsics.yml").unwrap(), 1).unwrap();
    for pair in [1, 2, 7, 13, 24] {
        let img = read_image(
            &stereo_chessboard_file(&format!("left{pair:02}.jpg")).unwrap(),
            opencv::imgcodecs::IMREAD_COLOR,
        )
        .unwrap();
        let base = vs_features::board::chessboard::find_corners(&img, BOARD).unwrap();
        for deg in [45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0] {
            let rolled = roll_view(&img, &cal, deg * PI / 180.0).unwrap();
            let corners = vs_features::board::chessboard::find_corners(&rolled.image, BOARD)
                .unwrap_or_else(|e| panic!("pair {pair:02} rolled {deg}: {e}"));
            let (c, s) = ((deg * PI / 180.0).cos(), (deg * PI / 180.0).sin());
            let (k, kr) = (cal.k, rolled.calibration.k);
            for (i, j) in [(0, 0), (8, 8), (45, 45), (53, 53)] {
                let (dx, dy) = (base[i].x - k[(0, 2)], base[i].y - k[(1, 2)]);
                let moved = (c * dx - s * dy + kr[(0, 2)], s * dx + c * dy + kr[(1, 2)]);
                let d =
                    ((corners[j].x - moved.0).powi(2) + (corners[j].y - moved.1).powi(2)).sqrt();
                assert!(d < 1.5, "pair {pair:02} rolled {deg}: corner {j} is {d:.1} px from where corner {i} went");
            }
        }
    }
}
