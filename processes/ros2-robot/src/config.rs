//! `[ros2_robot]` of the deployment file: the simulated robot's ROS 2 names and its
//! base and camera.

use serde::{Deserialize, Serialize};
use vs_deployment::{check_range, InvalidKey, ProcessFile, SceneConfig, Section};
use vs_geometry::LimitsConfig;
use vs_ros2::ParticipantConfig;

/// How the camera's images go out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImageOut {
    /// `sensor_msgs/Image`, `rgb8`, on `image_topic`.
    Rgb8,
    /// `sensor_msgs/Image`, `mono8`, on `image_topic`.
    Mono8,
    /// `sensor_msgs/CompressedImage`, PNG (lossless), on `<image_topic>/compressed`.
    Png,
    /// `sensor_msgs/CompressedImage`, JPEG, on `<image_topic>/compressed`.
    Jpeg,
}

/// `[ros2_robot]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2RobotConfig {
    /// The DDS domain; unset: `ROS_DOMAIN_ID`, else 0.
    pub domain_id: Option<u16>,
    /// Addresses of the interfaces to use; empty: all.
    pub interfaces: Vec<std::net::IpAddr>,
    /// The node's namespace. Default `/`.
    pub namespace: String,
    /// The node's name. Default `vservo_sim_robot`.
    pub node_name: String,
    /// The command topic. Default `/cmd_vel`.
    pub cmd_vel_topic: String,
    /// Takes `TwistStamped` (as Jazzy's `diff_drive_controller`) rather than `Twist`.
    /// Default `true`.
    pub stamped: bool,
    /// The odometry topic. Default `/odom`.
    pub odom_topic: String,
    /// The camera's raw image topic. Default `/camera/image_raw`.
    pub image_topic: String,
    /// The calibration topic. Default `/camera/camera_info`.
    pub camera_info_topic: String,
    /// Default `rgb8`.
    pub image_out: ImageOut,
    /// JPEG quality, 1-100. Default 95.
    pub jpeg_quality: i32,
    /// Camera frames per second. Default 30.
    pub camera_rate_hz: f64,
    /// Odometry messages per second. Default 50.
    pub odom_rate_hz: f64,
    /// Physics steps per second. Default 200.
    pub physics_rate_hz: f64,
    /// A command older than this stops the base, as `diff_drive_controller`'s
    /// `cmd_vel_timeout`. Default 500 ms.
    pub cmd_timeout_ms: u64,
    /// Standard deviation of the camera's Gaussian pixel noise, gray levels.
    /// Default 1.
    pub noise_std_gray: f64,
    /// Seed of the noise. Default 1.
    pub seed: u64,
    /// The base's acceleration and velocity limits and dead zone.
    pub limits: LimitsConfig,
}

impl Default for Ros2RobotConfig {
    fn default() -> Self {
        Self {
            domain_id: None,
            interfaces: vec![],
            namespace: "/".into(),
            node_name: "vservo_sim_robot".into(),
            cmd_vel_topic: "/cmd_vel".into(),
            stamped: true,
            odom_topic: "/odom".into(),
            image_topic: "/camera/image_raw".into(),
            camera_info_topic: "/camera/camera_info".into(),
            image_out: ImageOut::Rgb8,
            jpeg_quality: 95,
            camera_rate_hz: 30.0,
            odom_rate_hz: 50.0,
            physics_rate_hz: 200.0,
            cmd_timeout_ms: 500,
            noise_std_gray: 1.0,
            seed: 1,
            limits: LimitsConfig::default(),
        }
    }
}

impl Ros2RobotConfig {
    /// The participant's part.
    pub fn participant(&self) -> ParticipantConfig {
        ParticipantConfig {
            domain_id: self.domain_id,
            interfaces: self.interfaces.clone(),
        }
    }

    /// The topic the images go out on.
    pub fn published_image_topic(&self) -> String {
        match self.image_out {
            ImageOut::Rgb8 | ImageOut::Mono8 => self.image_topic.clone(),
            ImageOut::Png | ImageOut::Jpeg => {
                format!("{}/compressed", self.image_topic.trim_end_matches('/'))
            }
        }
    }
}

/// The `ros2-robot` process's view of the deployment file.
pub type Ros2RobotFile = ProcessFile<Ros2RobotConfig>;

impl Section for Ros2RobotConfig {
    const KEY: &'static str = "ros2_robot";
    fn validate_in(&self, _scene: &SceneConfig) -> Result<(), InvalidKey> {
        if let Some(why) = vs_ros2::domain_problem(self.domain_id) {
            return Err(InvalidKey::new("ros2_robot.domain_id", why));
        }
        check_range(
            "ros2_robot.jpeg_quality",
            f64::from(self.jpeg_quality),
            1.0,
            100.0,
        )?;
        check_range("ros2_robot.camera_rate_hz", self.camera_rate_hz, 0.1, 120.0)?;
        check_range("ros2_robot.odom_rate_hz", self.odom_rate_hz, 1.0, 1000.0)?;
        check_range(
            "ros2_robot.physics_rate_hz",
            self.physics_rate_hz,
            10.0,
            2000.0,
        )?;
        check_range(
            "ros2_robot.cmd_timeout_ms",
            self.cmd_timeout_ms as f64,
            10.0,
            10_000.0,
        )?;
        check_range("ros2_robot.noise_std_gray", self.noise_std_gray, 0.0, 50.0)?;
        for (key, topic) in [
            ("ros2_robot.cmd_vel_topic", &self.cmd_vel_topic),
            ("ros2_robot.odom_topic", &self.odom_topic),
            ("ros2_robot.image_topic", &self.image_topic),
            ("ros2_robot.camera_info_topic", &self.camera_info_topic),
        ] {
            if let Some(why) = vs_ros2::topic_problem(topic) {
                return Err(InvalidKey::new(key, why));
            }
        }
        Ok(())
    }
}
