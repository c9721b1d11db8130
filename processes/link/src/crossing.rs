//! What a message needs to cross the link: its local service, its Zenoh key, its
//! encoding, and its stamps moved to the receiving host's clock.
//!
//! Messages cross encoded (JSON, over serde: the wire types' flags and enums read
//! either form, which needs a self-describing format), not as raw shared-memory
//! bytes: a
//! peer built with another layout is refused by a fingerprint (the type's name and its
//! shared-memory size) instead of being read as garbage, and no padding byte crosses.

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use serde::{de::DeserializeOwned, Serialize};
use vs_deployment::CrossingService;
use vs_ipc_types::services::{
    open_command_events, open_drive_state, open_epipole_measurements, open_measurement_events,
    open_velocity_commands, OpenEventError, OpenServiceError,
};
use vs_ipc_types::{rebase_ns, DriveState, EpipoleMeasurement, VelocityCommand};

/// The version of the link's keys and encoding; a peer of another version hears
/// nothing on ours.
pub const KEY_ROOT: &str = "vs/link/v1";

/// The Zenoh key a service crosses on.
pub fn data_key(service: CrossingService) -> String {
    format!("{KEY_ROOT}/data/{}", service.name())
}

/// The key a host's link answers clock probes on.
pub fn clock_key(host: &str) -> String {
    format!("{KEY_ROOT}/clock/{host}")
}

/// The key of a host's liveliness token: present while its link runs and is reachable.
pub fn alive_key(host: &str) -> String {
    format!("{KEY_ROOT}/alive/{host}")
}

/// A message type that crosses the link.
pub trait Crossing:
    Copy + std::fmt::Debug + Serialize + DeserializeOwned + ZeroCopySend + 'static
{
    /// Which service it is.
    const SERVICE: CrossingService;
    /// Its iceoryx2 service, opened with the QoS every process uses.
    fn open(
        node: &Node<ipc::Service>,
    ) -> Result<PortFactory<ipc::Service, Self, ()>, OpenServiceError>;
    /// The event service that wakes its subscribers, if it has one.
    fn open_events(
        node: &Node<ipc::Service>,
    ) -> Option<Result<EventFactory<ipc::Service>, OpenEventError>>;
    /// The message with every stamp of the peer's clock moved to ours.
    fn to_local_clock(self, peer_minus_local_ns: i64) -> Self;
    /// The message as it may leave this host: what must stay here (the session
    /// token) zeroed. Applied both when sending and when receiving.
    fn without_secrets(self) -> Self {
        self
    }
}

/// The fingerprint both ends must agree on: the type's iceoryx2 name and size.
pub fn fingerprint<T: Crossing>() -> String {
    // SAFETY: `type_name` only returns the name declared with the type.
    let name = unsafe { <T as ZeroCopySend>::type_name() };
    format!("{name}/{}", std::mem::size_of::<T>())
}

/// Why a received payload was refused.
#[derive(Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Another fingerprint (or none): a peer built with another layout.
    Fingerprint(String),
    /// The bytes do not decode as the type.
    Decode(String),
}

/// The bytes that cross for `msg`.
pub fn encode<T: Crossing>(msg: &T) -> serde_json::Result<Vec<u8>> {
    serde_json::to_vec(msg)
}

/// The message in `bytes`, if its fingerprint is ours and it decodes.
pub fn decode<T: Crossing>(fingerprint_seen: Option<&[u8]>, bytes: &[u8]) -> Result<T, Refusal> {
    let ours = fingerprint::<T>();
    match fingerprint_seen {
        Some(f) if f == ours.as_bytes() => {}
        other => {
            return Err(Refusal::Fingerprint(other.map_or("none".into(), |f| {
                String::from_utf8_lossy(f).into_owned()
            })))
        }
    }
    serde_json::from_slice(bytes).map_err(|e| Refusal::Decode(e.to_string()))
}

