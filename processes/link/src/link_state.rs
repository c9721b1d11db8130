//! What the link's threads share: whether the peer is there, the estimate of its
//! clock, and the counts, read by the main loop into [`LinkStatus`].

use crate::clock_estimate::{ClockEstimate, ClockSample};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use vs_ipc_types::LinkStatus;

/// The link's shared state.
#[derive(Debug, Default)]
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
    clock: Mutex<ClockEstimate>,
}

impl LinkState {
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

    /// A clock probe's answer.
    pub fn add_clock_sample(&self, sample: ClockSample) {
        self.lock_clock().add(sample);
    }

    /// The estimate of the peer's clock, while the peer is there.
    pub fn clock(&self) -> Option<ClockSample> {
        if !self.connected() {
            return None;
        }
        self.lock_clock().best()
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
        let clock = self.clock();
        let n = |a: &AtomicU64| a.load(Ordering::SeqCst);
        LinkStatus {
            published_ns: now_ns,
            peer_connected: self.connected().into(),
            clock_synced: clock.is_some().into(),
            clock_offset_ns: clock.map_or(0, |c| c.offset_ns),
            clock_rtt_ns: clock.map_or(0, |c| c.rtt_ns),
            peer_losses: n(&self.losses),
            peer_returns: n(&self.returns),
            sent: n(&self.sent),
            received: n(&self.received),
            malformed: n(&self.malformed),
            unsynced_dropped: n(&self.unsynced_dropped),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn losses_and_returns_are_counted_and_the_clock_forgotten() {
        let s = LinkState::default();
        assert_eq!(s.clock(), None);
        s.on_peer_up();
        s.add_clock_sample(ClockSample {
            offset_ns: 5,
            rtt_ns: 10,
        });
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
    }
}
