//! A chessboard's size in inner corners.

use serde::{Deserialize, Serialize};

/// Inner-corner counts of a chessboard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoardSize {
    /// Corners per row.
    pub columns: u32,
    /// Corners per column.
    pub rows: u32,
}

impl BoardSize {
    /// Number of inner corners.
    pub fn corners(&self) -> usize {
        (self.columns * self.rows) as usize
    }
}
