//! `[drive.ros2]`: a base that takes `cmd_vel` and reports `odom`.

use serde::{Deserialize, Serialize};
use vs_deployment::{check_range, InvalidKey};
use vs_ros2::ParticipantConfig;

/// `[drive.ros2]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2DriveConfig {
    /// The DDS domain; unset: `ROS_DOMAIN_ID`, else 0.
    pub domain_id: Option<u16>,
    /// Addresses of the interfaces to use; empty: all.
    pub interfaces: Vec<std::net::IpAddr>,
    /// The node's namespace. Default `/`.
    pub namespace: String,
    /// The node's name. Default `vservo_drive`.
    pub node_name: String,
    /// The command topic. Default `/cmd_vel`.
    pub cmd_vel_topic: String,
    /// `geometry_msgs/TwistStamped` (Jazzy's `diff_drive_controller`, Clearpath,
    /// Nav2) rather than `Twist` (TurtleBot 3, Create 3 on Humble). A subscriber of
    /// the other type matches nothing, silently, and the drive cannot tell: check the
    /// type with `ros2 topic info -v`. Default `true`.
    pub stamped: bool,
    /// `header.frame_id` of a stamped command. Default `base_link`.
    pub frame_id: String,
    /// The odometry topic (`nav_msgs/Odometry`). Default `/odom`.
    pub odom_topic: String,
    /// No odometry for this long is a drive fault (`LinkDown`): stopped, and control
    /// holds. Default 250 ms.
    pub odom_timeout_ms: u64,
    /// Commands are published at this fixed rate, whatever control does. Default 50.
    pub publish_rate_hz: f64,
    /// Keep-last depth of the reliable QoS of both topics. Default 10.
    pub qos_depth: usize,
}

impl Default for Ros2DriveConfig {
    fn default() -> Self {
        Self {
            domain_id: None,
            interfaces: vec![],
            namespace: "/".into(),
            node_name: "vservo_drive".into(),
            cmd_vel_topic: "/cmd_vel".into(),
            stamped: true,
            frame_id: "base_link".into(),
            odom_topic: "/odom".into(),
            odom_timeout_ms: 250,
            publish_rate_hz: 50.0,
            qos_depth: 10,
        }
    }
}

impl Ros2DriveConfig {
    /// The participant's part.
    pub fn participant(&self) -> ParticipantConfig {
        ParticipantConfig {
            domain_id: self.domain_id,
            interfaces: self.interfaces.clone(),
        }
    }

    /// Checks the ranges; `deadline_ms` is the drive's command deadline.
    pub fn validate(&self, deadline_ms: u64) -> Result<(), InvalidKey> {
        if let Some(why) = vs_ros2::domain_problem(self.domain_id) {
            return Err(InvalidKey::new("drive.ros2.domain_id", why));
        }
        check_range(
            "drive.ros2.odom_timeout_ms",
            self.odom_timeout_ms as f64,
            10.0,
            10_000.0,
        )?;
        check_range(
            "drive.ros2.publish_rate_hz",
            self.publish_rate_hz,
            1.0,
            1000.0,
        )?;
        check_range("drive.ros2.qos_depth", self.qos_depth as f64, 1.0, 1000.0)?;
        // A base that times its command out must hear from the drive within the
        // drive's deadline, or a live drive would look silent to it.
        if 1000.0 / self.publish_rate_hz > deadline_ms as f64 {
            return Err(InvalidKey::new(
                "drive.ros2.publish_rate_hz",
                format!("one period must fit in drive.deadline_ms ({deadline_ms} ms)"),
            ));
        }
        for (key, topic) in [
            ("drive.ros2.cmd_vel_topic", &self.cmd_vel_topic),
            ("drive.ros2.odom_topic", &self.odom_topic),
        ] {
            if let Some(why) = vs_ros2::topic_problem(topic) {
                return Err(InvalidKey::new(key, why));
            }
        }
        Ok(())
    }
}
