//! Operator -> drive: re-arm after a motor-board fault.

use crate::header::MessageHeader;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Asks the drive to execute commands again after a latched motor-board fault
/// (emergency stop, motor fault, over-current) has cleared. Sent by `vservo rearm`,
/// that is by a person who has checked the robot: a board fault never re-arms by
/// itself. A request while the fault is still active is refused (and logged).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::RearmRequest")]
#[repr(C)]
pub struct RearmRequest {
    /// Sequence and the request's time in `stamps.control_out_ns` (a request older
    /// than a second, or than the drive's deadline if that is longer, is ignored: it
    /// is not the operator's answer to this fault).
    pub header: MessageHeader,
    /// The run's session token ([`crate::session`]): a drive started with a token
    /// re-arms only on a request that carries it.
    pub session_token: u64,
}
