//! End-to-end tests of the `vservo` binary and of the whole pipeline through the real processes.
//!
//! One test binary for the crate (each file a module): the workspace links OpenCV,
//! iceoryx2 and Zenoh once per binary, not once per file.

mod cli;
mod deploy;
mod epipolar_vision;
mod file_camera;
mod fresh_clone;
mod layering;
mod live_view;
mod other_uid;
mod pipeline;
mod pipeline_3d;
mod realtime;
mod ros2_camera;
mod ros2_drive;
mod ros2_loop;
mod ros2_recording;
mod safety;
mod session_token;
mod soak;
mod two_hosts;
mod vision_burst;
