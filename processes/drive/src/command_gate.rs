//! What every drive backend does with commands before they reach the motors: the
//! deadline, NaN rejection, holds, and the hard velocity and acceleration limits.

use vs_control::{LimitsConfig, Twist};
use vs_ipc_types::DriveFault;
use vs_sim::Actuator;

/// Commands in, the velocity the motors may apply out.
#[derive(Debug, Clone)]
pub struct CommandGate {
    actuator: Actuator,
    deadline_ns: u64,
    command: Twist,
    last_command_ns: Option<u64>,
    fault: DriveFault,
    motor_fault: bool,
    applied: Twist,
}

impl CommandGate {
    /// At rest, stopping when no command has arrived for `deadline_ns`.
    pub fn new(limits: LimitsConfig, deadline_ns: u64) -> Self {
        Self {
            actuator: Actuator::new(limits),
            deadline_ns,
            command: Twist::ZERO,
            last_command_ns: None,
            fault: DriveFault::CommandTimeout,
            motor_fault: false,
            applied: Twist::ZERO,
        }
    }

    /// A command arrived at `now_ns`. A NaN or infinite component stops the robot
    /// and sets [`DriveFault::NonFiniteCommand`] until the next valid command.
    pub fn on_command(&mut self, cmd: Twist, now_ns: u64) {
        if cmd.is_finite() {
            self.command = cmd;
            self.last_command_ns = Some(now_ns);
            if !self.motor_fault {
                self.fault = DriveFault::None;
            }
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
        if !self.motor_fault {
            self.fault = DriveFault::None;
        }
        self.actuator.stop();
    }

    /// The motor controller reports a fault (or the link to it is down): stop until
    /// it clears.
    pub fn set_motor_fault(&mut self, faulty: bool) {
        self.motor_fault = faulty;
        if faulty {
            self.fault = DriveFault::MotorFault;
        } else if self.fault == DriveFault::MotorFault {
            self.fault = DriveFault::None;
        }
    }

    /// The velocity to apply for the next `dt_s`, at time `now_ns`: the command within
    /// the limits, or zero (braking at once) when it is stale or a fault is set.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let fresh = self
            .last_command_ns
            .is_some_and(|t| now_ns.saturating_sub(t) <= self.deadline_ns);
        if !fresh && self.fault == DriveFault::None {
            self.fault = DriveFault::CommandTimeout;
        }
        self.applied = if fresh && !self.motor_fault {
            self.actuator.step(self.command, dt_s)
        } else {
            self.actuator.stop();
            Twist::ZERO
        };
        self.applied
    }

    /// The command last accepted.
    pub fn command(&self) -> Twist {
        self.command
    }

    /// The velocity of the last step.
    pub fn applied(&self) -> Twist {
        self.applied
    }

    /// The fault state.
    pub fn fault(&self) -> DriveFault {
        self.fault
    }
}
