//! The ROS 2 simulated robot's library: the project's own simulator (the actuator
//! model and unicycle of `vs_geometry`) and renderer (`vs_imaging`) as a ROS 2
//! robot, so that the whole loop runs through ROS 2 with no robot:
//! - [`config`], the `[ros2_robot]` section;
//! - [`base`]: the differential-drive base and its command timeout;
//! - [`camera_out`]: the rendered frame as `Image` or `CompressedImage`, and
//!   `CameraInfo`;
//! - [`robot_node`]: both on the ROS 2 graph.
//!
//! `src/main.rs` runs it at the physics rate under the supervisor.
#![warn(missing_docs)]
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod base;
pub mod camera_out;
pub mod config;
pub mod robot_node;

pub use config::{Ros2RobotConfig, Ros2RobotFile};
pub use robot_node::Ros2Robot;
