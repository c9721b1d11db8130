//! The simulated differential-drive base: the project's actuator model and unicycle
//! (`vs_geometry::robot`), driven by the newest `cmd_vel`, stopping on its own when
//! the command is older than the command timeout, as a real base under
//! `diff_drive_controller` does.

use vs_geometry::{unicycle, Actuator, LimitsConfig, Pose2, Twist};

/// The base between physics steps.
#[derive(Debug, Clone)]
pub struct SimBase {
    pose: Pose2,
    actuator: Actuator,
    velocity: Twist,
    command: Twist,
    /// When the command arrived, ns of the monotonic clock.
    command_ns: Option<u64>,
    timeout_ns: u64,
}

impl SimBase {
    /// At rest at `pose`.
    pub fn new(pose: Pose2, limits: LimitsConfig, cmd_timeout_ms: u64) -> Self {
        Self {
            pose,
            actuator: Actuator::new(limits),
            velocity: Twist::ZERO,
            command: Twist::ZERO,
            command_ns: None,
            timeout_ns: cmd_timeout_ms * 1_000_000,
        }
    }

    /// A command arrived at `now_ns`; a non-finite one is a zero.
    pub fn command(&mut self, cmd: Twist, now_ns: u64) {
        self.command = if cmd.is_finite() { cmd } else { Twist::ZERO };
        self.command_ns = Some(now_ns);
    }

    /// Moves the base by `dt_s`, ending at `now_ns`; the velocity it had.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let live = self
            .command_ns
            .is_some_and(|t| now_ns.saturating_sub(t) <= self.timeout_ns);
        let target = if live { self.command } else { Twist::ZERO };
        self.velocity = self.actuator.step(target, dt_s);
        self.pose = unicycle::step(
            &self.pose,
            self.velocity.v_m_s,
            self.velocity.omega_rad_s,
            dt_s,
        );
        self.velocity
    }

    /// Where the base is.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The velocity it has.
    pub fn velocity(&self) -> Twist {
        self.velocity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_drives_on_a_live_command_and_stops_on_an_old_one() {
        let mut b = SimBase::new(Pose2::new(0.0, 0.0, 0.0), LimitsConfig::default(), 500);
        b.command(Twist::new(0.2, 0.0), 0);
        let mut t = 0;
        for _ in 0..200 {
            t += 5_000_000;
            b.step(0.005, t);
        }
        assert!(b.pose().x_m > 0.03, "{:?}", b.pose());
        assert_eq!(
            b.velocity(),
            Twist::ZERO,
            "1 s after the command it is stopped"
        );
        let x = b.pose().x_m;
        b.step(0.005, t + 5_000_000);
        assert_eq!(b.pose().x_m, x);
    }
}
