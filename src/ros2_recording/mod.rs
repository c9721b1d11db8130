//! The ROS 2 form of a recording (`vservo run --record FILE.mcap --record-format
//! ros2`): every channel `cdr` with a `ros2msg` schema, as `ros2 bag record` writes
//! MCAP, so that rosbags, `ros2 bag`, Foxglove and RViz read it with no plug-in.
//!
//! - what a ROS 2 user looks at, in standard messages ([`robot_messages`]): the
//!   frames as `sensor_msgs/CompressedImage`, the commands as
//!   `geometry_msgs/TwistStamped`, the pose as `nav_msgs/Odometry` and `/tf`, the
//!   path so far as `nav_msgs/Path`;
//! - what `vservo report` and `vservo replay` need, in `vservo_msgs`
//!   ([`vservo_msgs`]): the measurements, commands and drive states whole.
//!
//! Stamps are the pipeline's: `CLOCK_MONOTONIC` of the host that stamped them, not
//! the epoch (a replay matches frames to measurements by them, so they stay exact).

pub mod cdr;
pub mod definitions;
pub mod robot_messages;
pub mod vservo_msgs;

/// A channel of the recording.
#[derive(Debug, Clone, Copy)]
pub struct Channel {
    /// The topic.
    pub topic: &'static str,
    /// Its type, `package/Name`.
    pub type_name: &'static str,
}

/// The camera frames, JPEG or PNG.
pub const FRAMES: Channel = Channel {
    topic: "/camera/image/compressed",
    type_name: "sensor_msgs/CompressedImage",
};
/// Vision's measurements, whole.
pub const MEASUREMENTS: Channel = Channel {
    topic: "/vservo/epipoles",
    type_name: "vservo_msgs/EpipoleMeasurement",
};
/// Control's commands, whole but for the session token.
pub const COMMANDS: Channel = Channel {
    topic: "/vservo/command",
    type_name: "vservo_msgs/VelocityCommand",
};
/// The drive's states, whole.
pub const STATES: Channel = Channel {
    topic: "/vservo/drive_state",
    type_name: "vservo_msgs/DriveState",
};
/// The commands as a ROS 2 base takes them.
pub const CMD_VEL: Channel = Channel {
    topic: "/cmd_vel",
    type_name: "geometry_msgs/TwistStamped",
};
/// The pose from odometry, and the applied velocity.
pub const ODOM: Channel = Channel {
    topic: "/odom",
    type_name: "nav_msgs/Odometry",
};
/// `odom` -> `base_link`.
pub const TF: Channel = Channel {
    topic: "/tf",
    type_name: "tf2_msgs/TFMessage",
};
/// The robot's path so far, in `odom`.
pub const PATH: Channel = Channel {
    topic: "/path",
    type_name: "nav_msgs/Path",
};

/// Every channel, in the order the recorder declares them.
pub const CHANNELS: [Channel; 8] = [
    FRAMES,
    MEASUREMENTS,
    COMMANDS,
    STATES,
    CMD_VEL,
    ODOM,
    TF,
    PATH,
];
