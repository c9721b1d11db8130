//! The image-based order of a board's corners, the same for every view whatever the
//! roll: what [`crate::board::corner_parity::order_in_board_frame`] falls back to when
//! the board's two ends look alike.

use crate::board::board_size::BoardSize;
use nalgebra::Point2;

/// Reverses the corner list if it runs from the bottom-right end of the image (the
/// 180-degree ambiguity), deciding from the image alone: right for two views of a
/// board rolled by less than about 90 degrees between them. For a board whose ends
/// differ, [`crate::board::corner_parity::order_in_board_frame`] decides from the board.
pub fn canonical_order(pts: &mut [Point2<f64>], board: BoardSize) {
    let n = pts.len();
    if n < 2 || board.columns < 2 {
        return;
    }
    let first = pts[0];
    let last = pts[n - 1];
    // Row direction of the first row; the board diagonal from first to last corner.
    let diagonal = last - first;
    if diagonal.x + diagonal.y < 0.0 {
        pts.reverse();
    }
}
