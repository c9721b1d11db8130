//! The link process (`vs-link`) -> the supervisor and tools: whether the other host is
//! reachable, the estimate of its clock, and what crossed.

use crate::wire::WireBool;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// The state of this host's link to its peer, published every 100 ms and on every
/// change of `peer_connected`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::LinkStatus")]
#[repr(C)]
pub struct LinkStatus {
    /// When this status was published (this host's `CLOCK_MONOTONIC`), ns.
    pub published_ns: u64,
    /// The peer's link is reachable (its Zenoh liveliness token is present).
    pub peer_connected: WireBool,
    /// The peer's clock is estimated; until it is, nothing received is published
    /// here (its stamps could not be read in this host's clock).
    pub clock_synced: WireBool,
    /// The peer's `CLOCK_MONOTONIC` minus ours, ns (valid when `clock_synced`).
    pub clock_offset_ns: i64,
    /// The round trip of the probe that gave the estimate, ns.
    pub clock_rtt_ns: u64,
    /// The bound on the estimate's error, ns (half that round trip and the drift
    /// since); received stamps are moved toward "older" by it.
    pub clock_error_ns: u64,
    /// Clock probes discarded for a round trip over `link.clock_max_rtt_ms`, or not
    /// answered within it.
    pub clock_probes_discarded: u64,
    /// Times the peer was lost since this process started.
    pub peer_losses: u64,
    /// Times it came back after a loss.
    pub peer_returns: u64,
    /// Messages sent to the peer.
    pub sent: u64,
    /// Messages received from the peer and published here.
    pub received: u64,
    /// Messages received that did not decode as their service's type (another build's
    /// layout): refused.
    pub malformed: u64,
    /// Messages received before the peer's clock was known: dropped.
    pub unsynced_dropped: u64,
    /// Messages received that a newer one of their service replaced before they were
    /// published (a burst, or a flood): only the newest is published.
    pub superseded: u64,
}
