//! The header every message carries: a sequence number and one timestamp per stage.

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// When the data passed each stage, nanoseconds of the system-wide monotonic clock
/// (`CLOCK_MONOTONIC`, shared by all processes on the robot PC); 0 means the stage has
/// not been passed. A message copies the stamps of the message it was computed from
/// and adds its own, so the last stage sees the whole history (per-stage latency).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::StageStamps")]
#[repr(C)]
pub struct StageStamps {
    /// The camera exposed the frame (the simulated camera: it took the pose it renders
    /// from; a real one: OpenCV returned the image).
    pub capture_ns: u64,
    /// The camera published the frame (rendered or converted into shared memory, sent
    /// and signalled): `camera_out_ns - capture_ns` is the camera's own time.
    #[serde(default)]
    pub camera_out_ns: u64,
    /// Vision received the frame.
    pub vision_in_ns: u64,
    /// Vision published the measurement.
    pub vision_out_ns: u64,
    /// Control received the measurement.
    pub control_in_ns: u64,
    /// Control published the command.
    pub control_out_ns: u64,
    /// The drive applied the command.
    pub drive_applied_ns: u64,
}

/// Common message header.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::MessageHeader")]
#[repr(C)]
pub struct MessageHeader {
    /// Sequence number of this message on its channel, from 0, without gaps unless
    /// messages were lost.
    pub sequence: u64,
    /// Stage timestamps.
    pub stamps: StageStamps,
}

impl MessageHeader {
    /// A header with this sequence number and no stamps yet.
    pub const fn new(sequence: u64) -> Self {
        Self {
            sequence,
            stamps: StageStamps {
                capture_ns: 0,
                camera_out_ns: 0,
                vision_in_ns: 0,
                vision_out_ns: 0,
                control_in_ns: 0,
                control_out_ns: 0,
                drive_applied_ns: 0,
            },
        }
    }
}

impl StageStamps {
    /// The stamps of another host's clock in this host's (`CLOCK_MONOTONIC` differs
    /// between machines): each set stamp minus `peer_minus_local_ns`, the peer's clock
    /// ahead of ours as the link estimates it. An unset stamp (0) stays unset; a stamp
    /// that would fall before this clock's zero becomes 1 ns, still set.
    pub fn to_local_clock(self, peer_minus_local_ns: i64) -> Self {
        let map = |ns: u64| rebase_ns(ns, peer_minus_local_ns);
        Self {
            capture_ns: map(self.capture_ns),
            camera_out_ns: map(self.camera_out_ns),
            vision_in_ns: map(self.vision_in_ns),
            vision_out_ns: map(self.vision_out_ns),
            control_in_ns: map(self.control_in_ns),
            control_out_ns: map(self.control_out_ns),
            drive_applied_ns: map(self.drive_applied_ns),
        }
    }
}

/// One stamp of the peer's clock in ours ([`StageStamps::to_local_clock`]).
pub fn rebase_ns(ns: u64, peer_minus_local_ns: i64) -> u64 {
    if ns == 0 {
        return 0;
    }
    let local = i128::from(ns) - i128::from(peer_minus_local_ns);
    local.clamp(1, i128::from(u64::MAX)) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_move_to_the_local_clock_and_unset_ones_stay_unset() {
        let s = StageStamps {
            capture_ns: 5_000,
            vision_out_ns: 7_000,
            ..StageStamps::default()
        };
        let local = s.to_local_clock(2_000);
        assert_eq!(local.capture_ns, 3_000);
        assert_eq!(local.vision_out_ns, 5_000);
        assert_eq!(local.control_in_ns, 0);
        assert_eq!(s.to_local_clock(-2_000).capture_ns, 7_000);
        assert_eq!(
            rebase_ns(10, 1_000),
            1,
            "before this clock's zero, still set"
        );
        assert_eq!(rebase_ns(u64::MAX, -5), u64::MAX);
    }
}
