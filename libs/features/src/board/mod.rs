//! The chessboard target: a planar board whose corners give the homography path.

pub mod board_size;
pub mod canonical_order;
pub mod chessboard;
pub mod corner_parity;
pub mod frame_processor;
pub mod saddle_grid;
