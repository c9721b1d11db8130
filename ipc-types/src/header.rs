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
