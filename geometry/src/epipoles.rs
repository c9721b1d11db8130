//! The two epipoles of the current and desired views, eqs. (3)-(4), in closed form and
//! by projecting the other camera's centre.
//!
//! The epipole of a view is where the baseline meets its image plane, so it is the
//! projection of the *other* camera's centre, whether that centre lies in front of
//! the camera or behind it. Only the horizontal coordinate is non-zero: both centres
//! lie in the floor plane through the optical axes.

use crate::pose::{Pose2, DESIRED_POSE};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The epipoles in metric image-plane units plus the cheirality bit that the
/// controller needs (eq. 18 as corrected: see [`Epipoles::desired_centre_behind`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Epipoles {
    /// `e_au`: epipole in the current (actual) image, metres, eq. (4).
    pub e_au_m: f64,
    /// `e_du`: epipole in the desired image, metres, eq. (3).
    pub e_du_m: f64,
    /// Whether the desired camera centre lies behind the current camera, i.e.
    /// `cos(theta - phi) > 0`.
    ///
    /// Eq. (18) infers the sign of `cos(phi - theta)` as `sign(e_au * e_du)`. That
    /// inference fails whenever `e_du` crosses zero before `e_au` (the usual case in
    /// step 2), so the sign is carried explicitly. A vision front end obtains it from
    /// cheirality of the relative pose, not from the epipoles' signs.
    pub desired_centre_behind: bool,
}

impl Epipoles {
    /// `sign(cos(theta - phi))` as `+1.0` or `-1.0`: the sign eq. (18) needs.
    pub fn cos_sign(&self) -> f64 {
        if self.desired_centre_behind {
            1.0
        } else {
            -1.0
        }
    }
}

/// Why the epipolar geometry of a configuration is undefined (Remark 1's cases).
#[derive(Debug, Clone, Copy, Error, PartialEq)]
pub enum EpipolesUndefined {
    /// The two camera centres coincide: there is no baseline.
    #[error("the camera centres coincide (no baseline)")]
    NoBaseline,
    /// `y = 0`: the current centre lies in the desired image's plane, `e_du` is at
    /// infinity.
    #[error("e_du is at infinity (y = 0)")]
    DesiredAtInfinity,
    /// `phi - theta = +-pi/2`: the desired centre lies in the current image's plane,
    /// `e_au` is at infinity.
    #[error("e_au is at infinity (phi - theta = pi/2)")]
    CurrentAtInfinity,
}

/// Relative size below which a denominator counts as zero (an epipole at infinity).
const AT_INFINITY: f64 = 1e-12;

/// Eqs. (3)-(4) as printed: `e_du = f x / y`, `e_au = f tan(theta - phi)`.
pub fn closed_form(pose: &Pose2, focal_length_m: f64) -> Result<Epipoles, EpipolesUndefined> {
    let d = pose.distance_to_origin_m();
    if d < AT_INFINITY {
        return Err(EpipolesUndefined::NoBaseline);
    }
    if pose.y_m.abs() < AT_INFINITY * d {
        return Err(EpipolesUndefined::DesiredAtInfinity);
    }
    let phi = pose.bearing_from_origin_rad();
    let (sin_a, cos_a) = (pose.theta_rad - phi).sin_cos();
    if cos_a.abs() < AT_INFINITY {
        return Err(EpipolesUndefined::CurrentAtInfinity);
    }
    Ok(Epipoles {
        e_au_m: focal_length_m * sin_a / cos_a,
        e_du_m: focal_length_m * pose.x_m / pose.y_m,
        desired_centre_behind: cos_a > 0.0,
    })
}

/// The epipoles by projecting each camera's centre into the other view: the
/// definition, independent of eqs. (3)-(4).
pub fn by_projection(pose: &Pose2, focal_length_m: f64) -> Result<Epipoles, EpipolesUndefined> {
    let desired_in_current = pose.camera_from_world(&Point3::origin());
    let current_in_desired = DESIRED_POSE.camera_from_world(&pose.camera_centre());
    if desired_in_current.norm() < AT_INFINITY {
        return Err(EpipolesUndefined::NoBaseline);
    }
    if current_in_desired.z.abs() < AT_INFINITY * current_in_desired.norm() {
        return Err(EpipolesUndefined::DesiredAtInfinity);
    }
    if desired_in_current.z.abs() < AT_INFINITY * desired_in_current.norm() {
        return Err(EpipolesUndefined::CurrentAtInfinity);
    }
    Ok(Epipoles {
        e_au_m: focal_length_m * desired_in_current.x / desired_in_current.z,
        e_du_m: focal_length_m * current_in_desired.x / current_in_desired.z,
        desired_centre_behind: desired_in_current.z < 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    const F: f64 = 0.04;

    proptest! {
        /// Eqs. (3)-(4) agree with projecting the other camera's centre, on both sides
        /// of the desired camera and for every heading.
        #[test]
        fn closed_forms_agree_with_projection(
            x in -5.0..5.0f64, y in prop_oneof![-5.0..-0.05f64, 0.05..5.0f64], theta in -PI..PI
        ) {
            let pose = Pose2::new(x, y, theta);
            let (Ok(a), Ok(b)) = (closed_form(&pose, F), by_projection(&pose, F)) else {
                return Ok(()); // both sides agree on undefinedness below
            };
            prop_assume!(a.e_au_m.abs() < 1e3);
            assert_relative_eq!(a.e_au_m, b.e_au_m, epsilon = 1e-9, max_relative = 1e-9);
            assert_relative_eq!(a.e_du_m, b.e_du_m, epsilon = 1e-9, max_relative = 1e-9);
            prop_assert_eq!(a.desired_centre_behind, b.desired_centre_behind);
        }
    }

    #[test]
    fn aligned_orientation_makes_the_epipoles_equal() {
        // After step 1 (theta = pi/2), e_au = f tan(pi/2 - phi) = f x / y = e_du.
        let e = closed_form(&Pose2::new(2.0, 4.0, PI / 2.0), F).unwrap();
        assert_relative_eq!(e.e_au_m, e.e_du_m, epsilon = 1e-15);
        assert!(e.desired_centre_behind);
    }

    #[test]
    fn facing_the_desired_camera_flips_the_cheirality_bit() {
        let e = by_projection(&Pose2::new(1.0, 3.0, -PI / 2.0), F).unwrap();
        assert!(!e.desired_centre_behind);
    }

    #[test]
    fn singular_configurations_are_reported_not_infinite() {
        assert_eq!(
            closed_form(&Pose2::new(1.0, 0.0, PI / 2.0), F),
            Err(EpipolesUndefined::DesiredAtInfinity)
        );
        assert_eq!(
            by_projection(&Pose2::new(1.0, 0.0, PI / 2.0), F),
            Err(EpipolesUndefined::DesiredAtInfinity)
        );
        // r_o3 = (1, 1, 3pi/4) lies on phi - theta = -pi/2: e_au at infinity.
        let r_o3 = Pose2::new(1.0, 1.0, 3.0 * PI / 4.0);
        assert!(
            by_projection(&r_o3, F).is_err()
                || by_projection(&r_o3, F).unwrap().e_au_m.abs() > 1e10
        );
        assert_eq!(
            closed_form(&Pose2::new(0.0, 0.0, 0.0), F),
            Err(EpipolesUndefined::NoBaseline)
        );
    }
}
