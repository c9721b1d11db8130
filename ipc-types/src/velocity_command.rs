//! Control -> drive.

use crate::header::MessageHeader;
use crate::wire::{WireBool, WireEnum};

/// Why a command holds the robot, as far as a replay needs to know: the controller's
/// own decision (which replaying its inputs reproduces), or the drive's state (which
/// a replay of measurements cannot see).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u32)]
pub enum HoldSource {
    /// Not holding.
    #[default]
    None,
    /// The controller holds (no, stale or invalid input; see its hold reason).
    Controller,
    /// The drive reports a fault: it is not executing commands.
    DriveFault,
    /// No drive state within control's `drive_state_timeout_ms`.
    DriveSilent,
}

crate::wire_code!(
    HoldSource,
    "vs::HoldSource",
    [None, Controller, DriveFault, DriveSilent]
);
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
    /// Why it holds ([`HoldSource::None`] when it does not).
    pub hold_source: WireEnum<HoldSource>,
    /// The run's session token ([`crate::session`]): a drive started with a token acts
    /// only on commands that carry it; 0 when control was started without one.
    pub session_token: u64,
}

impl VelocityCommand {
    /// The command as it may leave its host, or be written down: the session token
    /// zeroed (the link, recordings and the live view carry it so).
    pub fn without_session_token(self) -> Self {
        Self {
            session_token: 0,
            ..self
        }
    }
}
