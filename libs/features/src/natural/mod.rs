//! Natural features: ORB keypoints of a textured scene, matched against the desired
//! view, filtered and refined; the dominant plane's repeats and its image alignment.

pub mod hamming_matcher;
pub mod neighbour_support;
pub mod orb_matcher;
pub mod plane_alignment;
pub mod plane_repeats;
pub mod subpixel_match;
