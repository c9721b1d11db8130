//! Planar robot pose and angle helpers.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Robot pose on the floor: position in metres, heading in radians from the world `x`
/// axis (counter-clockwise positive). The camera centre coincides with `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    /// World `x`, metres.
    pub x_m: f64,
    /// World `y`, metres.
    pub y_m: f64,
    /// Heading, radians.
    pub theta_rad: f64,
}

/// The desired configuration `r_d = (0, 0, pi/2)` of the paper's Fig. 4.
pub const DESIRED_POSE: Pose2 = Pose2 {
    x_m: 0.0,
    y_m: 0.0,
    theta_rad: PI / 2.0,
};

impl Pose2 {
    /// A pose from its three coordinates.
    pub const fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Self {
        Self {
            x_m,
            y_m,
            theta_rad,
        }
    }

    /// Distance from the origin (the desired camera centre), the paper's `d`.
    pub fn distance_to_origin_m(&self) -> f64 {
        self.x_m.hypot(self.y_m)
    }

    /// Bearing of this pose seen from the origin, the paper's `phi = atan2(y, x)`.
    pub fn bearing_from_origin_rad(&self) -> f64 {
        self.y_m.atan2(self.x_m)
    }

    /// Camera centre in the world, metres (on the floor plane, `z = 0`).
    pub fn camera_centre(&self) -> Point3<f64> {
        Point3::new(self.x_m, self.y_m, 0.0)
    }

    /// Expresses a world point in this camera's OpenCV frame (`x` right, `y` down,
    /// `z` forward): `camera_from_world * p`.
    pub fn camera_from_world(&self, p: &Point3<f64>) -> Vector3<f64> {
        let (s, c) = self.theta_rad.sin_cos();
        let dx = p.x - self.x_m;
        let dy = p.y - self.y_m;
        // forward = (c, s, 0); right = (s, -c, 0); down = (0, 0, -1).
        Vector3::new(s * dx - c * dy, -p.z, c * dx + s * dy)
    }

    /// The heading error `theta - pi/2` wrapped to `(-pi, pi]`: the rotation about the
    /// vertical axis between the desired and current views (what Remark 1 recovers
    /// from a homography).
    pub fn heading_error_rad(&self) -> f64 {
        wrap_angle(self.theta_rad - DESIRED_POSE.theta_rad)
    }

    /// `self` followed by `local`, a motion in `self`'s frame (SE(2) composition).
    pub fn compose(&self, local: &Pose2) -> Pose2 {
        let (s, c) = self.theta_rad.sin_cos();
        Pose2::new(
            self.x_m + c * local.x_m - s * local.y_m,
            self.y_m + s * local.x_m + c * local.y_m,
            wrap_angle(self.theta_rad + local.theta_rad),
        )
    }

    /// `other` seen from `self`: the motion `m` with `self.compose(&m) == other`.
    pub fn relative(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta_rad.sin_cos();
        let (dx, dy) = (other.x_m - self.x_m, other.y_m - self.y_m);
        Pose2::new(
            c * dx + s * dy,
            -s * dx + c * dy,
            wrap_angle(other.theta_rad - self.theta_rad),
        )
    }
}

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap_angle(a_rad: f64) -> f64 {
    let w = (a_rad + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Parses `X,Y,THETA` (metres, metres, radians) as the command lines take a pose;
/// THETA may carry a `pi` suffix (`0.3pi`). Every component must be finite.
pub fn parse_pose(s: &str) -> Result<Pose2, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, theta] = parts.as_slice() else {
        return Err(format!("expected X,Y,THETA, got `{s}`"));
    };
    let num = |name: &str, v: &str| -> Result<f64, String> {
        let (body, scale) = match v.strip_suffix("pi") {
            Some(b) if name == "THETA" => {
                (if b.is_empty() { "1" } else { b }, std::f64::consts::PI)
            }
            _ => (v, 1.0),
        };
        let x: f64 = body
            .parse()
            .map_err(|_| format!("{name} is not a number: `{v}`"))?;
        if !x.is_finite() {
            return Err(format!("{name} must be finite: `{v}`"));
        }
        Ok(x * scale)
    };
    Ok(Pose2::new(num("X", x)?, num("Y", y)?, num("THETA", theta)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn relative_undoes_compose() {
        let a = Pose2::new(1.0, -2.0, 2.5);
        let b = Pose2::new(-0.5, 0.7, -2.9);
        let m = a.relative(&b);
        let back = a.compose(&m);
        assert_abs_diff_eq!(back.x_m, b.x_m, epsilon = 1e-12);
        assert_abs_diff_eq!(back.y_m, b.y_m, epsilon = 1e-12);
        assert_abs_diff_eq!(
            wrap_angle(back.theta_rad - b.theta_rad),
            0.0,
            epsilon = 1e-12
        );
    }

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert_abs_diff_eq!(wrap_angle(3.0 * PI), PI, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_angle(-PI), PI, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_angle(0.1 - 4.0 * PI), 0.1, epsilon = 1e-12);
    }

    #[test]
    fn camera_frame_puts_the_heading_on_the_optical_axis() {
        let pose = Pose2::new(1.0, 2.0, 0.3);
        let ahead = Point3::new(1.0 + 0.3f64.cos(), 2.0 + 0.3f64.sin(), 0.0);
        let p = pose.camera_from_world(&ahead);
        assert_abs_diff_eq!(p, Vector3::new(0.0, 0.0, 1.0), epsilon = 1e-12);
        // A point to the robot's right has positive camera x (image u to the right).
        let right = Point3::new(1.0 + 0.3f64.sin(), 2.0 - 0.3f64.cos(), 0.0);
        assert!(pose.camera_from_world(&right).x > 0.99);
    }
}
