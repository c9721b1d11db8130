//! The single source of truth for every channel of the visual-servoing pipeline: the
//! messages (one file each, `#[repr(C)]`, [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend),
//! an explicit type name), the service names, and one `open_*` helper per service that
//! both ends call, so publisher and subscriber can never disagree on the type or the
//! quality-of-service settings.
//!
//! Data flow: camera -> [`ImageFrame`] -> vision -> [`EpipoleMeasurement`] -> control
//! -> [`VelocityCommand`] -> drive -> [`DriveState`] (back to the simulated camera).
//!
//! ```
//! use vs_ipc_types::{VelocityCommand, MessageHeader};
//! let cmd = VelocityCommand { header: MessageHeader::new(7), v_m_s: 0.2, omega_rad_s: -0.1, step: 2, holding: false.into(), hold_source: Default::default(), session_token: 0 };
//! let json = serde_json::to_string(&cmd).unwrap();
//! assert_eq!(serde_json::from_str::<VelocityCommand>(&json).unwrap(), cmd);
//! ```
#![warn(missing_docs)]

pub mod clock;
pub mod drive_state;
pub mod epipole_measurement;
pub mod event_loop;
pub mod header;
pub mod heartbeat;
pub mod image_frame;
pub mod link_status;
pub mod periodic_timer;
pub mod pose;
pub mod rearm_request;
pub mod services;
pub mod servo_cycle;
pub mod session;
pub mod shutdown;
pub mod ticks;
pub mod velocity_command;
pub mod wire;

pub use clock::monotonic_ns;
pub use drive_state::{DriveFault, DriveState};
pub use epipole_measurement::{
    EpipoleMeasurement, MeasurementMethod, MeasurementStatus, MAX_FEATURES,
};
pub use header::{rebase_ns, MessageHeader, StageStamps};
pub use heartbeat::{Heartbeat, HeartbeatSender, ProcessRole, HEARTBEAT_PERIOD_MS};
pub use image_frame::{
    ImageFrame, PixelFormat, DEFAULT_HEIGHT_PX, DEFAULT_WIDTH_PX, IMAGE_CAPACITY_BYTES,
    MAX_HEIGHT_PX, MAX_WIDTH_PX,
};
pub use link_status::LinkStatus;
pub use periodic_timer::PeriodicTimer;
pub use pose::PoseMsg;
pub use rearm_request::RearmRequest;
pub use servo_cycle::ServoCycleRequest;
pub use ticks::{TickCounter, TickCounts};
pub use velocity_command::{HoldSource, VelocityCommand};
pub use wire::{WireBool, WireEnum};
