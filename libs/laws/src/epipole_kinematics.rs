//! Epipole kinematics, eqs. (19)-(22), and the one-step predictor built on them.
//!
//! With `E = e_au^2 + f^2` and `c = sign(cos(theta - phi))` (eq. 18, corrected: see
//! [`vs_geometry::Epipoles::desired_centre_behind`]):
//!
//! ```text
//! de_au/dt = -v c e_au sqrt(E) / (d f)             + omega E / f        (19)
//! de_du/dt = -v c e_au (e_du^2 + f^2) / (d f sqrt(E))                   (20)
//! ```
//!
//! These follow from eqs. (14)-(17) with `cos(phi - theta) = c f / sqrt(E)`,
//! `sin(phi - theta) = -c e_au / sqrt(E)` and `1 / sin^2(phi) = (e_du^2 + f^2) / f^2`;
//! the tests check them against finite differences of the geometry.

use vs_geometry::Epipoles;

/// The interaction matrix `H` of eq. (22): `[de_au, de_du]^T = H [v, omega]^T`.
///
/// Rows are `[dv, domega]` partial derivatives; `distance_m` is the (true or estimated)
/// distance `d` between the camera centres.
pub fn interaction_matrix(e: &Epipoles, distance_m: f64, f_m: f64) -> [[f64; 2]; 2] {
    let c = e.cos_sign();
    let big_e = e.e_au_m * e.e_au_m + f_m * f_m;
    let sqrt_e = big_e.sqrt();
    [
        [-c * e.e_au_m * sqrt_e / (distance_m * f_m), big_e / f_m],
        [
            -c * e.e_au_m * (e.e_du_m * e.e_du_m + f_m * f_m) / (distance_m * f_m * sqrt_e),
            0.0,
        ],
    ]
}

/// Rate of change of the camera distance, `dd/dt = v cos(theta - phi)
/// = v c f / sqrt(e_au^2 + f^2)`, metres per second.
///
/// This is the kinematic identity behind the distance update of eq. (27): see
/// [`crate::laws::distance_estimate_rate_m_s`].
pub fn distance_rate_m_s(e: &Epipoles, v_m_s: f64, f_m: f64) -> f64 {
    v_m_s * e.cos_sign() * f_m / (e.e_au_m * e.e_au_m + f_m * f_m).sqrt()
}

/// Advances the epipoles by `dt_s` under the command `(v, omega)` with eqs. (19)-(20)
/// (explicit Euler), using the distance estimate in place of the unknown `d`.
///
/// The controller runs faster than vision (200 Hz against 30 Hz); holding the last
/// measurement makes the finite-time law of eq. (26) act on a 33 ms-old value, which
/// turns its unbounded gain near zero into a limit cycle. Predicting between frames
/// removes the hold. The cheirality bit cannot change without an epipole passing
/// through infinity, so it is carried over.
pub fn predict(
    e: &Epipoles,
    d_hat_m: f64,
    v_m_s: f64,
    omega_rad_s: f64,
    f_m: f64,
    dt_s: f64,
) -> Epipoles {
    let h = interaction_matrix(e, d_hat_m, f_m);
    Epipoles {
        e_au_m: e.e_au_m + dt_s * (h[0][0] * v_m_s + h[0][1] * omega_rad_s),
        e_du_m: e.e_du_m + dt_s * (h[1][0] * v_m_s + h[1][1] * omega_rad_s),
        desired_centre_behind: e.desired_centre_behind,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::PI;
    use vs_geometry::{epipoles::closed_form, Pose2};

    const F: f64 = 0.04;

    /// Exact unicycle motion (eq. 2) for a short time.
    fn advance(p: &Pose2, v: f64, w: f64, dt: f64) -> Pose2 {
        Pose2::new(
            p.x_m + v * dt * (p.theta_rad + 0.5 * w * dt).cos(),
            p.y_m + v * dt * (p.theta_rad + 0.5 * w * dt).sin(),
            p.theta_rad + w * dt,
        )
    }

    proptest! {
        /// Eqs. (19)-(20) match central finite differences of eqs. (3)-(4) along the
        /// unicycle kinematics, for both cheirality signs.
        #[test]
        fn epipole_kinematics_match_finite_differences(
            x in -3.0..3.0f64, y in 0.5..5.0f64, theta in -PI..PI, v in -1.0..1.0f64, w in -1.0..1.0f64
        ) {
            let pose = Pose2::new(x, y, theta);
            let e0 = closed_form(&pose, F).unwrap();
            prop_assume!(e0.e_au_m.abs() < 0.5); // away from the phi - theta = pi/2 pole
            let h = 1e-6;
            let ep = closed_form(&advance(&pose, v, w, h), F).unwrap();
            let em = closed_form(&advance(&pose, v, w, -h), F).unwrap();
            let fd_au = (ep.e_au_m - em.e_au_m) / (2.0 * h);
            let fd_du = (ep.e_du_m - em.e_du_m) / (2.0 * h);
            let m = interaction_matrix(&e0, pose.distance_to_origin_m(), F);
            let scale = 1.0 + fd_au.abs() + fd_du.abs();
            prop_assert!((m[0][0] * v + m[0][1] * w - fd_au).abs() < 1e-5 * scale);
            prop_assert!((m[1][0] * v - fd_du).abs() < 1e-5 * scale);
            let fd_d = (advance(&pose, v, w, h).distance_to_origin_m() - advance(&pose, v, w, -h).distance_to_origin_m()) / (2.0 * h);
            prop_assert!((distance_rate_m_s(&e0, v, F) - fd_d).abs() < 1e-6);
        }
    }

    #[test]
    fn prediction_tracks_the_true_motion_over_one_vision_period() {
        let mut pose = Pose2::new(1.5, 3.0, 1.7);
        let mut e = closed_form(&pose, F).unwrap();
        let (v, w, dt) = (0.3, 0.2, 0.005);
        for _ in 0..7 {
            e = predict(&e, pose.distance_to_origin_m(), v, w, F, dt);
            pose = advance(&pose, v, w, dt);
        }
        let truth = closed_form(&pose, F).unwrap();
        assert_relative_eq!(e.e_au_m, truth.e_au_m, max_relative = 1e-3);
        assert_relative_eq!(e.e_du_m, truth.e_du_m, max_relative = 1e-3);
    }
}
