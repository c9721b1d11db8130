//! Service names and the `open_*` helpers that both ends of each channel call.

use crate::{
    DriveState, EpipoleMeasurement, Heartbeat, ImageFrame, LinkStatus, RearmRequest,
    ServoCycleRequest, VelocityCommand,
};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use thiserror::Error;

/// Camera frames.
pub const IMAGE_FRAMES: &str = "vs/camera/frames";
/// Vision measurements.
pub const EPIPOLE_MEASUREMENTS: &str = "vs/vision/epipoles";
/// Velocity commands.
pub const VELOCITY_COMMANDS: &str = "vs/control/velocity";
/// Drive state.
pub const DRIVE_STATE: &str = "vs/drive/state";
/// Re-arm requests to the drive (`vservo rearm`).
pub const REARM_REQUESTS: &str = "vs/drive/rearm";
/// Every process's heartbeat, to the supervisor.
pub const HEARTBEATS: &str = "vs/heartbeat";
/// The link's state (`vs-link`), to the supervisor.
pub const LINK_STATUS: &str = "vs/link/status";
/// New servoing cycles of a soak test, to the simulated drive and control.
pub const SERVO_CYCLES: &str = "vs/sim/cycle";

/// Why a service could not be opened.
#[derive(Debug, Error)]
pub enum OpenServiceError {
    /// The name is not a valid iceoryx2 service name.
    #[error("invalid service name {name}: {reason}")]
    Name {
        /// The name.
        name: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The resource prefix is not a valid file-name part.
    #[error("invalid iceoryx2 prefix {prefix:?}: {reason}")]
    Prefix {
        /// The prefix.
        prefix: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The service exists with other settings, or shared memory failed.
    #[error("open service {name}: {source:?}")]
    Open {
        /// The name.
        name: &'static str,
        /// iceoryx2's error.
        source: PublishSubscribeOpenOrCreateError,
    },
}

/// An iceoryx2 configuration whose resources all carry `prefix` (`iox2_` by default):
/// how deployments and tests running side by side stay apart.
pub fn config_with_prefix(prefix: &str) -> Result<Config, OpenServiceError> {
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| OpenServiceError::Prefix {
            prefix: prefix.to_string(),
            reason: format!("{e:?}"),
        })?;
    Ok(config)
}

/// Quality of service of one channel.
struct Qos {
    /// Samples a subscriber queues; newer ones displace older (safe overflow).
    buffer: usize,
    /// Samples delivered to a late subscriber.
    history: usize,
    subscribers: usize,
    /// Samples a subscriber may hold at once.
    borrowed: usize,
    /// Publishers at once (1 but for the heartbeats).
    publishers: usize,
}

fn open<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    name: &'static str,
    qos: Qos,
) -> Result<PortFactory<ipc::Service, T, ()>, OpenServiceError> {
    let service_name = ServiceName::new(name).map_err(|e| OpenServiceError::Name {
        name,
        reason: format!("{e:?}"),
    })?;
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(qos.buffer)
        .history_size(qos.history)
        .max_publishers(qos.publishers)
        .max_subscribers(qos.subscribers)
        .subscriber_max_borrowed_samples(qos.borrowed)
        .open_or_create()
        .map_err(|source| OpenServiceError::Open { name, source })
}

