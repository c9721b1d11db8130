//! The supervisor's view of the link (`vs-link`), on a host that runs one: the peer's
//! losses and returns, counted across the link's restarts, and its clock estimate.

use anyhow::{anyhow, Result};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use vs_deployment::LinkConfig;
use vs_ipc_types::services::open_link_status;
use vs_ipc_types::{monotonic_ns, LinkStatus};

/// A link silent for this long (its process hung or gone) has lost the peer, ns.
const SILENT_NS: u64 = 500_000_000;

/// How the link is protected, as the summary says it at every run.
pub fn protection(link: &LinkConfig) -> String {
    match &link.tls {
        Some(t) => format!(
            "mutual TLS; only the peer certified as {:?} is heard",
            t.peer_common_name
        ),
        None if link.is_open_plaintext() => "INSECURE: plaintext on a network; any host that reaches the link's endpoints can steer the robot (link.insecure_plaintext_any_host_can_steer)".into(),
        None => "plaintext on loopback only".into(),
    }
}

/// The link over a run, for the summary.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct LinkSummary {
    /// How the link is protected ([`protection`]).
    pub protection: String,
    /// Times the peer was lost: its link went, this one went, or this one fell silent.
    pub peer_losses: u64,
    /// Times it came back after a loss.
    pub peer_returns: u64,
    /// Whether the peer was connected at the end.
    pub connected_at_end: bool,
    /// The last estimate of the peer's clock minus ours, ns.
    pub clock_offset_ns: Option<i64>,
    /// The round trip of that estimate, ns.
    pub clock_rtt_ns: Option<u64>,
    /// The bound on that estimate's error, ns.
    pub clock_error_ns: Option<u64>,
    /// The smallest and largest offset estimated over the run, ns.
    pub clock_offset_range_ns: Option<(i64, i64)>,
    /// Clock probes discarded for their round trip, over every link generation.
    pub clock_probes_discarded: u64,
    /// Messages sent to and received from the peer, over every link generation.
    pub sent: u64,
    /// Received and published here.
    pub received: u64,
    /// Refused: another layout, or undecodable.
    pub malformed: u64,
    /// Dropped before the peer's clock was known.
    pub unsynced_dropped: u64,
    /// Replaced by a newer message of their service before they were published.
    pub superseded: u64,
}

/// The counts of a status that a link generation restarts from zero.
const COUNTS: usize = 6;

/// Follows the link's status.
pub struct LinkWatch {
    statuses: Subscriber<ipc::Service, LinkStatus, ()>,
    connected: bool,
    ever_connected: bool,
    last_status_ns: Option<u64>,
    /// Counts of earlier link generations (each restarts from zero).
    earlier: [u64; COUNTS],
    current: [u64; COUNTS],
    summary: LinkSummary,
}

impl LinkWatch {
    /// Subscribes on `node`, for the link `link`.
    pub fn new(node: &Node<ipc::Service>, link: &LinkConfig) -> Result<Self> {
        Ok(Self {
            statuses: open_link_status(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("watch the link: {e:?}"))?,
            connected: false,
            ever_connected: false,
            last_status_ns: None,
            earlier: [0; COUNTS],
            current: [0; COUNTS],
            summary: LinkSummary {
                protection: protection(link),
                ..LinkSummary::default()
            },
        })
    }

    fn set_connected(&mut self, connected: bool) {
        if connected == self.connected {
            return;
        }
        if connected {
            if self.ever_connected {
                self.summary.peer_returns += 1;
                tracing::info!(
                    returns = self.summary.peer_returns,
                    "link: the peer is back"
                );
            } else {
                tracing::info!("link: the peer is connected");
            }
            self.ever_connected = true;
        } else {
            self.summary.peer_losses += 1;
            tracing::warn!(losses = self.summary.peer_losses, "link: the peer is lost");
        }
        self.connected = connected;
    }

    /// Drains the statuses; a link silent past [`SILENT_NS`] counts as a loss.
    pub fn poll(&mut self) -> Result<()> {
        while let Some(s) = self
            .statuses
            .receive()
            .map_err(|e| anyhow!("receive the link status: {e:?}"))?
        {
            let counts = [
                s.sent,
                s.received,
                s.malformed,
                s.unsynced_dropped,
                s.superseded,
                s.clock_probes_discarded,
            ];
            if counts.iter().zip(self.current).any(|(new, old)| *new < old) {
                // A new link generation counts from zero.
                for (e, c) in self.earlier.iter_mut().zip(self.current) {
                    *e += c;
                }
            }
            self.current = counts;
            self.last_status_ns = Some(s.published_ns);
            self.set_connected(s.peer_connected.is_true());
            if s.clock_synced.is_true() {
                self.summary.clock_offset_ns = Some(s.clock_offset_ns);
                self.summary.clock_rtt_ns = Some(s.clock_rtt_ns);
                self.summary.clock_error_ns = Some(s.clock_error_ns);
                let o = s.clock_offset_ns;
                self.summary.clock_offset_range_ns =
                    Some(match self.summary.clock_offset_range_ns {
                        Some((lo, hi)) => (lo.min(o), hi.max(o)),
                        None => (o, o),
                    });
            }
        }
        if self
            .last_status_ns
            .is_some_and(|t| monotonic_ns().saturating_sub(t) > SILENT_NS)
        {
            self.set_connected(false);
        }
        Ok(())
    }

    /// Whether the peer is connected now.
    pub fn connected(&self) -> bool {
        self.connected
    }

    /// The summary so far.
    pub fn summary(&self) -> LinkSummary {
        let total = |i: usize| self.earlier[i] + self.current[i];
        LinkSummary {
            connected_at_end: self.connected,
            sent: total(0),
            received: total(1),
            malformed: total(2),
            unsynced_dropped: total(3),
            superseded: total(4),
            clock_probes_discarded: total(5),
            ..self.summary.clone()
        }
    }
}
