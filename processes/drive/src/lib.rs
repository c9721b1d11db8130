//! The motor driver's logic, independent of IPC and of the clock: it takes commands
//! and the time they arrived, integrates the simulated base, and fails safe.
//!
//! - Commands with a NaN or infinite component are rejected: the robot stops.
//! - No command within the deadline: the robot stops.
//! - Whatever arrives, the actuator's hard velocity and acceleration limits hold.
#![warn(missing_docs)]

pub mod config;
pub use config::{DriveBackend, DriveConfig, DriveFile};

use vs_control::{LimitsConfig, Twist};
use vs_geometry::Pose2;
use vs_ipc_types::DriveFault;
use vs_sim::Actuator;

/// The simulated drive.
#[derive(Debug, Clone)]
pub struct DriveSim {
    actuator: Actuator,
    pose: Pose2,
    deadline_ns: u64,
    command: Twist,
    last_command_ns: Option<u64>,
    fault: DriveFault,
    applied: Twist,
}

impl DriveSim {
    /// A drive at rest at `pose`, stopping when no command has arrived for
    /// `deadline_ns`.
    pub fn new(limits: LimitsConfig, pose: Pose2, deadline_ns: u64) -> Self {
        Self { actuator: Actuator::new(limits), pose, deadline_ns, command: Twist::ZERO, last_command_ns: None, fault: DriveFault::CommandTimeout, applied: Twist::ZERO }
    }

    /// A command received at `now_ns`.
    pub fn on_command(&mut self, cmd: Twist, now_ns: u64) {
        if cmd.is_finite() {
            self.command = cmd;
            self.last_command_ns = Some(now_ns);
            self.fault = DriveFault::None;
        } else {
            self.command = Twist::ZERO;
            self.last_command_ns = None;
            self.fault = DriveFault::NonFiniteCommand;
        }
    }

    /// A command flagged as holding (the controller has stale or invalid input): stop
    /// now, without the acceleration ramp. Counts as a fresh command for the deadline.
    pub fn on_hold(&mut self, now_ns: u64) {
        self.command = Twist::ZERO;
        self.last_command_ns = Some(now_ns);
        self.fault = DriveFault::None;
        self.actuator.stop();
    }

    /// Advances the base by `dt_s` at time `now_ns`; returns the applied velocity.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let fresh = self.last_command_ns.is_some_and(|t| now_ns.saturating_sub(t) <= self.deadline_ns);
        if !fresh && self.fault == DriveFault::None {
            self.fault = DriveFault::CommandTimeout;
        }
        let target = self.command;
        // A stop is immediate: the motor controller brakes rather than ramping down.
        self.applied = if fresh {
            self.actuator.step(target, dt_s)
        } else {
            self.actuator.stop();
            Twist::ZERO
        };
        self.pose = vs_sim::unicycle::step(&self.pose, self.applied.v_m_s, self.applied.omega_rad_s, dt_s);
        self.applied
    }

    /// True pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The command in force.
    pub fn command(&self) -> Twist {
        self.command
    }

    /// The velocity applied in the last step.
    pub fn applied(&self) -> Twist {
        self.applied
    }

    /// Fault state.
    pub fn fault(&self) -> DriveFault {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn drive() -> DriveSim {
        DriveSim::new(LimitsConfig { dead_zone_v_m_s: 0.0, dead_zone_omega_rad_s: 0.0, ..LimitsConfig::default() }, Pose2::new(0.0, 0.0, 0.0), 100 * MS)
    }

    #[test]
    fn a_hold_stops_at_once_without_the_ramp() {
        let mut d = drive();
        d.on_command(Twist::new(0.5, 0.0), 0);
        for k in 0..1000u64 {
            d.step(1e-3, k * MS / 20);
        }
        assert_eq!(d.applied().v_m_s, 0.5);
        d.on_hold(50 * MS);
        assert_eq!(d.step(1e-3, 51 * MS), Twist::ZERO);
        assert_eq!(d.fault(), DriveFault::None, "a hold is a valid command");
    }

    #[test]
    fn a_fresh_command_moves_the_robot_within_the_limits() {
        let mut d = drive();
        d.on_command(Twist::new(5.0, 0.0), 0);
        for k in 0..2000u64 {
            d.step(1e-3, k * MS / 20);
        }
        assert_eq!(d.applied().v_m_s, 1.0, "clamped to v_max");
        assert!(d.pose().x_m > 0.5);
    }

    #[test]
    fn no_command_within_the_deadline_stops_the_robot() {
        let mut d = drive();
        d.on_command(Twist::new(0.3, 0.2), 0);
        for k in 0..100 {
            d.step(1e-3, k * MS);
        }
        assert!(d.applied().v_m_s > 0.0);
        assert_eq!(d.step(1e-3, 101 * MS), Twist::ZERO);
        assert_eq!(d.fault(), DriveFault::CommandTimeout);
    }

    #[test]
    fn a_nan_command_stops_the_robot_at_once() {
        let mut d = drive();
        d.on_command(Twist::new(0.3, 0.0), 0);
        for k in 0..50 {
            d.step(1e-3, k * MS);
        }
        d.on_command(Twist::new(f64::NAN, 0.0), 50 * MS);
        assert_eq!(d.step(1e-3, 51 * MS), Twist::ZERO);
        assert_eq!(d.fault(), DriveFault::NonFiniteCommand);
    }
}
