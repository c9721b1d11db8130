//! The control laws of the three steps, as pure functions of the measured epipoles and
//! features. Each cites its equation and states where it departs from the paper.
//!
//! Units: epipoles and feature coordinates in metres on the metric image plane
//! (focal distance `f`), distances in metres, velocities in m/s and rad/s.

use vs_geometry::Epipoles;
use vs_geometry::Twist;

/// Step 1, eq. (7): `v = 0`, `omega = g_x (e_du - e_au)`.
///
/// With `v = 0`, eq. (6) gives `d(e_du - e_au)/dt = -g (e_du - e_au)` with
/// `g = g_x f / cos^2(phi - theta) > 0` (eqs. 10-11): exponential, not finite-time,
/// convergence (the text after eq. 11 says "limited time"; the error only decays
/// exponentially). The error vanishes at `theta = pi/2` and also at `theta = -pi/2`
/// (facing away); the controller uses this law only where the desired camera lies
/// behind the current one, which excludes the second equilibrium.
pub fn step_one_orientation(e: &Epipoles, g_x: f64) -> Twist {
    Twist::new(0.0, g_x * (e.e_du_m - e.e_au_m))
}

/// Remark 1: proportional rotation on the heading error `theta - pi/2` recovered from
/// the homography between the views, `omega = -g_r (theta - pi/2)`.
///
/// Used where the epipolar geometry is undefined or ill-conditioned (`y = 0`,
/// `phi - theta = +-pi/2`) and where the desired camera lies in front (eq. 7 would
/// settle facing away). The paper gives no gain; `g_r` is configured.
pub fn homography_rotation(heading_error_rad: f64, g_r: f64) -> Twist {
    Twist::new(0.0, -g_r * heading_error_rad)
}

/// `sign(e) |e|^alpha`, with a linear boundary layer `e * e_lin^(alpha - 1)` for
/// `|e| < e_lin`.
///
/// Departures from eq. (26): `e_du^(beta/gamma)` with `beta/gamma = 4/9` is not an odd
/// root, so as printed it loses the sign of a negative epipole; the signed power keeps
/// it. The boundary layer bounds the gain `alpha |e|^(alpha-1)`, which is infinite at
/// zero: in discrete time (a 200 Hz controller) the unbounded gain makes the
/// finite-time law chatter around zero. Below `e_lin` the convergence is exponential
/// at rate `g_2 e_lin^(alpha-1)`. `e_lin = 0` gives the law as printed.
pub fn signed_power(e: f64, alpha: f64, e_lin: f64) -> f64 {
    if e.abs() < e_lin {
        e * e_lin.powf(alpha - 1.0)
    } else {
        e.signum() * e.abs().powf(alpha)
    }
}

/// Step-2 gains of eqs. (26)-(30).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroEpipoleGains {
    /// `g_1`, 1/s: exponential rate of `e_au`.
    pub g_1: f64,
    /// `g_2`, m^(1-beta/gamma)/s: finite-time gain of `e_du`.
    pub g_2: f64,
    /// `beta / gamma`, the finite-time exponent in `(0, 1)`.
    pub exponent: f64,
    /// Boundary layer of [`signed_power`], metres.
    pub boundary_layer_m: f64,
}

/// Step 2, eq. (30) with the corrected denominator: the input-output linearising law
/// `[v, omega]^T = H_hat^{-1} [q_1, q_2]^T` (eqs. 23-24) with
/// `q_1 = -g_1 e_au`, `q_2 = -g_2 sig(e_du)` (eq. 26):
///
/// ```text
/// v     = c d_hat f sqrt(e_au^2 + f^2) / (e_au (e_du^2 + f^2)) * g_2 sig(e_du)
/// omega = -f / (e_au^2 + f^2) * g_1 e_au  +  f / (e_du^2 + f^2) * g_2 sig(e_du)
/// ```
///
/// Departures from eq. (30) as printed:
/// - the second term of `omega` has the denominator `e_du^2 + f^2`, as the (2,2)
///   entry of eq. (24) gives, not `e_au^2 + f^2`;
/// - `c = sign(cos(theta - phi))` comes from cheirality, not `sign(e_au e_du)`
///   (eq. 18): once `e_du` crosses zero the printed sign flips `v` and drives the
///   robot away;
/// - `sig` is [`signed_power`].
///
/// Singular at `e_au = 0` (Remark 3): the caller must not call it there; the
/// function returns a non-finite command rather than hiding the singularity.
pub fn zero_epipoles(e: &Epipoles, d_hat_m: f64, gains: &ZeroEpipoleGains, f_m: f64) -> Twist {
    let sig = signed_power(e.e_du_m, gains.exponent, gains.boundary_layer_m);
    let big_e_au = e.e_au_m * e.e_au_m + f_m * f_m;
    let big_e_du = e.e_du_m * e.e_du_m + f_m * f_m;
    let v =
        e.cos_sign() * d_hat_m * f_m * big_e_au.sqrt() / (e.e_au_m * big_e_du) * gains.g_2 * sig;
    let omega = -f_m / big_e_au * gains.g_1 * e.e_au_m + f_m / big_e_du * gains.g_2 * sig;
    Twist::new(v, omega)
}

