//! Unicycle kinematics, eq. (2).

use crate::Pose2;

/// Advances `pose` by `dt_s` under constant `(v, omega)` with the exact solution of
/// eq. (2) (a circular arc; a straight segment when `omega = 0`).
///
/// Exact integration means the step size only affects how often the command can
/// change, never the kinematics themselves.
pub fn step(pose: &Pose2, v_m_s: f64, omega_rad_s: f64, dt_s: f64) -> Pose2 {
    let dtheta = omega_rad_s * dt_s;
    let (dx, dy) = if dtheta.abs() < 1e-9 {
        let mid = pose.theta_rad + 0.5 * dtheta;
        (v_m_s * dt_s * mid.cos(), v_m_s * dt_s * mid.sin())
    } else {
        let r = v_m_s / omega_rad_s;
        let th1 = pose.theta_rad + dtheta;
        (
            r * (th1.sin() - pose.theta_rad.sin()),
            -r * (th1.cos() - pose.theta_rad.cos()),
        )
    };
    Pose2::new(pose.x_m + dx, pose.y_m + dy, pose.theta_rad + dtheta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use std::f64::consts::PI;

    #[test]
    fn a_quarter_circle_ends_where_geometry_says() {
        // v = 1, omega = 1 for pi/2 s from the origin heading +x: radius 1 arc to (1, 1).
        let p = step(&Pose2::new(0.0, 0.0, 0.0), 1.0, 1.0, PI / 2.0);
        assert_abs_diff_eq!(p.x_m, 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(p.y_m, 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(p.theta_rad, PI / 2.0, epsilon = 1e-12);
    }

    #[test]
    fn many_small_steps_equal_one_large_step() {
        let mut p = Pose2::new(0.3, -0.2, 0.7);
        for _ in 0..1000 {
            p = step(&p, 0.4, -0.3, 0.001);
        }
        let q = step(&Pose2::new(0.3, -0.2, 0.7), 0.4, -0.3, 1.0);
        assert_abs_diff_eq!(p.x_m, q.x_m, epsilon = 1e-9);
        assert_abs_diff_eq!(p.y_m, q.y_m, epsilon = 1e-9);
    }
}
