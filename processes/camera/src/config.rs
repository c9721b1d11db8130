//! `[camera]` of the deployment file.

use serde::{Deserialize, Serialize};
use vs_deployment::{check_range, IceoryxConfig, InvalidKey, SceneConfig, Validate};

/// Where images come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraBackend {
    /// Rendered from the simulated drive's true pose.
    Sim,
}

/// `[camera]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image source. Default `sim`.
    pub backend: CameraBackend,
    /// Frame rate, Hz. Default 30 (the paper's Kinect).
    pub rate_hz: f64,
    /// Standard deviation of Gaussian pixel noise, gray levels. Default 1.
    pub noise_std_gray: f64,
    /// Standard deviation of a Gaussian blur, pixels; 0 disables it. Default 0.
    pub blur_sigma_px: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self { backend: CameraBackend::Sim, rate_hz: 30.0, noise_std_gray: 1.0, blur_sigma_px: 0.0, seed: 1 }
    }
}

impl CameraConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        check_range("camera.rate_hz", self.rate_hz, 0.1, 240.0)?;
        check_range("camera.noise_std_gray", self.noise_std_gray, 0.0, 50.0)?;
        check_range("camera.blur_sigma_px", self.blur_sigma_px, 0.0, 10.0)
    }
}

/// What the camera process reads from the deployment file: the shared sections and
/// `[camera]`; the other processes' sections are theirs to check.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct CameraFile {
    /// `[iceoryx]`.
    #[serde(default)]
    pub iceoryx: IceoryxConfig,
    /// `[scene]`.
    #[serde(default)]
    pub scene: SceneConfig,
    /// `[camera]`.
    #[serde(default)]
    pub camera: CameraConfig,
}

impl Validate for CameraFile {
    fn validate(&self) -> Result<(), InvalidKey> {
        self.scene.validate()?;
        self.camera.validate()
    }
}
