//! `vservo soak` -> the simulated drive and control: start a new servoing cycle.

use crate::header::MessageHeader;
use crate::pose::PoseMsg;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Moves the *simulated* robot to `initial_pose` at rest and restarts the controller
/// from step 1, so that a soak test runs cycle after cycle through the same
/// processes. The serial backend refuses it (a real robot is not teleported), and
/// both ends act only on a request that carries the run's session token.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::ServoCycleRequest")]
#[repr(C)]
pub struct ServoCycleRequest {
    /// Sequence and the request's time in `stamps.control_out_ns` (older than a
    /// second: ignored).
    pub header: MessageHeader,
    /// The cycle's number, from 1.
    pub cycle: u64,
    /// Where the simulated robot starts the cycle.
    pub initial_pose: PoseMsg,
    /// The run's session token ([`crate::session`]).
    pub session_token: u64,
}

impl ServoCycleRequest {
    /// Whether a request received at `now_ns` is from now (not older than a second,
    /// not from the future) and carries `session_token`.
    pub fn is_current(&self, now_ns: u64, session_token: u64) -> bool {
        let issued = self.header.stamps.control_out_ns;
        issued <= now_ns && now_ns - issued <= 1_000_000_000 && self.session_token == session_token
    }
}
