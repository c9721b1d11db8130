//! Velocity and acceleration limits, and dead-zone pre-compensation.

use vs_geometry::LimitsConfig;
use vs_geometry::Twist;

/// Shapes raw law outputs into commands a real base can follow.
#[derive(Debug, Clone)]
pub struct VelocityLimiter {
    limits: LimitsConfig,
    last: Twist,
    /// Resuming a motion that a hold interrupted, not yet caught up with the law.
    resuming: bool,
}

impl VelocityLimiter {
    /// A limiter starting from rest.
    pub fn new(limits: LimitsConfig) -> Self {
        Self {
            limits,
            last: Twist::ZERO,
            resuming: false,
        }
    }

    /// The last limited command (before dead-zone compensation).
    pub fn last(&self) -> Twist {
        self.last
    }

    /// Forgets the previous command, e.g. after an emergency stop: the next command
    /// is rate-limited from rest. If the robot was moving, the ramp that resumes the
    /// motion keeps the law's ratio (see [`VelocityLimiter::apply`]).
    pub fn reset(&mut self) {
        self.resuming |= self.last != Twist::ZERO;
        self.last = Twist::ZERO;
    }

    /// Scales `raw` uniformly into the velocity box, then rate-limits the change from
    /// the previous command over `dt_s`.
    ///
    /// Uniform scaling keeps the ratio `v : omega`, so the direction in which the
    /// epipoles move (`H [v, omega]^T`, eq. 21) is preserved when a law saturates;
    /// clipping each component alone would turn the linearised loop. A non-finite
    /// input yields zero.
    ///
    /// The rate limit is per component, except on the ramp that resumes a motion a
    /// hold interrupted, until the command first catches up with the law: there the
    /// change `(dv, d omega)` is scaled by one factor, so the ramp follows the law's
    /// ratio. A run that no hold interrupts is limited exactly as before.
    /// Departure from a plain per-component limit, measured: after a stop in step 2
    /// (the drive frozen, or control), `omega` (3 rad/s^2) regained the law's value
    /// within a few ticks while `v` (1 m/s^2) took a second, the path curved far more
    /// than the law asked, and the target left the view (the freeze test in
    /// `tests/integration/safety.rs`). Coupling the components all the time instead moved the
    /// noisy sweep from 99.6% to 82.9% (most of the difference: runs that converge
    /// 2.0-2.3 cm off), and coupling every ramp from rest made Table 2's SIC distance
    /// depend on the heading (10.55 m at 90 degrees against 9.44 m), so it applies to
    /// resumed motion only.
    pub fn apply(&mut self, raw: Twist, dt_s: f64) -> Twist {
        let target = if raw.is_finite() {
            let scale = [
                self.limits.v_max_m_s / raw.v_m_s.abs(),
                self.limits.omega_max_rad_s / raw.omega_rad_s.abs(),
                1.0,
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
            Twist::new(raw.v_m_s * scale, raw.omega_rad_s * scale)
        } else {
            Twist::ZERO
        };
        let (max_dv, max_dw) = (
            self.limits.accel_max_m_s2 * dt_s,
            self.limits.angular_accel_max_rad_s2 * dt_s,
        );
        let (dv, dw) = (
            target.v_m_s - self.last.v_m_s,
            target.omega_rad_s - self.last.omega_rad_s,
        );
        let next = if self.resuming {
            let scale = [max_dv / dv.abs(), max_dw / dw.abs(), 1.0]
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            self.resuming = scale < 1.0;
            Twist::new(
                self.last.v_m_s + scale * dv,
                self.last.omega_rad_s + scale * dw,
            )
        } else {
            Twist::new(
                self.last.v_m_s + dv.clamp(-max_dv, max_dv),
                self.last.omega_rad_s + dw.clamp(-max_dw, max_dw),
            )
        };
        self.last = next;
        next
    }

    /// Adds the actuator dead zone to each non-zero component (an inverse dead
    /// zone), so that a small command still moves the robot. The paper's experiment
    /// stopped short of zero epipoles "due to the actuator deadzone" (Section 5.2).
    pub fn compensate_dead_zone(&self, cmd: Twist) -> Twist {
        let lift = |x: f64, dz: f64| if x == 0.0 { 0.0 } else { x + dz.copysign(x) };
        Twist::new(
            lift(cmd.v_m_s, self.limits.dead_zone_v_m_s),
            lift(cmd.omega_rad_s, self.limits.dead_zone_omega_rad_s),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn saturation_keeps_the_velocity_ratio() {
        let mut l = VelocityLimiter::new(LimitsConfig {
            accel_max_m_s2: 1e9,
            angular_accel_max_rad_s2: 1e9,
            ..LimitsConfig::default()
        });
        let out = l.apply(Twist::new(4.0, 2.0), 0.005);
        assert_relative_eq!(out.v_m_s, 1.0);
        assert_relative_eq!(out.omega_rad_s, 0.5);
    }

    /// From rest at the start, each component is limited alone; once a hold has
    /// interrupted a motion, the ramp that resumes it keeps the law's ratio: `v` at
    /// 1 m/s^2 binds, and `omega` follows in proportion (0.02 rad/s, not its own
    /// limit's 0.03) until the command has caught up.
    #[test]
    fn acceleration_is_limited_per_step_keeping_the_ratio_when_resuming_and_nan_gives_zero() {
        let mut l = VelocityLimiter::new(LimitsConfig::default());
        let out = l.apply(Twist::new(1.0, 2.0), 0.01);
        assert_relative_eq!(out.v_m_s, 0.01);
        assert_relative_eq!(out.omega_rad_s, 0.03);
        for _ in 0..200 {
            l.apply(Twist::new(0.5, 1.0), 0.01);
        }
        assert_relative_eq!(l.last().v_m_s, 0.5);
        l.reset();
        let out = l.apply(Twist::new(1.0, 2.0), 0.01);
        assert_relative_eq!(out.v_m_s, 0.01);
        assert_relative_eq!(out.omega_rad_s, 0.02);
        for _ in 0..200 {
            l.apply(Twist::new(0.5, 1.0), 0.01);
        }
        // Caught up: per component again.
        let out = l.apply(Twist::new(0.0, 2.0), 0.01);
        assert_relative_eq!(out.v_m_s, 0.49);
        assert_relative_eq!(out.omega_rad_s, 1.03);
        // A NaN is a zero target, ramped down to like any other.
        let mut l = VelocityLimiter::new(LimitsConfig::default());
        l.apply(Twist::new(1.0, 2.0), 0.01);
        let out = l.apply(Twist::new(f64::NAN, 0.0), 0.01);
        assert_eq!(out, Twist::new(0.0, 0.0));
    }

    #[test]
    fn dead_zone_compensation_leaves_zero_at_zero() {
        let l = VelocityLimiter::new(LimitsConfig::default());
        assert_eq!(l.compensate_dead_zone(Twist::ZERO), Twist::ZERO);
        assert_relative_eq!(l.compensate_dead_zone(Twist::new(-0.1, 0.2)).v_m_s, -0.105);
    }
}
