//! `geometry_msgs`: `Vector3`, `Twist`, `TwistStamped`, `Point`, `Quaternion`, `Pose`.

use super::{ros_message, Header};
use serde::{Deserialize, Serialize};

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Twist`: linear velocity (m/s) and angular velocity (rad/s) in the
/// base's frame. A differential drive reads `linear.x` and `angular.z` only.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}
ros_message!(Twist, "geometry_msgs", "Twist");

impl Twist {
    /// A unicycle's forward speed `v_m_s` and turn rate `omega_rad_s`.
    pub fn unicycle(v_m_s: f64, omega_rad_s: f64) -> Self {
        Self {
            linear: Vector3 {
                x: v_m_s,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: omega_rad_s,
                ..Vector3::default()
            },
        }
    }
}

/// `geometry_msgs/TwistStamped`: what Jazzy's `diff_drive_controller`, Clearpath's
/// bases and Nav2 take on `cmd_vel`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The command.
    pub twist: Twist,
}
ros_message!(TwistStamped, "geometry_msgs", "TwistStamped");

/// `geometry_msgs/Point`, m.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    /// The identity (the `.msg` file's default `w = 1`).
    fn default() -> Self {
        Self::from_yaw(0.0)
    }
}

impl Quaternion {
    /// A rotation by `yaw_rad` about z.
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// The rotation about z, rad in `(-pi, pi]`: the yaw of a ZYX decomposition,
    /// exact for a planar base and the heading of any other.
    pub fn yaw_rad(&self) -> f64 {
        let (x, y, z, w) = (self.x, self.y, self.z, self.w);
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_yaw_survives_the_quaternion() {
        for yaw in [-3.1, -1.0, 0.0, 0.5, 2.0, 3.1] {
            let back = Quaternion::from_yaw(yaw).yaw_rad();
            assert!((back - yaw).abs() < 1e-12, "{yaw} -> {back}");
        }
    }
}
