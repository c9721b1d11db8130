//! Control -> drive.

use crate::header::MessageHeader;
use crate::wire::WireBool;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// A unicycle velocity command from the control process.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::VelocityCommand")]
#[repr(C)]
pub struct VelocityCommand {
    /// Sequence and stage stamps (copied from the measurement it was computed from).
    pub header: MessageHeader,
    /// Linear velocity, m/s (the paper's `v_1`).
    pub v_m_s: f64,
    /// Angular velocity, rad/s, counter-clockwise positive (`v_2`).
    pub omega_rad_s: f64,
    /// The paper's step (1-3; 0 before the start, 4 when converged).
    pub step: u32,
    /// The controller is holding the robot still (stale or invalid input): the drive
    /// brakes at once.
    pub holding: WireBool,
    /// The run's session token ([`crate::session`]): a drive started with a token acts
    /// only on commands that carry it; 0 when control was started without one.
    pub session_token: u64,
}