/// Camera frames: vision only ever wants the newest, so each subscriber queues 2 and a
/// late subscriber gets none. A subscriber may hold 2: the newest it has, while it
/// receives the next to see whether that is newer still. With 1, the second receive
/// of a drain failed (`ExceedsMaxBorrows`) exactly when vision fell behind, and vision
/// exited. With two subscribers and a publisher that loans one frame at a time, the
/// pool is `2 * (2 + 2) + 1 = 9` samples of 2.8 MB (25 MB: frames of up to 1280x720
/// RGB), instead of iceoryx2's default of about 34 (94 MB).
pub fn open_image_frames(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, ImageFrame, ()>, OpenServiceError> {
    open(
        node,
        IMAGE_FRAMES,
        Qos {
            buffer: 2,
            history: 0,
            subscribers: 2,
            borrowed: 2,
            publishers: 1,
        },
    )
}

/// Samples each subscriber of the small channels (measurements, commands, drive
/// state) queues: 320 ms of commands at 200 Hz. The processes drain their queue on
/// every wake-up, so the depth only matters to a recorder that falls behind for a
/// moment: `vservo replay` needs every command and measurement.
pub const SMALL_CHANNEL_BUFFER: usize = 64;

/// Vision measurements to control (and recorders).
pub fn open_epipole_measurements(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, EpipoleMeasurement, ()>, OpenServiceError> {
    open(
        node,
        EPIPOLE_MEASUREMENTS,
        Qos {
            buffer: SMALL_CHANNEL_BUFFER,
            history: 1,
            subscribers: 4,
            borrowed: 2,
            publishers: 1,
        },
    )
}

/// Velocity commands to the drive (and recorders).
pub fn open_velocity_commands(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, VelocityCommand, ()>, OpenServiceError> {
    open(
        node,
        VELOCITY_COMMANDS,
        Qos {
            buffer: SMALL_CHANNEL_BUFFER,
            history: 0,
            subscribers: 4,
            borrowed: 2,
            publishers: 1,
        },
    )
}

/// Drive state to the simulated camera, control, the supervisor, and tools
/// (`vservo rearm`, tests).
pub fn open_drive_state(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, DriveState, ()>, OpenServiceError> {
    open(
        node,
        DRIVE_STATE,
        Qos {
            buffer: SMALL_CHANNEL_BUFFER,
            history: 1,
            subscribers: 6,
            borrowed: 2,
            publishers: 1,
        },
    )
}

/// Re-arm requests to the drive: one operator at a time, and the newest request only.
pub fn open_rearm_requests(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, RearmRequest, ()>, OpenServiceError> {
    open(
        node,
        REARM_REQUESTS,
        Qos {
            buffer: 4,
            history: 0,
            subscribers: 2,
            borrowed: 1,
            publishers: 1,
        },
    )
}

/// Heartbeats: each of the four processes publishes, and a process being replaced
/// may still hold its publisher while its successor opens one, hence 8.
pub fn open_heartbeats(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, Heartbeat, ()>, OpenServiceError> {
    open(
        node,
        HEARTBEATS,
        Qos {
            buffer: SMALL_CHANNEL_BUFFER,
            history: 0,
            subscribers: 4,
            borrowed: 2,
            publishers: 8,
        },
    )
}

/// The link's state: the newest to a late subscriber. Two publishers: a link being
/// replaced may still hold its port while its successor opens one.
pub fn open_link_status(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, LinkStatus, ()>, OpenServiceError> {
    open(
        node,
        LINK_STATUS,
        Qos {
            buffer: SMALL_CHANNEL_BUFFER,
            history: 1,
            subscribers: 4,
            borrowed: 2,
            publishers: 2,
        },
    )
}

/// Servo-cycle requests (`vservo soak`): the newest only.
pub fn open_servo_cycles(
    node: &Node<ipc::Service>,
) -> Result<PortFactory<ipc::Service, ServoCycleRequest, ()>, OpenServiceError> {
    open(
        node,
        SERVO_CYCLES,
        Qos {
            buffer: 4,
            history: 0,
            subscribers: 4,
            borrowed: 1,
            publishers: 1,
        },
    )
}

/// Camera "frame published" events, so that vision sleeps in a WaitSet until a frame
/// arrives instead of polling.
pub const FRAME_EVENTS: &str = "vs/camera/frames/ready";
/// Control "command published" events, so that the drive can watch the command
/// deadline in a WaitSet.
pub const COMMAND_EVENTS: &str = "vs/control/velocity/ready";
/// Vision "measurement published" events, so that control computes the command the
/// moment a measurement arrives instead of at its next tick.
pub const MEASUREMENT_EVENTS: &str = "vs/vision/epipoles/ready";

/// Why an event service could not be opened.
#[derive(Debug, Error)]
#[error("open event service {name}: {reason}")]
pub struct OpenEventError {
    /// The name.
    pub name: &'static str,
    /// iceoryx2's reason.
    pub reason: String,
}

fn open_event(
    node: &Node<ipc::Service>,
    name: &'static str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, OpenEventError> {
    let service_name = ServiceName::new(name).map_err(|e| OpenEventError {
        name,
        reason: format!("{e:?}"),
    })?;
    node.service_builder(&service_name)
        .event()
        .max_notifiers(2)
        .max_listeners(4)
        .open_or_create()
        .map_err(|e| OpenEventError {
            name,
            reason: format!("{e:?}"),
        })
}

/// The camera's frame events (notifier: camera; listener: vision).
pub fn open_frame_events(
    node: &Node<ipc::Service>,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, OpenEventError> {
    open_event(node, FRAME_EVENTS)
}

/// Control's command events (notifier: control; listener: drive).
pub fn open_command_events(
    node: &Node<ipc::Service>,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, OpenEventError> {
    open_event(node, COMMAND_EVENTS)
}

/// Vision's measurement events (notifier: vision; listener: control).
pub fn open_measurement_events(
    node: &Node<ipc::Service>,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, OpenEventError> {
    open_event(node, MEASUREMENT_EVENTS)
}

/// Removes what processes that died without cleaning up (SIGKILL) left in shared
/// memory under `config`'s prefix, so that a restarted process can take their place.
/// Returns how many dead nodes were cleaned.
pub fn remove_dead_nodes(config: &Config) -> usize {
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    });
    dead.into_iter()
        .filter(|view| view.clone().try_remove_stale_resources().is_ok())
        .count()
}

/// Why a process could not join the deployment's shared memory.
#[derive(Debug, Error)]
pub enum ProcessNodeError {
    /// The prefix is not a valid file-name part.
    #[error(transparent)]
    Prefix(#[from] OpenServiceError),
    /// iceoryx2 could not create the node.
    #[error("create node: {0}")]
    Node(String),
}

/// What every process does first: the configuration of `prefix`, the resources of
/// dead nodes removed (under systemd no supervisor cleans up after a crash, so a
/// restarted process does), and its node.
pub fn process_node(prefix: &str) -> Result<Node<ipc::Service>, ProcessNodeError> {
    let config = config_with_prefix(prefix)?;
    let cleaned = remove_dead_nodes(&config);
    if cleaned > 0 {
        tracing::warn!(cleaned, prefix, "removed the resources of dead nodes");
    }
    NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|e| ProcessNodeError::Node(format!("{e:?}")))
}
