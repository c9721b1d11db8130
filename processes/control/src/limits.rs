//! Velocity and acceleration limits, and dead-zone pre-compensation.

use crate::config::LimitsConfig;
use crate::twist::Twist;

/// Shapes raw law outputs into commands a real base can follow.
#[derive(Debug, Clone)]
pub struct VelocityLimiter {
    limits: LimitsConfig,
    last: Twist,
}

impl VelocityLimiter {
    /// A limiter starting from rest.
    pub fn new(limits: LimitsConfig) -> Self {
        Self {
            limits,
            last: Twist::ZERO,
        }
    }

    /// The last limited command (before dead-zone compensation).
    pub fn last(&self) -> Twist {
        self.last
    }

    /// Forgets the previous command, e.g. after an emergency stop: the next command
    /// is rate-limited from rest.
    pub fn reset(&mut self) {
        self.last = Twist::ZERO;
    }

    /// Scales `raw` uniformly into the velocity box, then rate-limits each component
    /// from the previous command over `dt_s`.
    ///
    /// Uniform scaling keeps the ratio `v : omega`, so the direction in which the
    /// epipoles move (`H [v, omega]^T`, eq. 21) is preserved when a law saturates;
    /// clipping each component alone would turn the linearised loop. A non-finite
    /// input yields zero.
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
        let dv = self.limits.accel_max_m_s2 * dt_s;
        let dw = self.limits.angular_accel_max_rad_s2 * dt_s;
        let next = Twist::new(
            target
                .v_m_s
                .clamp(self.last.v_m_s - dv, self.last.v_m_s + dv),
            target
                .omega_rad_s
                .clamp(self.last.omega_rad_s - dw, self.last.omega_rad_s + dw),
        );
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

    #[test]
    fn acceleration_is_limited_per_step_and_nan_gives_zero() {
        let mut l = VelocityLimiter::new(LimitsConfig::default());
        let out = l.apply(Twist::new(1.0, 2.0), 0.01);
        assert_relative_eq!(out.v_m_s, 0.01);
        assert_relative_eq!(out.omega_rad_s, 0.03);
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
