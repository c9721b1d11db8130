//! Drive backend `serial`: a motor-controller board behind a serial port.
//!
//! - [`frame`]: the documented binary protocol (framing, CRC, sequence numbers);
//! - [`kinematics`]: `(v, omega)` to wheel speeds, encoder counts to odometry;
//! - [`port`]: the port, raw;
//! - [`link`]: validation, timeouts and reconnection;
//! - [`board_sim`]: a simulated board on a pseudo-terminal, for tests and dry runs;
//! - [`SerialBase`]: the drive the process runs, with the same command gate as the
//!   simulated one.

pub mod board_sim;
pub mod frame;
pub mod kinematics;
pub mod link;
pub mod port;

use crate::command_gate::{CommandGate, RearmRefused, Verdict};
use frame::StatusFlags;
use kinematics::DiffDrive;
use link::{LinkCounters, SerialLink, SerialLinkConfig};
use serde::{Deserialize, Serialize};
use std::time::Duration;
use vs_geometry::Pose2;
use vs_geometry::{LimitsConfig, Twist};
use vs_ipc_types::DriveFault;

/// `[drive.serial]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialConfig {
    /// The port (`[drive.serial.link]`).
    pub link: SerialLinkConfig,
    /// The base's geometry (`[drive.serial.base]`).
    pub base: DiffDrive,
}

/// The drive fault a board's status flags mean, the most urgent first; `None` when
/// no flag that stops the robot is set ([`StatusFlags::WATCHDOG`] only says the board
/// stopped itself for lack of commands).
pub fn board_fault(flags: StatusFlags) -> Option<DriveFault> {
    if flags.0 & StatusFlags::EMERGENCY_STOP != 0 {
        Some(DriveFault::EmergencyStop)
    } else if flags.0 & StatusFlags::OVER_CURRENT != 0 {
        Some(DriveFault::OverCurrent)
    } else if flags.0 & StatusFlags::MOTOR_FAULT != 0 {
        Some(DriveFault::MotorFault)
    } else {
        None
    }
}

/// The serial drive. Dropping it writes a zero wheel command to the board, so every
/// way out of the drive process (a signal, an error return, a panic) leaves the
/// board commanded to zero, not at its last setpoint until its own watchdog fires.
pub struct SerialBase {
    gate: CommandGate,
    link: SerialLink,
    base: DiffDrive,
    odometry: Pose2,
    last_ticks: Option<(i32, i32)>,
    /// When `last_ticks` was reported, ns.
    last_ticks_ns: u64,
    /// Fastest a wheel rim can move, m/s, from the limits.
    max_wheel_m_s: f64,
    encoder_jumps: u64,
}

impl SerialBase {
    /// Connects (or keeps retrying) and starts odometry at `pose`.
    ///
    /// The limits' dead zone is not applied: it describes how the simulated motors
    /// lose small commands (`vs_geometry::Actuator`), and control already pre-compensates
    /// for it. Subtracting it here as well cancelled that compensation on real
    /// hardware, and the robot could stall short of the goal.
    pub fn new(cfg: SerialConfig, limits: LimitsConfig, pose: Pose2, deadline_ns: u64) -> Self {
        let limits = LimitsConfig {
            dead_zone_v_m_s: 0.0,
            dead_zone_omega_rad_s: 0.0,
            ..limits
        };
        let max_wheel_m_s =
            limits.v_max_m_s + limits.omega_max_rad_s * cfg.base.track_width_m / 2.0;
        Self {
            gate: CommandGate::new(limits, deadline_ns),
            link: SerialLink::new(cfg.link),
            base: cfg.base,
            odometry: pose,
            last_ticks: None,
            last_ticks_ns: 0,
            max_wheel_m_s,
            encoder_jumps: 0,
        }
    }

    /// A command issued at `issued_ns` arrived at `now_ns`; see
    /// [`CommandGate::on_command`].
    pub fn on_command(&mut self, cmd: Twist, issued_ns: u64, now_ns: u64) -> Verdict {
        self.gate.on_command(cmd, issued_ns, now_ns)
    }

