//! Where the controller is in the scheme, and why it may be holding the robot still.

use serde::{Deserialize, Serialize};

/// The controller's phase. [`Phase::step`] maps it to the paper's step number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Nothing decided yet (before the first measurement).
    Start,
    /// Step 1, eq. (7): rotate on the epipole difference.
    OrientEpipolar,
    /// Step 1, Remark 1: rotate on the homography's heading error.
    OrientHomography,
    /// Remark 1 continued: oriented but `y = 0`, so drive forward until `e_du` is
    /// finite.
    Advance,
    /// Step 2, Remark 3(i), eq. (31): displace a zero `e_au`.
    Preliminary,
    /// Step 2, eq. (30): zero both epipoles.
    ZeroEpipoles,
    /// Step 2, Remark 3(ii): `e_du` is zero; pure rotation zeroes `e_au`.
    AlignRotation,
    /// Step 2 of `three-step-reverse`: turn to the backing heading
    /// ([`crate::reverse`]).
    ReverseTurn,
    /// ... back straight to the desired optical axis.
    ReverseBack,
    /// ... turn back to the desired orientation.
    ReverseAlign,
    /// Step 3, eq. (32): translate to the goal.
    Approach,
    /// Converged: zero command.
    Done,
}

impl Phase {
    /// The paper's step number: 1, 2 or 3 (0 before the start, 4 when done).
    pub fn step(self) -> u8 {
        match self {
            Phase::Start => 0,
            Phase::OrientEpipolar | Phase::OrientHomography | Phase::Advance => 1,
            Phase::Preliminary
            | Phase::ZeroEpipoles
            | Phase::AlignRotation
            | Phase::ReverseTurn
            | Phase::ReverseBack
            | Phase::ReverseAlign => 2,
            Phase::Approach => 3,
            Phase::Done => 4,
        }
    }
}

/// Why the controller commands zero velocity while not done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HoldReason {
    /// No valid measurement has arrived yet, or vision reported none.
    NoMeasurement,
    /// The newest valid measurement is older than the timeout.
    StaleMeasurement,
    /// The current step needs epipoles, and none are usable.
    MissingEpipoles,
    /// The current step needs the homography rotation, and there is none.
    MissingRotation,
    /// Step 3 needs the feature error, and there is none.
    MissingFeatures,
    /// A law produced a non-finite value, or `dt` was not a positive number.
    NonFinite,
    /// The drive reports that it is not executing commands: a command timeout, a
    /// rejected command, a motor-board fault (emergency stop, motor fault,
    /// over-current), or one that has cleared and awaits a re-arm.
    DriveFault,
    /// No drive state within `drive_state_timeout_ms`: the drive is frozen or gone.
    DriveSilent,
    /// The phase logic did not settle within one tick. Cannot happen with the
    /// handovers as written; the robot is held rather than left to a runaway loop.
    PhaseLoop,
}