/// Eq. (27), derived: the distance estimate follows the distance kinematics
/// `d(d_hat)/dt = v c f / sqrt(e_au^2 + f^2)` (`= v cos(theta - phi)`).
///
/// Substituting `v` from eq. (30) gives
/// `g_2 f^2 d_hat sig(e_du) / (e_au (e_du^2 + f^2))`: eq. (27) as printed,
/// `g_2 f^2 d_hat e_du^(beta/gamma)`, is this expression without the denominator
/// `e_au (e_du^2 + f^2)`, and with `f = 0.04 m` would leave `d_hat` practically
/// constant. The form here uses the command actually sent (after the velocity limits),
/// so it stays right when the law saturates. It keeps `d_hat - d` constant, which is
/// why Remark 4(3) asks for `d_hat0 > d0`: the estimate then stays above the true,
/// positive distance.
pub fn distance_estimate_rate_m_s(e: &Epipoles, v_m_s: f64, f_m: f64) -> f64 {
    crate::epipole_kinematics::distance_rate_m_s(e, v_m_s, f_m)
}

/// Remark 3(i), eq. (31): the preliminary manoeuvre that displaces a zero current
/// epipole to `e_tilde` by pure rotation, `v = 0`,
/// `omega = -f / (e_au^2 + f^2) * g_1 (e_au - e_tilde)`, so that
/// `de_au/dt = -g_1 (e_au - e_tilde)` by eq. (19).
pub fn preliminary_manoeuvre(e: &Epipoles, e_tilde_m: f64, g_1: f64, f_m: f64) -> Twist {
    let big_e_au = e.e_au_m * e.e_au_m + f_m * f_m;
    Twist::new(0.0, -f_m / big_e_au * g_1 * (e.e_au_m - e_tilde_m))
}

/// Remark 3(ii): once `e_du` has reached zero, `v = 0` and
/// `omega = -f / (e_au^2 + f^2) * g_1 e_au`: a pure rotation with
/// `de_au/dt = -g_1 e_au`.
///
/// This is eq. (30) with `e_du = 0`, made an explicit switch: with noisy or sampled
/// epipoles `e_du` never stays exactly at zero, and the `1 / e_au` factor of `v`
/// would amplify its residual without bound as `e_au` converges.
pub fn align_rotation(e: &Epipoles, g_1: f64, f_m: f64) -> Twist {
    preliminary_manoeuvre(e, 0.0, g_1, f_m)
}

/// The largest `|v|`, m/s, from which the robot can still stop before `e_du` reaches
/// zero with deceleration `decel_m_s2`: `sqrt(2 a s)`, where `s = |e_du| / |de_du/ds|`
/// is the travel left, from eq. (20) with `d_hat` for `d`.
///
/// Not in the paper. The finite-time law of eq. (26) asks for `v ~ |e_du|^(4/9) / e_au`:
/// it brakes from full speed to zero in the last tens of milliseconds, which an
/// acceleration-limited base cannot follow, so the robot coasts through `e_du = 0`
/// (measured: 4 cm of lateral overshoot from `(1, 1, 0.3 pi)`). Capping `|v|` by
/// this braking curve (and scaling `omega` with it, see
/// [`crate::velocity_limiter::VelocityLimiter::apply`]) keeps the approach followable.
/// Returns infinity where eq. (20) gives no rate (`e_au = 0`).
pub fn braking_speed_limit_m_s(e: &Epipoles, d_hat_m: f64, decel_m_s2: f64, f_m: f64) -> f64 {
    let rate_per_m = crate::epipole_kinematics::interaction_matrix(e, d_hat_m, f_m)[1][0].abs();
    if rate_per_m == 0.0 {
        return f64::INFINITY;
    }
    (2.0 * decel_m_s2 * e.e_du_m.abs() / rate_per_m).sqrt()
}

/// Scales a command uniformly so that `|v| <= v_limit_m_s`.
pub fn scale_to_speed(cmd: Twist, v_limit_m_s: f64) -> Twist {
    if cmd.v_m_s.abs() <= v_limit_m_s {
        return cmd;
    }
    let k = v_limit_m_s / cmd.v_m_s.abs();
    Twist::new(cmd.v_m_s * k, cmd.omega_rad_s * k)
}