impl Crossing for EpipoleMeasurement {
    const SERVICE: CrossingService = CrossingService::EpipoleMeasurements;
    fn open(
        node: &Node<ipc::Service>,
    ) -> Result<PortFactory<ipc::Service, Self, ()>, OpenServiceError> {
        open_epipole_measurements(node)
    }
    fn open_events(
        node: &Node<ipc::Service>,
    ) -> Option<Result<EventFactory<ipc::Service>, OpenEventError>> {
        Some(open_measurement_events(node))
    }
    fn to_local_clock(mut self, offset: i64) -> Self {
        self.header.stamps = self.header.stamps.to_local_clock(offset);
        self
    }
}

impl Crossing for VelocityCommand {
    const SERVICE: CrossingService = CrossingService::VelocityCommands;
    fn open(
        node: &Node<ipc::Service>,
    ) -> Result<PortFactory<ipc::Service, Self, ()>, OpenServiceError> {
        open_velocity_commands(node)
    }
    fn open_events(
        node: &Node<ipc::Service>,
    ) -> Option<Result<EventFactory<ipc::Service>, OpenEventError>> {
        Some(open_command_events(node))
    }
    fn to_local_clock(mut self, offset: i64) -> Self {
        self.header.stamps = self.header.stamps.to_local_clock(offset);
        self
    }
    /// The session token is what the drive obeys; it never leaves the host (the other
    /// host reads the step and convergence, not the token).
    fn without_secrets(self) -> Self {
        self.without_session_token()
    }
}

impl Crossing for DriveState {
    const SERVICE: CrossingService = CrossingService::DriveState;
    fn open(
        node: &Node<ipc::Service>,
    ) -> Result<PortFactory<ipc::Service, Self, ()>, OpenServiceError> {
        open_drive_state(node)
    }
    fn open_events(
        _: &Node<ipc::Service>,
    ) -> Option<Result<EventFactory<ipc::Service>, OpenEventError>> {
        None
    }
    fn to_local_clock(mut self, offset: i64) -> Self {
        self.header.stamps = self.header.stamps.to_local_clock(offset);
        self.frame_stamps = self.frame_stamps.to_local_clock(offset);
        self.published_ns = rebase_ns(self.published_ns, offset);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_ipc_types::{MessageHeader, StageStamps};

    #[test]
    fn a_message_crosses_whole_and_lands_in_our_clock() {
        let mut m = DriveState {
            header: MessageHeader::new(9),
            published_ns: 2_000_000,
            applied_v_m_s: 0.25,
            ..DriveState::default()
        };
        m.frame_stamps = StageStamps {
            capture_ns: 1_000_000,
            ..StageStamps::default()
        };
        let bytes = encode(&m).unwrap();
        let f = fingerprint::<DriveState>();
        let back: DriveState = decode(Some(f.as_bytes()), &bytes).unwrap();
        assert_eq!(back, m);
        let local = back.to_local_clock(500_000);
        assert_eq!(local.published_ns, 1_500_000);
        assert_eq!(local.frame_stamps.capture_ns, 500_000);
        assert_eq!(local.frame_stamps.vision_out_ns, 0, "unset stays unset");
        assert_eq!(local.applied_v_m_s, 0.25);
    }

    #[test]
    fn another_layout_or_garbage_is_refused() {
        let bytes = encode(&VelocityCommand::default()).unwrap();
        let theirs = fingerprint::<DriveState>();
        assert!(matches!(
            decode::<VelocityCommand>(Some(theirs.as_bytes()), &bytes),
            Err(Refusal::Fingerprint(_))
        ));
        assert!(matches!(
            decode::<VelocityCommand>(None, &bytes),
            Err(Refusal::Fingerprint(_))
        ));
        let ours = fingerprint::<VelocityCommand>();
        assert!(matches!(
            decode::<VelocityCommand>(Some(ours.as_bytes()), &bytes[..3]),
            Err(Refusal::Decode(_))
        ));
    }

    #[test]
    fn keys_are_versioned_and_per_host() {
        assert_eq!(
            data_key(CrossingService::EpipoleMeasurements),
            "vs/link/v1/data/epipole_measurements"
        );
        assert_eq!(clock_key("robot"), "vs/link/v1/clock/robot");
        assert_eq!(alive_key("pc"), "vs/link/v1/alive/pc");
    }
}
