//! `[drive]` of the deployment file.

use serde::{Deserialize, Serialize};
use vs_deployment::{check_range, InvalidKey, ProcessFile, SceneConfig, Section};
use vs_geometry::LimitsConfig;

/// Which base the drive controls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveBackend {
    /// A simulated unicycle.
    Sim,
    /// A motor-controller board on a serial port (`[drive.serial]`).
    Serial,
    /// A ROS 2 base: `cmd_vel` out, `odom` in (`[drive.ros2]`).
    Ros2,
}

/// `[drive]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveConfig {
    /// Default `sim`.
    pub backend: DriveBackend,
    /// Integration (and command) rate, Hz. Default 1000.
    pub rate_hz: f64,
    /// Stop when no command has arrived for this long, ms. Default 100.
    pub deadline_ms: u64,
    /// Publish the state every N steps. Default 10 (100 Hz).
    pub publish_every: u64,
    /// Hard limits, enforced whatever the commands.
    pub limits: LimitsConfig,
    /// The serial backend's port and base; required with `backend = "serial"`.
    pub serial: Option<crate::serial::SerialConfig>,
    /// The ROS 2 backend's topics and participant (`[drive.ros2]`).
    pub ros2: crate::ros2::Ros2DriveConfig,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            backend: DriveBackend::Sim,
            rate_hz: 1000.0,
            deadline_ms: 100,
            publish_every: 10,
            limits: LimitsConfig::default(),
            serial: None,
            ros2: Default::default(),
        }
    }
}

impl DriveConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        check_range("drive.rate_hz", self.rate_hz, 10.0, 10_000.0)?;
        check_range("drive.deadline_ms", self.deadline_ms as f64, 1.0, 10_000.0)?;
        check_range(
            "drive.publish_every",
            self.publish_every as f64,
            1.0,
            1000.0,
        )?;
        let l = &self.limits;
        for (key, v) in [
            ("drive.limits.v_max_m_s", l.v_max_m_s),
            ("drive.limits.omega_max_rad_s", l.omega_max_rad_s),
            ("drive.limits.accel_max_m_s2", l.accel_max_m_s2),
            (
                "drive.limits.angular_accel_max_rad_s2",
                l.angular_accel_max_rad_s2,
            ),
        ] {
            check_range(key, v, 1e-6, 100.0)?;
        }
        check_range("drive.limits.dead_zone_v_m_s", l.dead_zone_v_m_s, 0.0, 1.0)?;
        check_range(
            "drive.limits.dead_zone_omega_rad_s",
            l.dead_zone_omega_rad_s,
            0.0,
            1.0,
        )?;
        if self.backend == DriveBackend::Ros2 {
            self.ros2.validate(self.deadline_ms)?;
        }
        match (&self.backend, &self.serial) {
            (DriveBackend::Serial, None) => Err(InvalidKey::new(
                "drive.serial",
                "is required with backend = \"serial\"",
            )),
            (_, Some(s)) => {
                check_range(
                    "drive.serial.link.status_timeout_ms",
                    s.link.status_timeout_ms as f64,
                    1.0,
                    10_000.0,
                )?;
                check_range(
                    "drive.serial.link.reconnect_interval_ms",
                    s.link.reconnect_interval_ms as f64,
                    1.0,
                    60_000.0,
                )?;
                check_range(
                    "drive.serial.base.wheel_radius_m",
                    s.base.wheel_radius_m,
                    1e-3,
                    10.0,
                )?;
                check_range(
                    "drive.serial.base.track_width_m",
                    s.base.track_width_m,
                    1e-3,
                    10.0,
                )?;
                check_range(
                    "drive.serial.base.ticks_per_revolution",
                    s.base.ticks_per_revolution,
                    1.0,
                    1e9,
                )
            }
            (DriveBackend::Sim | DriveBackend::Ros2, None) => Ok(()),
        }
    }
}

/// The `drive` process's view of the deployment file: `[iceoryx]`, `[scene]` and
/// `[drive]`.
pub type DriveFile = ProcessFile<DriveConfig>;

impl Section for DriveConfig {
    const KEY: &'static str = "drive";
    fn validate_in(&self, _scene: &SceneConfig) -> Result<(), InvalidKey> {
        self.validate()
    }
}
