//! ROS 2 for the robots people have, without a ROS 2 installation: `ros2-client`
//! over RustDDS speaks to any DDS implementation that ROS 2 uses (Cyclone DDS,
//! Fast DDS) on the wire.
//!
//! - [`messages`]: the standard messages the drive, the camera and the simulated
//!   robot exchange, laid out field for field as their `.msg` files, so that their
//!   CDR encoding is the one every ROS 2 node reads;
//! - [`participant`]: a DDS participant on a chosen domain and chosen interfaces;
//! - [`qos`]: the two profiles in use (reliable commands, best-effort sensors);
//! - [`stamps`]: ROS time, and a message stamp carried onto the local monotonic
//!   clock so that the pipeline's staleness limits read true ages.
#![warn(missing_docs)]

pub mod messages;
pub mod participant;
pub mod qos;
pub mod stamps;

pub use participant::{domain_problem, topic_problem, ParticipantConfig, Ros2Node};
pub use ros2_client::{MessageInfo, Publisher, Subscription};
