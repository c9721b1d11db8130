//! Drive -> everyone (the simulated camera renders from `true_pose`).

use crate::header::{MessageHeader, StageStamps};
use crate::pose::PoseMsg;
use crate::wire::WireEnum;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Why the drive is not executing commands.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[repr(u32)]
pub enum DriveFault {
    /// Executing commands.
    #[default]
    None,
    /// No fresh command within the deadline (none arrived, or the newest was issued
    /// longer ago than the deadline): stopped.
    CommandTimeout,
    /// A command had a NaN or infinite component: stopped.
    NonFiniteCommand,
    /// The motor board reports a motor or driver fault: stopped.
    MotorFault,
    /// The motor board reports its emergency stop pressed: stopped.
    EmergencyStop,
    /// The motor board reports over-current: stopped.
    OverCurrent,
    /// No valid status from the motor board within its timeout: stopped.
    LinkDown,
    /// A board fault has cleared, and the drive stays stopped until it is re-armed
    /// (`vservo rearm`, [`crate::RearmRequest`]).
    AwaitingRearm,
}

crate::wire_code!(
    DriveFault,
    "vs::DriveFault",
    [
        None,
        CommandTimeout,
        NonFiniteCommand,
        MotorFault,
        EmergencyStop,
        OverCurrent,
        LinkDown,
        AwaitingRearm
    ]
);

impl DriveFault {
    /// Whether this is a fault of the motor board that latches: after it clears, the
    /// drive waits for a re-arm.
    pub fn latches(self) -> bool {
        matches!(
            self,
            DriveFault::MotorFault | DriveFault::EmergencyStop | DriveFault::OverCurrent
        )
    }

    /// Whether control must hold: the drive will not execute commands until something
    /// other than a fresh command changes (a board fault, or a pending re-arm).
    pub fn blocks_commands(self) -> bool {
        self.latches() || matches!(self, DriveFault::LinkDown | DriveFault::AwaitingRearm)
    }
}

/// The drive's state, published at its own rate.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::DriveState")]
#[repr(C)]
pub struct DriveState {
    /// Sequence and the stamps of the command last applied.
    pub header: MessageHeader,
    /// The stamps of the *first* command applied that was computed from the newest
    /// frame (control computes several from each frame: one the moment its
    /// measurement arrives, then one per tick). The per-stage latency is measured on
    /// these: from a frame's capture to the first command from it at the motors.
    #[serde(default)]
    pub frame_stamps: StageStamps,
    /// Ground-truth pose (simulated drive only; equal to `odometry` on hardware).
    pub true_pose: PoseMsg,
    /// Pose integrated from wheel odometry.
    pub odometry: PoseMsg,
    /// The command last received, m/s.
    pub commanded_v_m_s: f64,
    /// The command last received, rad/s.
    pub commanded_omega_rad_s: f64,
    /// The velocity applied after limits and dead zone, m/s.
    pub applied_v_m_s: f64,
    /// The velocity applied after limits and dead zone, rad/s.
    pub applied_omega_rad_s: f64,
    /// Fault state.
    pub fault: WireEnum<DriveFault>,
    /// When this state was published, ns of `CLOCK_MONOTONIC`.
    pub published_ns: u64,
    /// Commands refused since the drive started because they were issued longer ago
    /// than the deadline (`control_out_ns`), or stamped in the future.
    pub stale_commands_refused: u64,
    /// Commands refused because they did not carry the session token the drive was
    /// started with: another process holds the command publisher.
    pub foreign_commands_refused: u64,
    /// Commands refused because a field was not a valid value (a `bool` byte that is
    /// neither 0 nor 1).
    pub malformed_commands_refused: u64,
}
