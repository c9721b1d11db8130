//! The checker parity at each corner: which diagonal pair of the four squares around
//! it is the dark one. Tracking refines the previous frame's corners in the new frame;
//! if the board moved by more than half a square, `cornerSubPix` can settle on the
//! neighbouring corners, and a grid shifted by one square is still explained by a
//! homography, only a wrong one (the pipeline once drove 0.8 m off the goal that
//! way). A shift by one square along either board axis swaps dark and bright at every
//! corner, which this check catches.

use crate::board::board_size::BoardSize;
use crate::board::canonical_order::canonical_order;
use nalgebra::Point2;
use opencv::core::Mat;
use opencv::prelude::*;

/// Smallest contrast between the two diagonals for a corner to count, gray levels.
pub const MIN_CONTRAST_GRAY: f64 = 20.0;

/// Bilinear sample of an 8-bit gray image; `None` outside it.
fn sample(gray: &Mat, p: Point2<f64>) -> Option<f64> {
    let (x0, y0) = (p.x.floor(), p.y.floor());
    if x0 < 0.0
        || y0 < 0.0
        || x0 + 1.0 >= f64::from(gray.cols())
        || y0 + 1.0 >= f64::from(gray.rows())
    {
        return None;
    }
    let (fx, fy) = (p.x - x0, p.y - y0);
    let at = |r: f64, c: f64| {
        gray.at_2d::<u8>(r as i32, c as i32)
            .map(|v| f64::from(*v))
            .ok()
    };
    let (a, b, c, d) = (
        at(y0, x0)?,
        at(y0, x0 + 1.0)?,
        at(y0 + 1.0, x0)?,
        at(y0 + 1.0, x0 + 1.0)?,
    );
    Some(a * (1.0 - fx) * (1.0 - fy) + b * fx * (1.0 - fy) + c * (1.0 - fx) * fy + d * fx * fy)
}

/// The signed diagonal contrast at each corner of a `columns`-wide grid (row-major):
/// the mean of the two squares along the grid's `+a+b` diagonal minus the mean along
/// `+a-b`, sampled a quarter of the way to the neighbouring corners. `None` for a
/// corner whose samples fall outside the image.
pub fn diagonal_contrast(gray: &Mat, corners: &[Point2<f64>], columns: usize) -> Vec<Option<f64>> {
    let n = corners.len();
    (0..n)
        .map(|i| {
            let (col, row) = (i % columns, i / columns);
            let p = corners[i];
            // Grid steps from neighbours (backward at the last column or row).
            let a = if col + 1 < columns {
                corners[i + 1] - p
            } else {
                p - corners[i - 1]
            };
            let b = if i + columns < n {
                corners[i + columns] - p
            } else {
                p - corners[i - columns]
            };
            if row == 0 && i + columns >= n || columns < 2 {
                return None;
            }
            let q = |sa: f64, sb: f64| sample(gray, p + a * (0.25 * sa) + b * (0.25 * sb));
            Some((q(1.0, 1.0)? + q(-1.0, -1.0)? - q(1.0, -1.0)? - q(-1.0, 1.0)?) / 2.0)
        })
        .collect()
}

/// Whether `contrast` (this frame) has the parity of `reference` (the desired image)
/// at every corner where both are measured and strong, and at least 90% of the
/// corners are.
pub fn parity_matches(contrast: &[Option<f64>], reference: &[Option<f64>]) -> bool {
    if contrast.len() != reference.len() || contrast.is_empty() {
        return false;
    }
    let mut strong = 0;
    for (c, r) in contrast.iter().zip(reference) {
        if let (Some(c), Some(r)) = (c, r) {
            if c.abs() >= MIN_CONTRAST_GRAY && r.abs() >= MIN_CONTRAST_GRAY {
                if c.signum() != r.signum() {
                    return false;
                }
                strong += 1;
            }
        }
    }
    strong * 10 >= contrast.len() * 9
}

/// How a corner list was put in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CornerOrder {
    /// In the board's own frame: corner 0 is the board corner whose corner square is
    /// bright, the list runs along the board's long side first, with the board's
    /// handedness. The same physical corner comes first in every view, whatever the
    /// board's in-plane rotation in the image.
    BoardFrame,
    /// From the image alone ([`canonical_order`]): a board whose two
    /// ends look alike (an even number of corners per row plus column, such as 8x6),
    /// or whose checker contrast is too weak to tell them apart. Right only while the
    /// board is rolled by less than about 90 degrees between views.
    ImageOnly,
}

/// Puts OpenCV's row-major corners (`board.columns` per row) in the board's own frame
/// where the board allows it, else in the image-based order; says which.
///
/// OpenCV may start its list at any of the board's ends. Two things fix the order:
/// - the handedness: a board seen from its front shows its row and column directions
///   with one orientation in every view (`row x column > 0` in image coordinates, x
///   right and y down). A mirrored list, which starts at the other end of its first
///   row, has the other orientation and is un-mirrored row by row;
/// - the half turn: on a board with an odd number of corners per row plus column (9x6,
///   10x7 squares) the two ends differ, because the corner squares at the ends of a
///   diagonal have different colours. Reversing the list flips the sign of
///   `contrast_i * (-1)^(column + row)` at every corner (see [`diagonal_contrast`]), so
///   the sign of its sum says which end comes first. It is required to be positive
///   (corner 0's own corner square is bright), and at least 90% of the strong corners
///   to agree, and at least half the corners to be strong.
pub fn order_in_board_frame(gray: &Mat, pts: &mut [Point2<f64>], board: BoardSize) -> CornerOrder {
    let (columns, rows) = (board.columns as usize, board.rows as usize);
    if columns < 2 || rows < 2 || pts.len() != columns * rows {
        canonical_order(pts, board);
        return CornerOrder::ImageOnly;
    }
    let a = pts[columns - 1] - pts[0];
    let b = pts[(rows - 1) * columns] - pts[0];
    if a.x * b.y - a.y * b.x < 0.0 {
        for row in pts.chunks_mut(columns) {
            row.reverse();
        }
    }
    if (columns + rows).is_multiple_of(2) {
        canonical_order(pts, board);
        return CornerOrder::ImageOnly;
    }
    let contrast = diagonal_contrast(gray, pts, columns);
    let (mut positive, mut negative) = (0usize, 0usize);
    for (i, c) in contrast.iter().enumerate() {
        let Some(c) = c else { continue };
        if c.abs() < MIN_CONTRAST_GRAY {
            continue;
        }
        let checker = if (i % columns + i / columns).is_multiple_of(2) {
            *c
        } else {
            -*c
        };
        if checker > 0.0 {
            positive += 1;
        } else {
            negative += 1;
        }
    }
    let strong = positive + negative;
    let agreeing = positive.max(negative);
    if 2 * strong < pts.len() || agreeing * 10 < strong * 9 {
        canonical_order(pts, board);
        return CornerOrder::ImageOnly;
    }
    if negative > positive {
        pts.reverse();
    }
    CornerOrder::BoardFrame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flipped_parity_is_rejected_and_weak_corners_do_not_count() {
        let r = vec![Some(100.0), Some(-100.0), Some(100.0), Some(-100.0)];
        assert!(parity_matches(&r, &r));
        let flipped: Vec<_> = r.iter().map(|c| c.map(|v| -v)).collect();
        assert!(!parity_matches(&flipped, &r));
        let weak = vec![Some(1.0), Some(-100.0), Some(100.0), Some(-100.0)];
        assert!(!parity_matches(&weak, &r), "only 3 of 4 corners are strong");
        assert!(!parity_matches(&r[..3], &r));
    }
}
