//! Differential-drive kinematics: a unicycle command to wheel speeds, and encoder
//! counts back to odometry.

use serde::{Deserialize, Serialize};
use vs_geometry::Pose2;
use vs_geometry::Twist;

/// The base's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiffDrive {
    /// Wheel radius, metres.
    pub wheel_radius_m: f64,
    /// Distance between the wheels' contact points, metres.
    pub track_width_m: f64,
    /// Encoder counts per wheel revolution.
    pub ticks_per_revolution: f64,
}

impl DiffDrive {
    /// Wheel angular speeds `(left, right)`, rad/s, for `(v, omega)`:
    /// `(v -+ omega b / 2) / r`.
    pub fn wheel_speeds_rad_s(&self, t: Twist) -> (f64, f64) {
        let half = t.omega_rad_s * self.track_width_m / 2.0;
        (
            (t.v_m_s - half) / self.wheel_radius_m,
            (t.v_m_s + half) / self.wheel_radius_m,
        )
    }

    /// Distance a wheel rolled for `ticks` counts, metres.
    pub fn ticks_to_m(&self, ticks: i64) -> f64 {
        ticks as f64 * 2.0 * std::f64::consts::PI * self.wheel_radius_m / self.ticks_per_revolution
    }

    /// The pose after the wheels rolled `left_m` and `right_m` from `pose`, along the
    /// arc they describe (exact for constant wheel speeds over the interval).
    pub fn integrate(&self, pose: &Pose2, left_m: f64, right_m: f64) -> Pose2 {
        let ds = (left_m + right_m) / 2.0;
        let dtheta = (right_m - left_m) / self.track_width_m;
        let (x, y, th) = (pose.x_m, pose.y_m, pose.theta_rad);
        if dtheta.abs() < 1e-9 {
            let mid = th + dtheta / 2.0;
            return Pose2::new(x + ds * mid.cos(), y + ds * mid.sin(), th + dtheta);
        }
        let radius = ds / dtheta;
        Pose2::new(
            x + radius * ((th + dtheta).sin() - th.sin()),
            y - radius * ((th + dtheta).cos() - th.cos()),
            th + dtheta,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    const BASE: DiffDrive = DiffDrive {
        wheel_radius_m: 0.05,
        track_width_m: 0.3,
        ticks_per_revolution: 4096.0,
    };

    #[test]
    fn wheel_speeds_and_odometry_agree_with_the_unicycle() {
        let t = Twist::new(0.4, 0.8);
        let (l, r) = BASE.wheel_speeds_rad_s(t);
        assert_abs_diff_eq!((l + r) / 2.0 * 0.05, 0.4, epsilon = 1e-12);
        assert_abs_diff_eq!((r - l) * 0.05 / 0.3, 0.8, epsilon = 1e-12);
        // One second at constant speeds: the arc of the unicycle.
        let p = BASE.integrate(&Pose2::new(1.0, 2.0, 0.3), l * 0.05, r * 0.05);
        let exact = vs_geometry::unicycle::step(&Pose2::new(1.0, 2.0, 0.3), 0.4, 0.8, 1.0);
        assert_abs_diff_eq!(p.x_m, exact.x_m, epsilon = 1e-9);
        assert_abs_diff_eq!(p.y_m, exact.y_m, epsilon = 1e-9);
        assert_abs_diff_eq!(p.theta_rad, exact.theta_rad, epsilon = 1e-12);
        assert_abs_diff_eq!(
            BASE.ticks_to_m(4096),
            2.0 * std::f64::consts::PI * 0.05,
            epsilon = 1e-12
        );
    }
}
