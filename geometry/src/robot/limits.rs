//! The robot's velocity and acceleration limits and its actuator dead zone: one
//! description of the base that the controller shapes its commands with, the simulated
//! actuator follows, and the drive enforces.

use serde::{Deserialize, Serialize};

/// Velocity and acceleration limits of the robot, and its actuator dead zone. The
/// controller shapes its commands with these; the simulator's actuator
/// ([`super::ActuatorConfig`]) is the same type, so by default plant and controller agree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// `|v|` limit, m/s. Default 1.0 m/s.
    pub v_max_m_s: f64,
    /// `|omega|` limit, rad/s. Default 2.0 rad/s.
    pub omega_max_rad_s: f64,
    /// `|dv/dt|` limit, m/s^2. Default 1.0 m/s^2.
    pub accel_max_m_s2: f64,
    /// `|domega/dt|` limit, rad/s^2. Default 3.0 rad/s^2.
    pub angular_accel_max_rad_s2: f64,
    /// Linear dead zone of the actuators to pre-compensate, m/s: a non-zero command
    /// is raised by this much. Default 0.005 m/s.
    pub dead_zone_v_m_s: f64,
    /// Angular dead zone to pre-compensate, rad/s. Default 0.01 rad/s.
    pub dead_zone_omega_rad_s: f64,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        Self {
            v_max_m_s: 1.0,
            omega_max_rad_s: 2.0,
            accel_max_m_s2: 1.0,
            angular_accel_max_rad_s2: 3.0,
            dead_zone_v_m_s: 0.005,
            dead_zone_omega_rad_s: 0.01,
        }
    }
}