/// Step 3, eq. (32): `v = -g_t D - g_i integral(D)`, `omega = 0`, with `D` in m^2 as
/// [`vs_geometry::FeatureError::from_points`] defines it.
pub fn approach(d_m2: f64, integral_d_m2_s: f64, g_t: f64, g_i: f64) -> Twist {
    Twist::new(-g_t * d_m2 - g_i * integral_d_m2_s, 0.0)
}

/// Steering during step 3 (departure from the paper, whose step 3 has `omega = 0`):
/// removes the heading error and the lateral offset that step 2 leaves within its
/// tolerances and that the approach would otherwise carry to the goal (5 m of driving
/// with 0.2 degrees of heading error adds 1.7 cm).
///
/// Near the `y` axis, facing the goal direction (`theta = pi/2 + delta`), with
/// `beta = x / y`: `e_du = f beta` and `e_au = f tan(theta - phi) ~ f (delta + beta)`,
/// so `delta ~ (e_au - e_du) / f`. The unicycle gives `x' = -v delta`, `y' = v`, so in
/// the distance variable `dtau = |v| / y dt`:
/// - backing towards the goal (`v < 0`): `beta' = delta + beta`, and
///   `omega = -(|v| / y) (5 delta + 9 beta)` gives `delta' = -5 delta - 9 beta`:
///   a double eigenvalue at -2, so over the last 5 m to 0.3 m (`tau = 2.8`) an error
///   shrinks to 2.4% (test `approach_steering_removes_the_offset`);
/// - driving away (`v > 0`, an overshoot): `beta' = -(delta + beta)`, and
///   `omega = -(|v| / y) (3 delta - beta)` gives the same double eigenvalue.
///
/// `y` is taken as `d_hat`, which step 2 leaves above the true distance (Remark 4(3)):
/// the correction then weakens as the goal nears, and the robot drives straight.
/// `None` (no steering) when an epipole exceeds `max_epipole_m` or `d_hat` is not
/// positive.
pub fn approach_steering(
    e: &Epipoles,
    v_m_s: f64,
    d_hat_m: f64,
    f: f64,
    max_epipole_m: f64,
) -> Option<f64> {
    if !(d_hat_m > 0.0)
        || e.e_au_m.abs() > max_epipole_m
        || e.e_du_m.abs() > max_epipole_m
        || !e.desired_centre_behind
    {
        return None;
    }
    let delta = (e.e_au_m - e.e_du_m) / f;
    let beta = e.e_du_m / f;
    let rate = v_m_s.abs() / d_hat_m;
    Some(if v_m_s < 0.0 {
        -rate * (5.0 * delta + 9.0 * beta)
    } else {
        -rate * (3.0 * delta - beta)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::epipole_kinematics::interaction_matrix;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    const F: f64 = 0.04;
    const GAINS: ZeroEpipoleGains = ZeroEpipoleGains {
        g_1: 0.6,
        g_2: 0.4,
        exponent: 4.0 / 9.0,
        boundary_layer_m: 0.0,
    };

    fn epipoles(e_au: f64, e_du: f64, behind: bool) -> Epipoles {
        Epipoles {
            e_au_m: e_au,
            e_du_m: e_du,
            desired_centre_behind: behind,
        }
    }

    #[test]
    fn signed_power_keeps_the_sign_and_is_continuous_at_the_boundary() {
        assert_relative_eq!(
            signed_power(-0.008, 4.0 / 9.0, 0.0),
            -(0.008f64.powf(4.0 / 9.0))
        );
        let lin = 1e-4;
        assert_relative_eq!(
            signed_power(lin * (1.0 - 1e-12), 0.5, lin),
            signed_power(lin, 0.5, lin),
            max_relative = 1e-9
        );
        assert_eq!(signed_power(0.0, 0.5, lin), 0.0);
    }

    proptest! {
        /// Eq. (25): with the corrected law, `H(d) H_hat^{-1}(d_hat) q` gives
        /// `de_du = (d_hat/d) q_2` and
        /// `de_au = q_1 + (d_hat/d - 1) (e_au^2+f^2)/(e_du^2+f^2) q_2`,
        /// which are eqs. (28)-(29) once `q` is substituted.
        #[test]
        fn linearising_law_yields_the_error_dynamics_of_eqs_28_29(
            e_au in prop_oneof![-0.3..-1e-3f64, 1e-3..0.3f64], e_du in -0.3..0.3f64,
            d in 0.5..8.0f64, d_hat in 0.5..8.0f64, behind: bool
        ) {
            let e = epipoles(e_au, e_du, behind);
            let u = zero_epipoles(&e, d_hat, &GAINS, F);
            let h = interaction_matrix(&e, d, F);
            let de_au = h[0][0] * u.v_m_s + h[0][1] * u.omega_rad_s;
            let de_du = h[1][0] * u.v_m_s;
            let sig = signed_power(e_du, GAINS.exponent, 0.0);
            let r = d_hat / d;
            let eq29 = -r * GAINS.g_2 * sig;
            let eq28 = -GAINS.g_1 * e_au - (r - 1.0) * (e_au * e_au + F * F) / (e_du * e_du + F * F) * GAINS.g_2 * sig;
            prop_assert!((de_du - eq29).abs() < 1e-9 * (1.0 + eq29.abs()));
            prop_assert!((de_au - eq28).abs() < 1e-9 * (1.0 + eq28.abs()));
        }
    }

    #[test]
    fn the_printed_denominator_of_eq_30_breaks_the_linearisation() {
        // Regression: eq. (30) prints f/(e_au^2+f^2) in the second term of omega.
        // With it, de_au no longer equals q_1 even with d_hat = d.
        let e = epipoles(0.05, 0.01, true);
        let u = zero_epipoles(&e, 2.0, &GAINS, F);
        let sig = signed_power(0.01, GAINS.exponent, 0.0);
        let printed_omega = -F / (0.05f64.powi(2) + F * F) * GAINS.g_1 * 0.05
            + F / (0.05f64.powi(2) + F * F) * GAINS.g_2 * sig;
        let h = interaction_matrix(&e, 2.0, F);
        let q1 = -GAINS.g_1 * 0.05;
        let corrected = h[0][0] * u.v_m_s + h[0][1] * u.omega_rad_s;
        let printed = h[0][0] * u.v_m_s + h[0][1] * printed_omega;
        assert_relative_eq!(corrected, q1, max_relative = 1e-12);
        assert!((printed - q1).abs() > 0.1 * q1.abs());
    }

    #[test]
    fn step_one_rotates_towards_the_desired_orientation() {
        // (2, 1, 0.3 pi): e_du = 2f > e_au, so omega > 0 turns the robot towards pi/2.
        let pose = vs_geometry::Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
        let e = vs_geometry::epipoles::closed_form(&pose, F).unwrap();
        assert!(step_one_orientation(&e, 30.0).omega_rad_s > 0.0);
        assert_eq!(step_one_orientation(&e, 30.0).v_m_s, 0.0);
    }

    /// Backing along the `y` axis from 5 m with 2 cm of offset and 0.3 degrees of
    /// heading error, with exact epipoles: the offset is gone by the time the steering
    /// fades, and the heading is back.
    #[test]
    fn approach_steering_removes_the_offset() {
        let mut pose =
            vs_geometry::Pose2::new(0.02, 5.0, std::f64::consts::FRAC_PI_2 + 0.3f64.to_radians());
        let dt = 1e-3;
        let v = -0.3;
        let mut steered_until_y = f64::NAN;
        while pose.y_m > 0.3 {
            let e = vs_geometry::epipoles::closed_form(&pose, F).unwrap();
            let omega =
                approach_steering(&e, v, pose.y_m, F, F * 5f64.to_radians().tan()).unwrap_or(0.0);
            if omega != 0.0 {
                steered_until_y = pose.y_m;
            }
            let (s, c) = pose.theta_rad.sin_cos();
            pose = vs_geometry::Pose2::new(
                pose.x_m + v * c * dt,
                pose.y_m + v * s * dt,
                pose.theta_rad + omega * dt,
            );
        }
        assert!(
            pose.x_m.abs() < 2e-3,
            "offset left: {} m (steered down to y = {steered_until_y})",
            pose.x_m
        );
        assert!(
            pose.heading_error_rad().abs() < 0.1f64.to_radians(),
            "heading error {}",
            pose.heading_error_rad().to_degrees()
        );
        // Driving away, heading damping only.
        let e = Epipoles {
            e_au_m: 2e-4,
            e_du_m: 1e-4,
            desired_centre_behind: true,
        };
        assert!(
            approach_steering(&e, 0.2, 3.0, F, 0.01).unwrap() < 0.0,
            "turns back towards delta = 0"
        );
        assert!(approach_steering(&Epipoles { e_au_m: 0.02, ..e }, -0.2, 3.0, F, 0.01).is_none());
    }

    #[test]
    fn approach_backs_up_when_the_features_are_too_spread() {
        assert!(approach(1e-4, 0.0, 1000.0, 10.0).v_m_s < 0.0);
        assert!(approach(-1e-4, 0.0, 1000.0, 10.0).v_m_s > 0.0);
    }
}
