//! The controller's output: a unicycle velocity command.

use serde::{Deserialize, Serialize};

/// Linear and angular velocity of the robot: the paper's `(v_1, v_2)`, or `(nu_1, nu_2)`
/// in eq. (31).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity along the heading, m/s (`v_1`).
    pub v_m_s: f64,
    /// Angular velocity, rad/s, counter-clockwise positive (`v_2`).
    pub omega_rad_s: f64,
}

impl Twist {
    /// The zero command: the robot stands still.
    pub const ZERO: Self = Self {
        v_m_s: 0.0,
        omega_rad_s: 0.0,
    };

    /// A command from its two components.
    pub const fn new(v_m_s: f64, omega_rad_s: f64) -> Self {
        Self { v_m_s, omega_rad_s }
    }

    /// Whether both components are finite numbers.
    pub fn is_finite(&self) -> bool {
        self.v_m_s.is_finite() && self.omega_rad_s.is_finite()
    }
}
