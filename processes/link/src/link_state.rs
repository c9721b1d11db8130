//! What the link's threads share: whether the peer is there, the estimate of its
//! clock, and the counts, read by the main loop into [`LinkStatus`].

use crate::clock_estimate::{ClockEstimate, ClockSample, PeerClock};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use vs_ipc_types::{monotonic_ns, LinkStatus};

/// The link's shared state.
#[derive(Debug)]
pub struct LinkState {
    connected: AtomicBool,
    ever_lost: AtomicBool,
    changed: AtomicBool,
    losses: AtomicU64,
    returns: AtomicU64,
    /// Messages sent to the peer.
    pub sent: AtomicU64,
    /// Messages received and published here.
    pub received: AtomicU64,
    /// Messages refused (fingerprint or decoding).
    pub malformed: AtomicU64,
    /// Messages dropped before the peer's clock was known.
    pub unsynced_dropped: AtomicU64,
    /// Messages replaced by a newer one of their service before they were published.
    pub superseded: AtomicU64,
    clock: Mutex<ClockEstimate>,
}

impl LinkState {
    /// The state of a link that discards clock probes slower than `max_rtt_ns`.
    pub fn new(max_rtt_ns: u64) -> Self {
        Self {
            connected: AtomicBool::new(false),
            ever_lost: AtomicBool::new(false),
            changed: AtomicBool::new(false),
            losses: AtomicU64::new(0),
            returns: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            received: AtomicU64::new(0),
            malformed: AtomicU64::new(0),
            unsynced_dropped: AtomicU64::new(0),
            superseded: AtomicU64::new(0),
            clock: Mutex::new(ClockEstimate::new(max_rtt_ns)),
        }
    }

    /// The peer's liveliness token appeared.
    pub fn on_peer_up(&self) {
        if !self.connected.swap(true, Ordering::SeqCst) {
            if self.ever_lost.load(Ordering::SeqCst) {
                self.returns.fetch_add(1, Ordering::SeqCst);
            }
            self.changed.store(true, Ordering::SeqCst);
        }
    }

    /// The peer's token went (its link exited, or its lease ran out). Its clock is
    /// forgotten: what comes back may be a rebooted machine.
    pub fn on_peer_down(&self) {
        if self.connected.swap(false, Ordering::SeqCst) {
            self.ever_lost.store(true, Ordering::SeqCst);
            self.losses.fetch_add(1, Ordering::SeqCst);
            self.changed.store(true, Ordering::SeqCst);
        }
        self.lock_clock().reset();
    }

    /// Whether the peer is there.
    pub fn connected(&self) -> bool {
        self.connected.load(Ordering::SeqCst)
    }

    /// A clock probe's answer; `false` when it was discarded (too slow).
    pub fn add_clock_sample(&self, sample: ClockSample) -> bool {
        self.lock_clock().add(sample)
    }

    /// A clock probe that no answer came back to within the bound.
    pub fn add_unanswered_probe(&self) {
        self.lock_clock().add_unanswered();
    }

    /// The estimate of the peer's clock now, while the peer is there.
    pub fn clock(&self) -> Option<PeerClock> {
        self.clock_at(monotonic_ns())
    }

    /// The estimate of the peer's clock at `now_ns`, while the peer is there.
    pub fn clock_at(&self, now_ns: u64) -> Option<PeerClock> {
        if !self.connected() {
            return None;
        }
        self.lock_clock().best(now_ns)
    }

    /// Whether the peer came or went since the last call.
    pub fn take_changed(&self) -> bool {
        self.changed.swap(false, Ordering::SeqCst)
    }

    fn lock_clock(&self) -> std::sync::MutexGuard<'_, ClockEstimate> {
        // A poisoned lock only means a thread panicked holding it; the estimate
        // itself is always consistent.
        self.clock.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The status to publish, stamped `now_ns`.
    pub fn status(&self, now_ns: u64) -> LinkStatus {
        let clock = self.clock_at(now_ns);
        let discarded = self.lock_clock().discarded();
        let n = |a: &AtomicU64| a.load(Ordering::SeqCst);
        LinkStatus {
            published_ns: now_ns,
            peer_connected: self.connected().into(),
            clock_synced: clock.is_some().into(),
            clock_offset_ns: clock.map_or(0, |c| c.offset_ns),
            clock_rtt_ns: clock.map_or(0, |c| c.rtt_ns),
            clock_error_ns: clock.map_or(0, |c| c.error_ns),
            clock_probes_discarded: discarded,
            peer_losses: n(&self.losses),
            peer_returns: n(&self.returns),
            sent: n(&self.sent),
            received: n(&self.received),
            malformed: n(&self.malformed),
            unsynced_dropped: n(&self.unsynced_dropped),
            superseded: n(&self.superseded),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn losses_and_returns_are_counted_and_the_clock_forgotten() {
        let s = LinkState::new(1_000_000);
        assert_eq!(s.clock(), None);
        s.on_peer_up();
        assert!(s.add_clock_sample(ClockSample {
            offset_ns: 5,
            rtt_ns: 10,
            taken_ns: monotonic_ns(),
        }));
        assert!(
            !s.add_clock_sample(ClockSample {
                offset_ns: 5_000_000_000,
                rtt_ns: 2_000_000,
                taken_ns: monotonic_ns(),
            }),
            "over the bound"
        );
        assert_eq!(s.clock().unwrap().offset_ns, 5);
        assert!(s.take_changed());
        s.on_peer_up();
        assert!(!s.take_changed(), "no change");
        s.on_peer_down();
        assert_eq!(s.clock(), None);
        s.on_peer_up();
        assert_eq!(s.clock(), None, "a returning peer is probed anew");
        let st = s.status(1);
        assert_eq!((st.peer_losses, st.peer_returns), (1, 1));
        assert!(st.peer_connected.is_true());
        assert!(!st.clock_synced.is_true());
        assert_eq!(st.clock_probes_discarded, 1);
    }
}
