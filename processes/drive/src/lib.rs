//! The motor driver's logic, independent of IPC and of the clock: it takes commands
//! and the time they arrived, integrates the simulated base, and fails safe.
//!
//! - Commands with a NaN or infinite component are rejected: the robot stops.
//! - No command within the deadline: the robot stops.
//! - Whatever arrives, the actuator's hard velocity and acceleration limits hold.
#![warn(missing_docs)]

pub mod config;
pub use config::{DriveBackend, DriveConfig, DriveFile};
pub mod backend;
pub mod command_gate;
pub mod drive_node;
pub mod ros2;
pub mod serial;

pub use backend::Backend;
pub use command_gate::{CommandGate, RearmRefused, Verdict};
pub use drive_node::{DriveNode, PublisherWatch, Refused};
pub use ros2::Ros2Base;
pub use serial::SerialBase;

use vs_geometry::Pose2;
use vs_geometry::{LimitsConfig, Twist};
use vs_ipc_types::DriveFault;

/// The simulated drive: the [`CommandGate`] and an exactly integrated unicycle.
#[derive(Debug, Clone)]
pub struct DriveSim {
    gate: CommandGate,
    pose: Pose2,
}

impl DriveSim {
    /// A drive at rest at `pose`, stopping when no command has arrived for
    /// `deadline_ns`.
    pub fn new(limits: LimitsConfig, pose: Pose2, deadline_ns: u64) -> Self {
        Self {
            gate: CommandGate::new(limits, deadline_ns),
            pose,
        }
    }

    /// A command issued at `issued_ns` arrived at `now_ns`; see
    /// [`CommandGate::on_command`].
    pub fn on_command(&mut self, cmd: Twist, issued_ns: u64, now_ns: u64) -> Verdict {
        self.gate.on_command(cmd, issued_ns, now_ns)
    }

    /// A holding command arrived: brake now; see [`CommandGate::on_hold`].
    pub fn on_hold(&mut self, issued_ns: u64, now_ns: u64) -> Verdict {
        self.gate.on_hold(issued_ns, now_ns)
    }

    /// A re-arm request; the simulated base has no board faults to latch.
    pub fn rearm(&mut self) -> Result<(), RearmRefused> {
        self.gate.rearm()
    }

    /// Advances the base by `dt_s` at time `now_ns`; returns the applied velocity.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let applied = self.gate.step(dt_s, now_ns);
        self.pose =
            vs_geometry::unicycle::step(&self.pose, applied.v_m_s, applied.omega_rad_s, dt_s);
        applied
    }

    /// Brakes now: the simulated base stops at once.
    pub fn stop_now(&mut self) {
        self.gate.on_hold(0, 0);
        self.gate.step(0.0, u64::MAX);
    }

    /// Puts the simulated robot at rest at `pose`: a new servoing cycle of a soak
    /// test (`vservo soak`).
    pub fn place_at_rest(&mut self, pose: Pose2) {
        self.stop_now();
        self.pose = pose;
    }

    /// The simulated robot's pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The command last accepted.
    pub fn command(&self) -> Twist {
        self.gate.command()
    }

    /// The velocity applied in the last step.
    pub fn applied(&self) -> Twist {
        self.gate.applied()
    }

    /// The fault state.
    pub fn fault(&self) -> DriveFault {
        self.gate.fault()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn drive() -> DriveSim {
        DriveSim::new(
            LimitsConfig {
                dead_zone_v_m_s: 0.0,
                dead_zone_omega_rad_s: 0.0,
                ..LimitsConfig::default()
            },
            Pose2::new(0.0, 0.0, 0.0),
            100 * MS,
        )
    }

    #[test]
    fn a_hold_stops_at_once_without_the_ramp() {
        let mut d = drive();
        d.on_command(Twist::new(0.5, 0.0), 0, 0);
        for k in 0..1000u64 {
            d.step(1e-3, k * MS / 20);
        }
        assert_eq!(d.applied().v_m_s, 0.5);
        d.on_hold(50 * MS, 50 * MS);
        assert_eq!(d.step(1e-3, 51 * MS), Twist::ZERO);
        assert_eq!(d.fault(), DriveFault::None, "a hold is a valid command");
    }

    #[test]
    fn a_fresh_command_moves_the_robot_within_the_limits() {
        let mut d = drive();
        d.on_command(Twist::new(5.0, 0.0), 0, 0);
        for k in 0..2000u64 {
            d.step(1e-3, k * MS / 20);
        }
        assert_eq!(d.applied().v_m_s, 1.0, "clamped to v_max");
        assert!(d.pose().x_m > 0.5);
    }

    #[test]
    fn no_command_within_the_deadline_stops_the_robot() {
        let mut d = drive();
        d.on_command(Twist::new(0.3, 0.2), 0, 0);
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
        d.on_command(Twist::new(0.3, 0.0), 0, 0);
        for k in 0..50 {
            d.step(1e-3, k * MS);
        }
        d.on_command(Twist::new(f64::NAN, 0.0), 50 * MS, 50 * MS);
        assert_eq!(d.step(1e-3, 51 * MS), Twist::ZERO);
        assert_eq!(d.fault(), DriveFault::NonFiniteCommand);
    }
}
