//! Every process -> the supervisor: "I am alive", with the process's tick accounting.
//!
//! Each process beats from its main loop (not from a helper thread), so a process
//! that is stopped (SIGSTOP), deadlocked or spinning in one callback stops beating,
//! and the supervisor takes it for hung (`[supervisor] hang_timeout_ms`).

use crate::ticks::TickCounts;
use crate::wire::WireEnum;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Which process beats.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum ProcessRole {
    /// `vs-camera`.
    #[default]
    Camera,
    /// `vs-vision`.
    Vision,
    /// `vs-control`.
    Control,
    /// `vs-drive`.
    Drive,
    /// `vs-link`: the Zenoh link to another host.
    Link,
    /// `vs-ros2-robot`: the simulated robot on the ROS 2 graph.
    Ros2Robot,
}

crate::wire_code!(
    ProcessRole,
    "vs::ProcessRole",
    [Camera, Vision, Control, Drive, Link, Ros2Robot]
);

impl ProcessRole {
    /// The short name the supervisor uses (`camera`, `vision`, `control`, `drive`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Camera => "camera",
            Self::Vision => "vision",
            Self::Control => "control",
            Self::Drive => "drive",
            Self::Link => "link",
            Self::Ros2Robot => "ros2-robot",
        }
    }
}

/// One heartbeat.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::Heartbeat")]
#[repr(C)]
pub struct Heartbeat {
    /// The process that beats.
    pub role: WireEnum<ProcessRole>,
    /// Its process id: a beat from an older generation (a process being replaced) is
    /// not the new one's.
    pub pid: u32,
    /// Beats of this process so far, from 0.
    pub sequence: u64,
    /// When it was sent, ns of the monotonic clock.
    pub published_ns: u64,
    /// The process's fixed-rate ticks and the ones it missed (control's 200 Hz, the
    /// drive's 1 kHz; zero for camera and vision), since it started.
    pub ticks: TickCounts,
}

/// How often every process beats, ms. The supervisor's hang timeout must be several
/// of these.
pub const HEARTBEAT_PERIOD_MS: u64 = 100;

/// A process's heartbeat publisher: [`Self::beat_if_due`] from the main loop.
pub struct HeartbeatSender {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Heartbeat, ()>,
    beat: Heartbeat,
    next_ns: u64,
}

impl HeartbeatSender {
    /// Joins the heartbeat service as `role`.
    pub fn new(node: &Node<ipc::Service>, role: ProcessRole) -> Result<Self, String> {
        let publisher = crate::services::open_heartbeats(node)
            .map_err(|e| e.to_string())?
            .publisher_builder()
            .create()
            .map_err(|e| format!("publish heartbeats: {e:?}"))?;
        Ok(Self {
            publisher,
            beat: Heartbeat {
                role: role.into(),
                pid: std::process::id(),
                ..Heartbeat::default()
            },
            next_ns: 0,
        })
    }

    /// Sends a beat carrying `ticks` if [`HEARTBEAT_PERIOD_MS`] has passed since the
    /// last one (the first call always sends).
    pub fn beat_if_due(&mut self, ticks: TickCounts) -> Result<(), String> {
        let now = crate::monotonic_ns();
        if now < self.next_ns {
            return Ok(());
        }
        self.next_ns = now + HEARTBEAT_PERIOD_MS * 1_000_000;
        self.beat.published_ns = now;
        self.beat.ticks = ticks;
        self.publisher
            .send_copy(self.beat)
            .map_err(|e| format!("send heartbeat: {e:?}"))?;
        self.beat.sequence += 1;
        Ok(())
    }
}
