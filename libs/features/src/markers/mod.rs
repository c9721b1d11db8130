//! The non-planar marker target: ArUco markers on walls, matched by id and corner.

pub mod detection;
pub mod marker_frame;
