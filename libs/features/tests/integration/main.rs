//! The vision library on real images and rendered scenes: the board, markers and natural paths, the estimators on real pairs, bad input.
//!
//! One test binary for the crate (each file a module): the workspace links OpenCV,
//! iceoryx2 and Zenoh once per binary, not once per file.

mod bad_input;
mod closed_loop_vision;
mod frame;
mod hamming_matcher;
mod marker_target;
mod natural_real_pairs;
mod natural_scene;
mod real_stereo;
mod rendered_target;
mod robust_fundamental;
mod rotated_stereo;
mod saddle_grid;
mod sim_vision;
