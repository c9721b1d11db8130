//! When a recorded robot came to rest inside the goal's tolerance, and how long after
//! that the controller declared convergence: the supervisor's promise that a run ends
//! within 1 s of the robot stopping at the goal (`vservo report` prints it).

use crate::recording::Recording;

/// Position tolerance of "inside", metres (the pipeline's target).
pub const REST_POSITION_TOLERANCE_M: f64 = 0.03;
/// Heading tolerance of "inside", degrees.
pub const REST_HEADING_TOLERANCE_DEG: f64 = 1.0;
/// "At rest": applied `|v|` below this, m/s ...
pub const REST_SPEED_M_S: f64 = 0.01;
/// ... and applied `|omega|` below this, rad/s.
pub const REST_RATE_RAD_S: f64 = 0.02;

/// `(t_rest_s, t_converged_s)` on the drive's clock (seconds of `CLOCK_MONOTONIC`):
/// the first drive state from which the robot stays at rest inside the tolerance up to
/// the first command of step 4, and that command's time. `None` if the run never
/// declared convergence, or was not at rest inside the tolerance when it did.
pub fn rest_to_convergence(rec: &Recording) -> Option<(f64, f64)> {
    let converged_ns = rec
        .commands
        .iter()
        .find(|(_, c)| c.step == 4)
        .map(|(_, c)| c.header.stamps.control_out_ns)?;
    let mut rest_ns = None;
    for (_, s) in rec
        .states
        .iter()
        .filter(|(_, s)| s.published_ns <= converged_ns)
    {
        let p = s.true_pose;
        let inside = p.x_m.hypot(p.y_m) <= REST_POSITION_TOLERANCE_M
            && (p.theta_rad.to_degrees() - 90.0).abs() <= REST_HEADING_TOLERANCE_DEG
            && s.applied_v_m_s.abs() < REST_SPEED_M_S
            && s.applied_omega_rad_s.abs() < REST_RATE_RAD_S;
        rest_ns = match (inside, rest_ns) {
            (true, None) => Some(s.published_ns),
            (true, kept) => kept,
            (false, _) => None,
        };
    }
    rest_ns.map(|r| (r as f64 * 1e-9, converged_ns as f64 * 1e-9))
}
