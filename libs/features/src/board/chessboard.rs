//! Chessboard corners with OpenCV: detection, sub-pixel refinement, a consistent order,
//! and undistortion.

pub use crate::board::board_size::BoardSize;
pub use crate::board::canonical_order::canonical_order;
use nalgebra::Point2;
use opencv::core::{Mat, Point2f, Size, TermCriteria, TermCriteria_Type, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why no board was found.
#[derive(Debug, Error, PartialEq, Eq, Clone, Copy, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoardError {
    /// The image is empty, of an unsupported type, or too small for the board.
    #[error("bad image: {0}")]
    BadImage(&'static str),
    /// OpenCV did not find the board.
    #[error("chessboard not found")]
    NotFound,
    /// OpenCV failed.
    #[error("OpenCV error")]
    OpenCv,
}

/// Smallest image side the detector accepts, pixels.
pub(crate) const MIN_SIDE_PX: i32 = 32;

/// Detection attempts of the classic detector, in order: OpenCV's default flags
/// (adaptive threshold and normalisation), then adaptive threshold alone. With OpenCV
/// 4.6 the default misses `left10.jpg` of the stereo data set, which adaptive
/// threshold alone finds. The sector-based detector comes last.
const DETECTION_FLAGS: [i32; 2] = [
    calib3d::CALIB_CB_ADAPTIVE_THRESH | calib3d::CALIB_CB_NORMALIZE_IMAGE,
    calib3d::CALIB_CB_ADAPTIVE_THRESH,
];

/// Finds the board's inner corners in a gray or BGR image, refined to sub-pixel with
/// `cornerSubPix`, row by row in the board's own frame
/// ([`crate::board::corner_parity::order_in_board_frame`]): the same physical corner comes
/// first in every view, whatever the board's in-plane rotation, which matching two
/// views needs. OpenCV's own order can start at any end of the board. A board whose
/// two ends look alike (8x6) gets the image-based [`canonical_order`](crate::board::canonical_order::canonical_order) instead.
pub fn find_corners(image: &Mat, board: BoardSize) -> Result<Vec<Point2<f64>>, BoardError> {
    if image.empty() {
        return Err(BoardError::BadImage("empty"));
    }
    // OpenCV's detector throws on images smaller than its smallest search window.
    if image.cols() < MIN_SIDE_PX || image.rows() < MIN_SIDE_PX {
        return Err(BoardError::BadImage("smaller than 32x32 pixels"));
    }
    let gray = to_gray(image)?;
    let size = Size::new(board.columns as i32, board.rows as i32);
    let mut corners = Vector::<Point2f>::new();
    let mut found = false;
    for flags in DETECTION_FLAGS {
        found = calib3d::find_chessboard_corners(&gray, size, &mut corners, flags)
            .map_err(|_| BoardError::OpenCv)?;
        if found && corners.len() == board.corners() {
            break;
        }
    }
    if !(found && corners.len() == board.corners()) {
        // The classic detector misses some boards seen at about 45 degrees of roll
        // (the real rig's right03 rolled by 135 degrees); the sector-based one finds
        // them.
        found = calib3d::find_chessboard_corners_sb(&gray, size, &mut corners, 0)
            .map_err(|_| BoardError::OpenCv)?;
    }
    if !found || corners.len() != board.corners() {
        return Err(BoardError::NotFound);
    }
    let criteria = TermCriteria::new(
        TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32,
        30,
        0.01,
    )
    .map_err(|_| BoardError::OpenCv)?;
    let coarse: Vec<Point2<f64>> = corners
        .iter()
        .map(|p| Point2::new(f64::from(p.x), f64::from(p.y)))
        .collect();
    let half = subpix_half_window(&coarse, board);
    imgproc::corner_sub_pix(
        &gray,
        &mut corners,
        Size::new(half, half),
        Size::new(-1, -1),
        criteria,
    )
    .map_err(|_| BoardError::OpenCv)?;
    let mut pts: Vec<Point2<f64>> = corners
        .iter()
        .map(|p| Point2::new(f64::from(p.x), f64::from(p.y)))
        .collect();
    crate::board::corner_parity::order_in_board_frame(&gray, &mut pts, board);
    Ok(pts)
}

/// Largest `cornerSubPix` half-window, pixels (a 23x23 window): what the real rig's
/// boards, 25-60 px squares, are refined with.
pub const MAX_SUBPIX_HALF_WINDOW_PX: i32 = 11;

/// The `cornerSubPix` half-window for corners in OpenCV's row-major order: as large
/// as [`MAX_SUBPIX_HALF_WINDOW_PX`] allows while the neighbouring corners stay at
/// least 2 px outside the window, and at least 2. A window reaching the next corner
/// pulls the refined corner towards it: with a fixed 23x23 window, the 8.6-px squares
/// of a distant board were refined up to 5 px off. The real rig's boards (squares of
/// 14 px and more) keep the full window.
pub fn subpix_half_window(corners: &[Point2<f64>], board: BoardSize) -> i32 {
    let cols = board.columns as usize;
    let mut shortest = f64::INFINITY;
    for (i, p) in corners.iter().enumerate() {
        if (i + 1) % cols != 0 {
            if let Some(q) = corners.get(i + 1) {
                shortest = shortest.min((q - p).norm());
            }
        }
        if let Some(q) = corners.get(i + cols) {
            shortest = shortest.min((q - p).norm());
        }
    }
    if !shortest.is_finite() {
        return MAX_SUBPIX_HALF_WINDOW_PX;
    }
    (shortest.floor() as i32 - 2).clamp(2, MAX_SUBPIX_HALF_WINDOW_PX)
}

/// The image as 8-bit gray (BGR converted; gray passed through).
pub(crate) fn to_gray(image: &Mat) -> Result<Mat, BoardError> {
    match image.channels() {
        1 => Ok(image.clone()),
        3 => {
            let mut gray = Mat::default();
            imgproc::cvt_color(image, &mut gray, imgproc::COLOR_BGR2GRAY, 0)
                .map_err(|_| BoardError::OpenCv)?;
            Ok(gray)
        }
        _ => Err(BoardError::BadImage("expected 1 or 3 channels")),
    }
}
