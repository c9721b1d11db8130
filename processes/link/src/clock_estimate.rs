//! The peer's clock in ours. Each host stamps with its own `CLOCK_MONOTONIC`, which
//! has another zero on another machine; a stamp that crosses the link is moved to this
//! host's clock by the estimated offset, so that control's staleness limit and the
//! latency report read it right.
//!
//! The estimate is Cristian's: the link asks the peer for its clock at `t0` and has
//! the answer `peer_ns` at `t1`; then `offset = peer_ns - (t0 + t1) / 2`, within half
//! the round trip `t1 - t0`. Of the recent probes, the one with the shortest round
//! trip gives the estimate (a probe delayed on one leg only is the one that errs).

use std::collections::VecDeque;

/// One probe's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClockSample {
    /// The peer's clock minus ours, ns.
    pub offset_ns: i64,
    /// The probe's round trip, ns: the offset is within half of it.
    pub rtt_ns: u64,
}

impl ClockSample {
    /// The sample of a probe sent at `t0_ns` and answered with `peer_ns` at `t1_ns`
    /// (ours, ours, the peer's). `None` when `t1_ns < t0_ns`.
    pub fn from_probe(t0_ns: u64, peer_ns: u64, t1_ns: u64) -> Option<Self> {
        let rtt_ns = t1_ns.checked_sub(t0_ns)?;
        let midpoint = i128::from(t0_ns) + i128::from(rtt_ns / 2);
        let offset = i128::from(peer_ns) - midpoint;
        Some(Self {
            offset_ns: i64::try_from(offset).ok()?,
            rtt_ns,
        })
    }
}

/// The recent probes and the estimate they give.
#[derive(Debug, Clone, Default)]
pub struct ClockEstimate {
    recent: VecDeque<ClockSample>,
}

/// How many recent probes the estimate chooses from (at the default 200 ms, 1.6 s).
pub const PROBE_WINDOW: usize = 8;

impl ClockEstimate {
    /// Adds a probe's answer.
    pub fn add(&mut self, sample: ClockSample) {
        if self.recent.len() == PROBE_WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(sample);
    }

    /// Forgets every probe: the peer was lost, and the host that comes back may have
    /// rebooted (a new clock).
    pub fn reset(&mut self) {
        self.recent.clear();
    }

    /// The estimate: the recent probe with the shortest round trip, if any.
    pub fn best(&self) -> Option<ClockSample> {
        self.recent.iter().copied().min_by_key(|s| s.rtt_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_symmetric_probe_gives_the_offset_exactly() {
        // The peer is 1 s ahead; 100 us each way.
        let t0 = 5_000_000;
        let peer = t0 + 100_000 + 1_000_000_000;
        let t1 = t0 + 200_000;
        let s = ClockSample::from_probe(t0, peer, t1).unwrap();
        assert_eq!(s.offset_ns, 1_000_000_000);
        assert_eq!(s.rtt_ns, 200_000);
        assert_eq!(ClockSample::from_probe(10, 0, 5), None, "time ran back");
    }

    #[test]
    fn the_shortest_round_trip_wins_and_a_reset_forgets() {
        let mut e = ClockEstimate::default();
        assert_eq!(e.best(), None);
        // A probe delayed 5 ms on the way back errs by 2.5 ms; the prompt one by none.
        e.add(ClockSample::from_probe(0, 1_000 + 50_000, 5_100_000).unwrap());
        e.add(
            ClockSample::from_probe(10_000_000, 10_000_000 + 1_000 + 50_000, 10_100_000).unwrap(),
        );
        let best = e.best().unwrap();
        assert_eq!(best.rtt_ns, 100_000);
        assert_eq!(best.offset_ns, 1_000);
        for k in 0..PROBE_WINDOW as u64 {
            e.add(ClockSample {
                offset_ns: 7,
                rtt_ns: 1_000_000 + k,
            });
        }
        assert_eq!(
            e.best().unwrap().offset_ns,
            7,
            "old probes leave the window"
        );
        e.reset();
        assert_eq!(e.best(), None);
    }
}
