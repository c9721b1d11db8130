//! `[camera.ros2]`: a ROS 2 camera (`sensor_msgs/Image` or `CompressedImage`, with
//! `CameraInfo`).

use serde::{Deserialize, Serialize};
use vs_deployment::{check_range, InvalidKey};
use vs_ros2::ParticipantConfig;

/// Which of a camera's `image_transport` topics to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImageTransport {
    /// `sensor_msgs/Image` on `image_topic` (`rgb8`, `bgr8`, `mono8`).
    Raw,
    /// `sensor_msgs/CompressedImage` on `<image_topic>/compressed` (JPEG, PNG).
    Compressed,
}

/// `[camera.ros2]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2CameraConfig {
    /// The DDS domain; unset: `ROS_DOMAIN_ID`, else 0.
    pub domain_id: Option<u16>,
    /// Addresses of the interfaces to use; empty: all.
    pub interfaces: Vec<std::net::IpAddr>,
    /// The node's namespace. Default `/`.
    pub namespace: String,
    /// The node's name. Default `vservo_camera`.
    pub node_name: String,
    /// The raw image topic; the compressed one is `<image_topic>/compressed`.
    /// Default `/camera/image_raw`.
    pub image_topic: String,
    /// Default `raw`.
    pub transport: ImageTransport,
    /// The calibration topic (`sensor_msgs/CameraInfo`), checked against the
    /// deployment's calibration; empty: none is read. Default `/camera/camera_info`.
    pub camera_info_topic: String,
    /// Keep-last depth of the best-effort QoS. Default 2: only the newest frame
    /// matters, older ones are superseded.
    pub qos_depth: usize,
}

impl Default for Ros2CameraConfig {
    fn default() -> Self {
        Self {
            domain_id: None,
            interfaces: vec![],
            namespace: "/".into(),
            node_name: "vservo_camera".into(),
            image_topic: "/camera/image_raw".into(),
            transport: ImageTransport::Raw,
            camera_info_topic: "/camera/camera_info".into(),
            qos_depth: 2,
        }
    }
}

impl Ros2CameraConfig {
    /// The participant's part.
    pub fn participant(&self) -> ParticipantConfig {
        ParticipantConfig {
            domain_id: self.domain_id,
            interfaces: self.interfaces.clone(),
        }
    }

    /// The topic the images come on.
    pub fn subscribed_image_topic(&self) -> String {
        match self.transport {
            ImageTransport::Raw => self.image_topic.clone(),
            ImageTransport::Compressed => {
                format!("{}/compressed", self.image_topic.trim_end_matches('/'))
            }
        }
    }

    /// Checks the ranges and the names.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        if let Some(why) = vs_ros2::domain_problem(self.domain_id) {
            return Err(InvalidKey::new("camera.ros2.domain_id", why));
        }
        check_range("camera.ros2.qos_depth", self.qos_depth as f64, 1.0, 100.0)?;
        if let Some(why) = vs_ros2::topic_problem(&self.image_topic) {
            return Err(InvalidKey::new("camera.ros2.image_topic", why));
        }
        if !self.camera_info_topic.is_empty() {
            if let Some(why) = vs_ros2::topic_problem(&self.camera_info_topic) {
                return Err(InvalidKey::new("camera.ros2.camera_info_topic", why));
            }
        }
        Ok(())
    }
}
