//! The tuned laws: the same outputs as eqs. (7), (30) (Remark 3(ii)) and (32), with the
//! gains replaced by a braking curve, so that no step waits on an exponential tail.
//!
//! Why (measured on the reproduction from `(1, 1, 0.3 pi)`, 61 s with the paper's
//! gains): step 1 is an exponential with `g_x = 30` (5 s); Remark 3(ii)'s rotation with
//! `g_1 = 0.6` spends 11.6 s, most of it below 0.01 rad/s; step 3's `g_t = 1000` with
//! the scene 15-19 m out converges at about 0.09/s (39 s). Each law here is a
//! departure from the paper in its gains only: it vanishes exactly where the paper's
//! law does, and on the same measured output.
//!
//! Units: epipoles in metres on the metric image plane (focal distance `f`), angles in
//! radians, distances in metres.

use serde::{Deserialize, Serialize};
use vs_geometry::Epipoles;
use vs_geometry::FeatureError;
use vs_geometry::Twist;

/// The rate that brings an error to rest at zero as fast as a rate and a deceleration
/// limit allow: `min(rate_max, sqrt(2 decel |e|), gain |e|)`, with the sign of `e`.
///
/// `sqrt(2 decel |e|)` is the speed from which a constant deceleration `decel` stops
/// exactly at zero: the error reaches zero in finite time (a finite-time law of
/// exponent 1/2, like eq. 26's `|e|^(beta/gamma)`). Its gain is unbounded at zero, which
/// a sampled loop cannot follow, so below `e = 2 decel / gain^2` it becomes linear
/// with the bounded `gain` (a boundary layer, as [`crate::laws::signed_power`] has).
/// At the switch the linear law decelerates at `2 decel`, so `decel` should be at most
/// half the actuator's limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BrakingCurve {
    /// Largest rate, in the error's unit per second.
    pub rate_max: f64,
    /// Deceleration the curve plans with, in the error's unit per second squared.
    pub decel: f64,
    /// Gain of the linear layer near zero, 1/s.
    pub gain_per_s: f64,
}

impl BrakingCurve {
    /// The rate for error `e`, with the sign of `e` (the caller negates it to reduce
    /// the error). Zero for a non-finite error.
    pub fn rate(&self, e: f64) -> f64 {
        if !e.is_finite() {
            return 0.0;
        }
        let m = e.abs();
        let r = self
            .rate_max
            .min((2.0 * self.decel * m).sqrt())
            .min(self.gain_per_s * m);
        r.copysign(e)
    }
}

/// The heading error `theta - pi/2`, radians, that the epipoles encode:
/// `atan(e_au / f) - atan(e_du / f)`.
///
/// With `phi` the bearing of the robot from the goal, `e_au = f tan(theta - phi)` and
/// `e_du = f x / y = f tan(pi/2 - phi)` (eqs. 3-4), so the difference of the two
/// bearings is `theta - pi/2` wherever both epipoles are finite. It vanishes exactly
/// where eq. (7)'s output `e_du - e_au` does, and is that output's angle: a rotation
/// law on it has a rate in rad/s that does not depend on where the robot stands.
pub fn heading_error_rad(e: &Epipoles, f_m: f64) -> f64 {
    (e.e_au_m / f_m).atan() - (e.e_du_m / f_m).atan()
}

/// Step 1, tuned: `v = 0`, `omega = -curve(theta - pi/2)` with the heading error of
/// [`heading_error_rad`]. Eq. (7) with its gain `g_x` replaced by the braking curve:
/// it turns at up to the rate limit and stops at `e_du = e_au` instead of decaying
/// towards it at `g_x f / cos^2` (5 s to the 2e-5 m tolerance with `g_x = 30`).
pub fn step_one_braking(e: &Epipoles, curve: &BrakingCurve, f_m: f64) -> Twist {
    Twist::new(0.0, -curve.rate(heading_error_rad(e, f_m)))
}

/// Remark 3(ii), tuned: on the desired axis (`e_du = 0`) the heading error is
/// `atan(e_au / f)`; `v = 0`, `omega = -curve(atan(e_au / f))`. The paper's
/// `de_au/dt = -g_1 e_au` with `g_1 = 0.6` is an exponential that spends most of its
/// 11.6 s below 0.01 rad/s.
pub fn align_rotation_braking(e: &Epipoles, curve: &BrakingCurve, f_m: f64) -> Twist {
    Twist::new(0.0, -curve.rate((e.e_au_m / f_m).atan()))
}

