//! `[camera]` of the deployment file.

use crate::ros2::Ros2CameraConfig;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use vs_deployment::{check_range, InvalidKey, ProcessFile, SceneConfig, Section};

/// Where images come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraBackend {
    /// Rendered from the simulated drive's true pose.
    Sim,
    /// A V4L2 camera through OpenCV's `VideoCapture` (`[camera.device]`).
    Device,
    /// A video file or a folder of images (`[camera.file]`).
    File,
    /// A ROS 2 camera: `sensor_msgs/Image` or `CompressedImage`, and `CameraInfo`
    /// (`[camera.ros2]`).
    Ros2,
}

/// When the `file` backend sends the next frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilePace {
    /// At the video's own frame rate (`camera.rate_hz` for a folder of images).
    Source,
    /// As fast as the pipeline takes it: the next frame once vision has published the
    /// measurement of this one (or after `camera.file.vision_timeout_ms`).
    Fastest,
}

/// What the `file` backend does after the last frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AtEnd {
    /// Send nothing more: vision then reports "no frame" and control holds the robot.
    Stop,
    /// Start again from the first frame (vision's tracking restarts on the jump).
    Loop,
    /// Keep sending the last frame, as a camera looking at a still scene: a recording
    /// that ends at the goal then lets the controller settle however late it gets there.
    Hold,
}

/// `[camera.device]`: a V4L2 camera. The image size asked for is `[scene] camera`'s
/// `width_px` x `height_px`, and the rate `camera.rate_hz`; a device that cannot
/// deliver them is an error at start-up, not a silently different image.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeviceConfig {
    /// A device path (`/dev/video0`) or an index (`0`). Default `/dev/video0`.
    pub path: String,
    /// A four-character pixel format to ask for (`MJPG`, `YUYV`); the driver's choice
    /// if unset.
    pub fourcc: Option<String>,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            path: "/dev/video0".into(),
            fourcc: None,
        }
    }
}

/// `[camera.file]`: recorded images.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FileConfig {
    /// A video file (anything OpenCV's `VideoCapture` opens), a folder (every image in
    /// it, by name), or a folder and a file-name pattern with one `*`
    /// (`data/left*.jpg`). Required by the `file` backend.
    pub path: Option<PathBuf>,
    /// Default `source`.
    pub pace: FilePace,
    /// Default `stop`.
    pub at_end: AtEnd,
    /// With `pace = "fastest"`: send the next frame anyway after this long without
    /// vision's measurement, ms. Default 2000.
    pub vision_timeout_ms: u64,
}

impl Default for FileConfig {
    fn default() -> Self {
        Self {
            path: None,
            pace: FilePace::Source,
            at_end: AtEnd::Stop,
            vision_timeout_ms: 2000,
        }
    }
}

/// `[camera]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image source. Default `sim`.
    pub backend: CameraBackend,
    /// Frame rate, Hz: the rendering rate (`sim`), the rate asked of the device
    /// (`device`), the rate of a folder of images (`file`). Default 30 (the paper's
    /// Kinect).
    pub rate_hz: f64,
    /// `sim`: standard deviation of Gaussian pixel noise, gray levels. Default 1.
    pub noise_std_gray: f64,
    /// `sim`: standard deviation of a Gaussian blur, pixels; 0 disables it. Default 0.
    pub blur_sigma_px: f64,
    /// `sim`: seed of the noise.
    pub seed: u64,
    /// `sim`: render only from a drive pose at most this old, ms (by its publish
    /// stamp, on this host's clock); past it send nothing until a fresh one arrives
    /// ([`crate::pose_age`]). Default 100: ten of the simulated drive's states (100
    /// Hz), three frames at 30 Hz.
    pub pose_max_age_ms: u64,
    /// `sim`: also write every rendered frame to this video with OpenCV's
    /// `VideoWriter` (Motion-JPEG in AVI), for the `file` backend to replay.
    pub video_out: Option<PathBuf>,
    /// `[camera.device]`.
    pub device: DeviceConfig,
    /// `[camera.file]`.
    pub file: FileConfig,
    /// `[camera.ros2]`.
    pub ros2: Ros2CameraConfig,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            backend: CameraBackend::Sim,
            rate_hz: 30.0,
            noise_std_gray: 1.0,
            blur_sigma_px: 0.0,
            seed: 1,
            pose_max_age_ms: 100,
            video_out: None,
            device: DeviceConfig::default(),
            file: FileConfig::default(),
            ros2: Ros2CameraConfig::default(),
        }
    }
}

impl CameraConfig {
    /// Checks the ranges and that the chosen backend has what it needs.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        check_range("camera.rate_hz", self.rate_hz, 0.1, 240.0)?;
        check_range("camera.noise_std_gray", self.noise_std_gray, 0.0, 50.0)?;
        check_range("camera.blur_sigma_px", self.blur_sigma_px, 0.0, 10.0)?;
        check_range(
            "camera.pose_max_age_ms",
            self.pose_max_age_ms as f64,
            1.0,
            60_000.0,
        )?;
        check_range(
            "camera.file.vision_timeout_ms",
            self.file.vision_timeout_ms as f64,
            1.0,
            600_000.0,
        )?;
        if self.video_out.is_some() && self.backend != CameraBackend::Sim {
            return Err(InvalidKey::new(
                "camera.video_out",
                "only the sim backend writes a video",
            ));
        }
        match self.backend {
            CameraBackend::Sim => Ok(()),
            CameraBackend::Ros2 => self.ros2.validate(),
            CameraBackend::Device => {
                if self.device.path.trim().is_empty() {
                    return Err(InvalidKey::new(
                        "camera.device.path",
                        "must name a device (/dev/video0) or an index (0)",
                    ));
                }
                match &self.device.fourcc {
                    Some(f) if f.len() != 4 || !f.is_ascii() => Err(InvalidKey::new(
                        "camera.device.fourcc",
                        format!("must be four ASCII characters, got {f:?}"),
                    )),
                    _ => Ok(()),
                }
            }
            CameraBackend::File => match &self.file.path {
                None => Err(InvalidKey::new(
                    "camera.file.path",
                    "the file backend needs a video, a folder or a pattern",
                )),
                Some(p) if p.to_string_lossy().matches('*').count() > 1 => Err(InvalidKey::new(
                    "camera.file.path",
                    "a pattern takes one `*`",
                )),
                Some(_) => Ok(()),
            },
        }
    }
}

/// The `camera` process's view of the deployment file: `[iceoryx]`, `[scene]` and
/// `[camera]`.
pub type CameraFile = ProcessFile<CameraConfig>;

impl Section for CameraConfig {
    const KEY: &'static str = "camera";
    fn validate_in(&self, _scene: &SceneConfig) -> Result<(), InvalidKey> {
        self.validate()
    }
}
