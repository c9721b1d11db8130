//! Two views of a real scene: the chessboard pair, the point pairs (markers, natural
//! features), OpenCV's reference pose, and real images turned, rolled or zoomed with
//! known geometry.

pub mod chessboard_pair;
pub mod opencv_reference;
pub mod point_pairs;
pub mod rolled_view;
pub mod turned_view;
pub mod upright_view;