/// Step 3's output `D` as a depth-free ratio: `1 - 1 / sqrt(1 + D / sum ||p_d||^2)`.
///
/// For features at one depth `Z` ahead of the goal and the robot `y` ahead of it on
/// the axis, every image coordinate scales by `Z / (Z - y)`, so
/// `1 + D / sum ||p_d||^2 = (Z / (Z - y))^2` and the ratio is exactly `y / Z`: linear
/// in the distance to the goal, where `D` itself is quadratic. Zero exactly where `D`
/// is. `D / sum ||p_d||^2 <= -1` (all current features at one point) gives `-inf`;
/// the caller treats a non-finite value as no measurement.
pub fn depth_ratio(fe: &FeatureError) -> f64 {
    if !(fe.desired_norm_sq_m2 > 0.0) {
        return f64::NAN;
    }
    let r = 1.0 + fe.d_m2 / fe.desired_norm_sq_m2;
    if r <= 0.0 {
        return f64::NEG_INFINITY;
    }
    1.0 - 1.0 / r.sqrt()
}

/// Step 3, tuned: `v = -curve(y_hat) - k_i integral(y_hat)`, `omega = 0`, where
/// `y_hat = scale_m * depth_ratio(D)` is the distance to the goal that the feature
/// error gives once [`depth_ratio`] is scaled by the scene depth.
///
/// Eq. (32) is `v = -g_t D - g_i integral(D)`: the same PI structure on the same
/// output, with `D` first made linear in the distance ([`depth_ratio`]) and scaled to
/// metres. The scale is measured, not assumed: step 3 starts where step 2's adaptive
/// estimate (Remark 4) gives the distance `d_hat`, so `scale_m = d_hat / depth_ratio`
/// at the handover. With it the convergence rate no longer depends on the scene's depth
/// (`g_t = 1000` gives 0.09/s with the scene 15-19 m out, 0.3/s at 5 m).
pub fn approach_braking(
    y_hat_m: f64,
    integral_m_s: f64,
    curve: &BrakingCurve,
    integral_gain_per_s2: f64,
) -> Twist {
    Twist::new(
        -curve.rate(y_hat_m) - integral_gain_per_s2 * integral_m_s,
        0.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use vs_geometry::{epipoles, Pose2};

    const F: f64 = 0.04;

    #[test]
    fn the_braking_curve_is_continuous_odd_and_bounded() {
        let c = BrakingCurve {
            rate_max: 2.0,
            decel: 1.5,
            gain_per_s: 10.0,
        };
        let switch = 2.0 * c.decel / (c.gain_per_s * c.gain_per_s);
        assert_relative_eq!(
            c.rate(switch * (1.0 - 1e-9)),
            c.rate(switch),
            max_relative = 1e-6
        );
        assert_eq!(c.rate(-0.3), -c.rate(0.3));
        assert_eq!(c.rate(100.0), 2.0);
        assert_eq!(c.rate(0.0), 0.0);
        assert_eq!(c.rate(f64::NAN), 0.0);
    }

    #[test]
    fn the_epipoles_give_the_heading_error_wherever_they_are_finite() {
        for (x, y, theta_deg) in [
            (2.0, 1.0, 54.0),
            (1.0, 1.0, 120.0),
            (-2.0, 4.0, 80.0),
            (0.5, -3.0, 95.0),
        ] {
            let pose = Pose2::new(x, y, f64::to_radians(theta_deg));
            let e = epipoles::closed_form(&pose, F).unwrap();
            assert_relative_eq!(
                heading_error_rad(&e, F),
                pose.heading_error_rad(),
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn the_depth_ratio_is_the_distance_over_the_depth_for_one_depth() {
        // Features at depth Z seen from y ahead on the axis: coordinates scale by
        // Z / (Z - y).
        let (z, y) = (17.0, 3.2);
        let desired: Vec<[f64; 2]> = vec![[0.01, 0.0], [-0.02, 0.005], [0.0, -0.01]];
        let s = z / (z - y);
        let current: Vec<[f64; 2]> = desired.iter().map(|p| [p[0] * s, p[1] * s]).collect();
        let fe = FeatureError::from_points(&current, &desired, vs_geometry::FeatureNorm::Centred)
            .unwrap();
        assert_relative_eq!(depth_ratio(&fe), y / z, epsilon = 1e-12);
        let collapsed = FeatureError {
            d_m2: -1.0,
            desired_norm_sq_m2: 1.0,
        };
        assert_eq!(depth_ratio(&collapsed), f64::NEG_INFINITY);
    }

    #[test]
    fn the_tuned_laws_turn_and_back_the_way_the_papers_do() {
        let c = BrakingCurve {
            rate_max: 2.0,
            decel: 1.5,
            gain_per_s: 10.0,
        };
        let pose = Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
        let e = epipoles::closed_form(&pose, F).unwrap();
        let paper = crate::laws::step_one_orientation(&e, 30.0);
        let tuned = step_one_braking(&e, &c, F);
        assert!(tuned.omega_rad_s * paper.omega_rad_s > 0.0 && tuned.v_m_s == 0.0);
        let paper3 = crate::laws::approach(1e-4, 0.0, 1000.0, 10.0);
        let tuned3 = approach_braking(
            0.5,
            0.0,
            &BrakingCurve {
                rate_max: 1.0,
                decel: 0.5,
                gain_per_s: 3.0,
            },
            0.5,
        );
        assert!(tuned3.v_m_s * paper3.v_m_s > 0.0);
    }
}
