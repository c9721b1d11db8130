//! The saddle-point chessboard detector on the real rig's images, against OpenCV's
//! sector-based detector.

use nalgebra::Point2;
use opencv::core::{Point2f, Size, Vector};
use vs_features::board::chessboard::{canonical_order, BoardSize};
use vs_features::board::saddle_grid::{find_saddle_grid, SaddleGrid};

const BOARD: BoardSize = BoardSize {
    columns: 9,
    rows: 6,
};

/// All 50 images (left and right): the board is found at half size, its coarse
/// corners within 2.5 px of OpenCV's (measured: 1.8 px at worst), in OpenCV's order
/// once both are put in canonical order, so that the same refinement and ordering
/// serve either detector.
#[test]
fn every_real_image_gives_the_board_where_opencv_finds_it() {
    let dir = vs_imaging::repo_data::stereo_chessboard_dir();
    let mut worst: f64 = 0.0;
    for side in ["left", "right"] {
        for i in 1..=25 {
            let path = dir.join(format!("{side}{i:02}.jpg"));
            let gray =
                vs_imaging::repo_data::read_image(&path, opencv::imgcodecs::IMREAD_GRAYSCALE)
                    .unwrap_or_else(|e| panic!("{e}"));
            let SaddleGrid::Found(mut ours) = find_saddle_grid(&gray, BOARD, 2).unwrap() else {
                panic!("{}: no board", path.display());
            };
            let mut c = Vector::<Point2f>::new();
            assert!(
                opencv::calib3d::find_chessboard_corners_sb(&gray, Size::new(9, 6), &mut c, 0)
                    .unwrap()
            );
            let mut theirs: Vec<Point2<f64>> = c
                .iter()
                .map(|p| Point2::new(f64::from(p.x), f64::from(p.y)))
                .collect();
            canonical_order(&mut ours, BOARD);
            canonical_order(&mut theirs, BOARD);
            let d = ours
                .iter()
                .zip(&theirs)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(d < 2.5, "{}: {d} px from OpenCV's corners", path.display());
            worst = worst.max(d);
        }
    }
    eprintln!("worst coarse corner, 50 images: {worst:.2} px from OpenCV's");
}
