//! `vservo two-view`.

use anyhow::{bail, Context, Result};
use opencv::core::MatTraitConst;
use std::path::Path;
use vs_features::board::chessboard::BoardSize;
use vs_features::two_view::chessboard_pair::chessboard_pair;
use vs_features::two_view::point_pairs::{points_pair, PointSource};
use vs_imaging::calibration::read_intrinsics;

/// What the pair shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// A chessboard: its corners, through the homography.
    Chessboard,
    /// ArUco markers (`DICT_4X4_50`), matched by id, through `F`.
    Markers,
    /// Natural texture: ORB features, through `F`.
    Natural,
}

/// Reads the pair and the calibration, estimates, prints and writes the result.
pub fn run(
    target: Target,
    left: &Path,
    right: &Path,
    calib: &Path,
    board: BoardSize,
    json: &Path,
) -> Result<()> {
    let read = |p: &Path| -> Result<opencv::core::Mat> {
        let img =
            opencv::imgcodecs::imread(p.display().to_string(), opencv::imgcodecs::IMREAD_COLOR)
                .with_context(|| format!("read {}", p.display()))?;
        if img.empty() {
            bail!("cannot read image {}: missing or not an image", p.display());
        }
        Ok(img)
    };
    let (l, r) = (read(left)?, read(right)?);
    let cal_l = read_intrinsics(calib, 1)?;
    let cal_r = read_intrinsics(calib, 2)?;
    let result = match target {
        Target::Chessboard => chessboard_pair(&l, &r, &cal_l, &cal_r, board),
        Target::Markers => points_pair(&l, &r, &cal_l, &cal_r, PointSource::Markers),
        Target::Natural => points_pair(&l, &r, &cal_l, &cal_r, PointSource::Natural),
    };
    let text = serde_json::to_string_pretty(&result)?;
    println!("{text}");
    std::fs::write(json, text + "\n").with_context(|| format!("write {}", json.display()))?;
    Ok(())
}