    /// A holding command arrived; see [`CommandGate::on_hold`].
    pub fn on_hold(&mut self, issued_ns: u64, now_ns: u64) -> Verdict {
        self.gate.on_hold(issued_ns, now_ns)
    }

    /// Re-arms after a latched board fault has cleared; see [`CommandGate::rearm`].
    pub fn rearm(&mut self) -> Result<(), RearmRefused> {
        self.gate.rearm()
    }

    /// Brakes now and writes a zero wheel command to the board.
    pub fn stop_now(&mut self) {
        self.gate.on_hold(0, 0);
        self.gate.step(0.0, u64::MAX);
        self.link.send(0, 0);
    }

    /// One control step: takes in the board's reports (odometry, faults), then sends
    /// the wheel speeds of the gated command. Returns the velocity commanded to the
    /// wheels.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let entered = std::time::Instant::now();
        let polled = self.link.poll(Duration::ZERO);
        if polled.resynchronised {
            // The board restarted: its encoder counts start afresh too.
            self.last_ticks = None;
        }
        for status in polled.statuses {
            if let Some((l0, r0)) = self.last_ticks {
                // Encoder counts wrap: the difference in wrapping arithmetic is right.
                let (dl, dr) = (
                    self.base
                        .ticks_to_m(i64::from(status.left_ticks.wrapping_sub(l0))),
                    self.base
                        .ticks_to_m(i64::from(status.right_ticks.wrapping_sub(r0))),
                );
                // More than the wheels can roll since the last report (twice the
                // fastest rim speed, plus a centimetre): the counts restarted (a
                // board reset), and that difference is no motion.
                let dt_s = now_ns.saturating_sub(self.last_ticks_ns) as f64 * 1e-9;
                let plausible_m = 2.0 * self.max_wheel_m_s * dt_s + 0.01;
                if dl.abs() > plausible_m || dr.abs() > plausible_m {
                    self.encoder_jumps += 1;
                } else {
                    self.odometry = self.base.integrate(&self.odometry, dl, dr);
                }
            }
            self.last_ticks = Some((status.left_ticks, status.right_ticks));
            self.last_ticks_ns = now_ns;
            // Every status, in order: a fault that set and cleared within one poll
            // still latches.
            self.gate.set_board_fault(board_fault(status.flags));
        }
        // No valid report within the timeout: stopped until the board reports again.
        if !self.link.healthy() {
            self.gate.set_board_fault(Some(DriveFault::LinkDown));
            self.last_ticks = None;
        }
        let applied = self.gate.step(dt_s, now_ns);
        let (l, r) = self.base.wheel_speeds_rad_s(applied);
        let to_mrad = |w: f64| {
            (w * 1000.0)
                .round()
                .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
        };
        // Judged again just before the write, on the time this step has taken: a
        // freeze during the poll (SIGSTOP, a stall) must not send a command that went
        // stale meanwhile (the freeze test in `tests/integration/safety.rs` saw one such frame in
        // about six runs). What remains is the few instructions before the write; the
        // board's own watchdog covers those.
        let send_ns = now_ns.saturating_add(entered.elapsed().as_nanos() as u64);
        let (l, r) = if applied != Twist::ZERO && !self.gate.command_fresh_at(send_ns) {
            (0.0, 0.0)
        } else {
            (l, r)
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

    /// The fault state ([`DriveFault::LinkDown`] while the link is down).
    pub fn fault(&self) -> DriveFault {
        self.gate.fault()
    }

    /// Encoder reports that jumped further than the wheels can roll (a board that
    /// restarted its counts), left out of odometry.
    pub fn encoder_jumps(&self) -> u64 {
        self.encoder_jumps
    }

    /// The link's counters.
    pub fn counters(&self) -> LinkCounters {
        self.link.counters
    }
}

impl Drop for SerialBase {
    fn drop(&mut self) {
        self.stop_now();
    }
}
