//! Drive backend `serial`: a motor-controller board behind a serial port.
//!
//! - [`frame`]: the documented binary protocol (framing, CRC, sequence numbers);
//! - [`kinematics`]: `(v, omega)` to wheel speeds, encoder counts to odometry;
//! - [`port`]: the port, raw;
//! - [`link`]: validation, timeouts and reconnection;
//! - [`SerialBase`]: the drive the process runs, with the same command gate as the
//!   simulated one.

pub mod frame;
pub mod kinematics;
pub mod link;
pub mod port;

use crate::command_gate::CommandGate;
use kinematics::DiffDrive;
use link::{LinkConfig, LinkCounters, SerialLink};
use serde::{Deserialize, Serialize};
use std::time::Duration;
use vs_control::{LimitsConfig, Twist};
use vs_geometry::Pose2;
use vs_ipc_types::DriveFault;

/// `[drive.serial]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialConfig {
    /// The port (`[drive.serial.link]`).
    pub link: LinkConfig,
    /// The base's geometry (`[drive.serial.base]`).
    pub base: DiffDrive,
}

/// The serial drive.
pub struct SerialBase {
    gate: CommandGate,
    link: SerialLink,
    base: DiffDrive,
    odometry: Pose2,
    last_ticks: Option<(i32, i32)>,
}

impl SerialBase {
    /// Connects (or keeps retrying) and starts odometry at `pose`.
    pub fn new(cfg: SerialConfig, limits: LimitsConfig, pose: Pose2, deadline_ns: u64) -> Self {
        Self {
            gate: CommandGate::new(limits, deadline_ns),
            link: SerialLink::new(cfg.link),
            base: cfg.base,
            odometry: pose,
            last_ticks: None,
        }
    }

    /// A command arrived; see [`CommandGate::on_command`].
    pub fn on_command(&mut self, cmd: Twist, now_ns: u64) {
        self.gate.on_command(cmd, now_ns);
    }

    /// A holding command arrived; see [`CommandGate::on_hold`].
    pub fn on_hold(&mut self, now_ns: u64) {
        self.gate.on_hold(now_ns);
    }

    /// One control step: takes in the board's reports (odometry, faults), then sends
    /// the wheel speeds of the gated command. Returns the velocity commanded to the
    /// wheels.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        for status in self.link.poll(Duration::ZERO) {
            if let Some((l0, r0)) = self.last_ticks {
                // Encoder counts wrap: the difference in wrapping arithmetic is right.
                let (dl, dr) = (
                    i64::from(status.left_ticks.wrapping_sub(l0)),
                    i64::from(status.right_ticks.wrapping_sub(r0)),
                );
                self.odometry = self.base.integrate(
                    &self.odometry,
                    self.base.ticks_to_m(dl),
                    self.base.ticks_to_m(dr),
                );
            }
            self.last_ticks = Some((status.left_ticks, status.right_ticks));
            self.gate.set_motor_fault(status.flags.any_fault());
        }
        // No valid report within the timeout: treat as a motor fault (stop).
        if !self.link.healthy() {
            self.gate.set_motor_fault(true);
            self.last_ticks = None;
        }
        let applied = self.gate.step(dt_s, now_ns);
        let (l, r) = self.base.wheel_speeds_rad_s(applied);
        let to_mrad = |w: f64| {
            (w * 1000.0)
                .round()
                .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
        };
        self.link.send(to_mrad(l), to_mrad(r));
        applied
    }

    /// The pose from wheel odometry.
    pub fn odometry(&self) -> Pose2 {
        self.odometry
    }

    /// The command last accepted.
    pub fn command(&self) -> Twist {
        self.gate.command()
    }

    /// The velocity commanded to the wheels in the last step.
    pub fn applied(&self) -> Twist {
        self.gate.applied()
    }

    /// The fault state ([`DriveFault::MotorFault`] also while the link is down).
    pub fn fault(&self) -> DriveFault {
        self.gate.fault()
    }

    /// The link's counters.
    pub fn counters(&self) -> LinkCounters {
        self.link.counters
    }
}
