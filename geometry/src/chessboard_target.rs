//! The paper's target: a planar chessboard standing upright on the floor, facing the
//! desired camera. Shared by the simulated camera (which renders it), the supervisor
//! (which renders the desired image) and the simulator (its inner corners are the
//! feature points).

use crate::scene::Scene;
use crate::Point3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a chessboard description is unusable.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ChessboardError {
    /// Fewer than 3 inner corners along a side: OpenCV cannot detect it.
    #[error("a chessboard needs at least 3x3 inner corners, got {columns}x{rows}")]
    TooSmall {
        /// Inner corners per row.
        columns: u32,
        /// Inner corners per column.
        rows: u32,
    },
    /// Equal inner-corner counts make the board's orientation ambiguous (it looks the
    /// same turned by 90 degrees), so corners could be matched in the wrong order.
    #[error(
        "{0}x{0} inner corners: a square board is ambiguous under rotation; use unequal counts"
    )]
    Symmetric(u32),
    /// A length is not finite and positive.
    #[error("{0} must be finite and positive")]
    NotPositive(&'static str),
    /// A coordinate is not finite.
    #[error("{0} must be finite")]
    NotFinite(&'static str),
}

/// An upright chessboard in the vertical plane `y = centre_m[1]`, its printed side
/// facing `-y` (towards the desired camera at the origin, which looks along `+y`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChessboardTarget {
    /// Inner corners per row (OpenCV's pattern width).
    pub inner_columns: u32,
    /// Inner corners per column (OpenCV's pattern height).
    pub inner_rows: u32,
    /// Side of one square, metres.
    pub square_m: f64,
    /// White margin around the squares, in squares (detectors need a quiet zone).
    pub margin_squares: f64,
    /// Centre of the board in the world, metres; `z` is the height above the camera.
    pub centre_m: [f64; 3],
}

impl ChessboardTarget {
    /// The deployment files' default board (`[scene] target`, `configs/sim.toml`): 7x5
    /// inner corners, 0.65 m squares with half a square of margin, 14 m ahead of the
    /// goal. The simulator uses it to simulate the pipeline's scene.
    pub const DEFAULT_BOARD: Self = Self {
        inner_columns: 7,
        inner_rows: 5,
        square_m: 0.65,
        margin_squares: 0.5,
        centre_m: [0.0, 14.0, 0.0],
    };

    /// Checks the description.
    pub fn validate(&self) -> Result<(), ChessboardError> {
        if self.inner_columns < 3 || self.inner_rows < 3 {
            return Err(ChessboardError::TooSmall {
                columns: self.inner_columns,
                rows: self.inner_rows,
            });
        }
        if self.inner_columns == self.inner_rows {
            return Err(ChessboardError::Symmetric(self.inner_columns));
        }
        if !(self.square_m.is_finite() && self.square_m > 0.0) {
            return Err(ChessboardError::NotPositive("square_m"));
        }
        if !(self.margin_squares.is_finite() && self.margin_squares >= 0.0) {
            return Err(ChessboardError::NotPositive("margin_squares"));
        }
        if self.centre_m.iter().any(|c| !c.is_finite()) {
            return Err(ChessboardError::NotFinite("centre_m"));
        }
        Ok(())
    }

    /// Squares per row (one more than the inner corners).
    pub fn squares_across(&self) -> u32 {
        self.inner_columns + 1
    }

    /// Squares per column.
    pub fn squares_down(&self) -> u32 {
        self.inner_rows + 1
    }

    /// The world point at board coordinates `(a, b)`, in squares: `a` to the right and
    /// `b` downwards as the desired camera sees the board, `(0, 0)` at the top-left
    /// corner of the top-left square.
    pub fn world_at(&self, a_squares: f64, b_squares: f64) -> Point3 {
        let [cx, cy, cz] = self.centre_m;
        let half_w = f64::from(self.squares_across()) / 2.0;
        let half_h = f64::from(self.squares_down()) / 2.0;
        Point3::new(
            cx + (a_squares - half_w) * self.square_m,
            cy,
            cz - (b_squares - half_h) * self.square_m,
        )
    }

    /// Board coordinates `(a, b)` of a world point on the board plane (the inverse of
    /// [`Self::world_at`]; the point's `y` is ignored).
    pub fn board_coords(&self, p: &Point3) -> (f64, f64) {
        let [cx, _, cz] = self.centre_m;
        let a = (p.x - cx) / self.square_m + f64::from(self.squares_across()) / 2.0;
        let b = (cz - p.z) / self.square_m + f64::from(self.squares_down()) / 2.0;
        (a, b)
    }

    /// The inner corners, row by row from the top-left as the desired camera sees them.
    pub fn inner_corners(&self) -> Vec<Point3> {
        (1..=self.inner_rows)
            .flat_map(|r| (1..=self.inner_columns).map(move |c| (c, r)))
            .map(|(c, r)| self.world_at(f64::from(c), f64::from(r)))
            .collect()
    }

    /// The inner corners as the simulator's feature points.
    pub fn scene(&self) -> Scene {
        Scene {
            points: self.inner_corners(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    fn board() -> ChessboardTarget {
        ChessboardTarget {
            inner_columns: 9,
            inner_rows: 6,
            square_m: 0.3,
            margin_squares: 1.0,
            centre_m: [0.0, 10.0, 0.2],
        }
    }

    #[test]
    fn world_and_board_coordinates_are_inverse() {
        let b = board();
        for (a, c) in [(0.0, 0.0), (3.5, 2.25), (10.0, 7.0)] {
            let (a2, c2) = b.board_coords(&b.world_at(a, c));
            assert_abs_diff_eq!(a2, a, epsilon = 1e-12);
            assert_abs_diff_eq!(c2, c, epsilon = 1e-12);
        }
        let centre = b.world_at(5.0, 3.5);
        assert_abs_diff_eq!(
            centre.coords,
            nalgebra::Vector3::new(0.0, 10.0, 0.2),
            epsilon = 1e-12
        );
    }

    #[test]
    fn inner_corners_run_row_by_row_left_to_right_top_down() {
        let c = board().inner_corners();
        assert_eq!(c.len(), 54);
        assert!(
            c[1].x > c[0].x && c[9].z < c[0].z,
            "{:?} {:?} {:?}",
            c[0],
            c[1],
            c[9]
        );
        assert!(c.iter().all(|p| p.y == 10.0));
    }

    #[test]
    fn bad_descriptions_are_named() {
        assert_eq!(
            ChessboardTarget {
                inner_columns: 6,
                ..board()
            }
            .validate(),
            Err(ChessboardError::Symmetric(6))
        );
        assert_eq!(
            ChessboardTarget {
                inner_rows: 2,
                ..board()
            }
            .validate(),
            Err(ChessboardError::TooSmall {
                columns: 9,
                rows: 2
            })
        );
        assert_eq!(
            ChessboardTarget {
                square_m: -1.0,
                ..board()
            }
            .validate(),
            Err(ChessboardError::NotPositive("square_m"))
        );
        assert_eq!(
            ChessboardTarget {
                centre_m: [0.0, f64::NAN, 0.0],
                ..board()
            }
            .validate(),
            Err(ChessboardError::NotFinite("centre_m"))
        );
        assert_eq!(board().validate(), Ok(()));
    }
}
