//! The drive's response to commands: acceleration and velocity limits, then a dead
//! zone.

use super::{LimitsConfig, Twist};

/// The actuator's limits and dead zone: the same description of the robot that the
/// controller is configured with ([`LimitsConfig`]). A scenario may give the plant and
/// the controller different values, e.g. to test a mis-calibrated dead zone.
pub type ActuatorConfig = LimitsConfig;

/// The actuator's state: the velocity it currently delivers before the dead zone.
#[derive(Debug, Clone)]
pub struct Actuator {
    cfg: ActuatorConfig,
    ramped: Twist,
}

impl Actuator {
    /// An actuator at rest.
    pub fn new(cfg: ActuatorConfig) -> Self {
        Self {
            cfg,
            ramped: Twist::ZERO,
        }
    }

    /// Stops at once (the motor controller brakes): the next command ramps from rest.
    pub fn stop(&mut self) {
        self.ramped = Twist::ZERO;
    }

    /// Moves one physics step of `dt_s` towards `command` and returns the velocity the
    /// robot actually has. A command with any non-finite component is treated as zero.
    pub fn step(&mut self, command: Twist, dt_s: f64) -> Twist {
        let target = if command.is_finite() {
            command
        } else {
            Twist::ZERO
        };
        let ramp = |cur: f64, tgt: f64, rate: f64, max: f64| {
            tgt.clamp(cur - rate * dt_s, cur + rate * dt_s)
                .clamp(-max, max)
        };
        self.ramped = Twist::new(
            ramp(
                self.ramped.v_m_s,
                target.v_m_s,
                self.cfg.accel_max_m_s2,
                self.cfg.v_max_m_s,
            ),
            ramp(
                self.ramped.omega_rad_s,
                target.omega_rad_s,
                self.cfg.angular_accel_max_rad_s2,
                self.cfg.omega_max_rad_s,
            ),
        );
        let dead = |x: f64, dz: f64| {
            if x.abs() <= dz {
                0.0
            } else {
                x - dz.copysign(x)
            }
        };
        Twist::new(
            dead(self.ramped.v_m_s, self.cfg.dead_zone_v_m_s),
            dead(self.ramped.omega_rad_s, self.cfg.dead_zone_omega_rad_s),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn small_commands_do_not_move_the_robot_and_large_ones_lose_the_dead_zone() {
        let mut a = Actuator::new(ActuatorConfig {
            accel_max_m_s2: 1e9,
            angular_accel_max_rad_s2: 1e9,
            ..ActuatorConfig::default()
        });
        assert_eq!(a.step(Twist::new(0.004, 0.005), 0.001), Twist::ZERO);
        let out = a.step(Twist::new(0.1, -0.2), 0.001);
        assert_abs_diff_eq!(out.v_m_s, 0.095, epsilon = 1e-12);
        assert_abs_diff_eq!(out.omega_rad_s, -0.19, epsilon = 1e-12);
    }

    #[test]
    fn acceleration_and_velocity_are_bounded_whatever_is_commanded() {
        let mut a = Actuator::new(ActuatorConfig {
            dead_zone_v_m_s: 0.0,
            dead_zone_omega_rad_s: 0.0,
            ..ActuatorConfig::default()
        });
        // A NaN anywhere makes the whole command garbage: the drive holds still.
        assert_eq!(a.step(Twist::new(100.0, f64::NAN), 0.001), Twist::ZERO);
        let first = a.step(Twist::new(100.0, 0.0), 0.001);
        assert_abs_diff_eq!(first.v_m_s, 0.001, epsilon = 1e-12);
        for _ in 0..2000 {
            a.step(Twist::new(100.0, -100.0), 0.001);
        }
        let out = a.step(Twist::new(100.0, -100.0), 0.001);
        assert_eq!((out.v_m_s, out.omega_rad_s), (1.0, -2.0));
    }
}
