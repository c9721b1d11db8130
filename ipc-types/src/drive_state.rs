//! Drive -> everyone (the simulated camera renders from `true_pose`).

use crate::header::MessageHeader;
use crate::pose::PoseMsg;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Why the drive is not executing commands.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::DriveFault")]
#[repr(C)]
pub enum DriveFault {
    /// Executing commands.
    #[default]
    None,
    /// No command within the deadline: stopped.
    CommandTimeout,
    /// A command had a NaN or infinite component: stopped.
    NonFiniteCommand,
    /// The motor controller reported a fault.
    MotorFault,
}

/// The drive's state, published at its own rate.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::DriveState")]
#[repr(C)]
pub struct DriveState {
    /// Sequence and the stamps of the command last applied.
    pub header: MessageHeader,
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
    pub fault: DriveFault,
}
