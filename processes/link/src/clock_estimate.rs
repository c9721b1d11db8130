//! The peer's clock in ours. Each host stamps with its own `CLOCK_MONOTONIC`, which
//! has another zero on another machine; a stamp that crosses the link is moved to this
//! host's clock by the estimated offset, so that control's staleness limit and the
//! latency report read it right.
//!
//! The estimate is Cristian's: the link asks the peer for its clock at `t0` and has
//! the answer `peer_ns` at `t1`; then `offset = peer_ns - (t0 + t1) / 2`, within half
//! the round trip `t1 - t0` whichever leg was slow. Of the recent probes, the one with
//! the smallest error bound gives the estimate. Probes slower than a stated bound are
//! discarded, so the error is bounded; the bound grows with the probe's age by the
//! clocks' worst relative drift; and a stamp is moved by the offset *plus* the bound
//! ([`PeerClock::safe_offset_ns`]), so a message is never judged younger than it is:
//! control's staleness limit holds in true time, and is at most stricter by the
//! bound's double.

use std::collections::VecDeque;

/// The worst relative drift of two `CLOCK_MONOTONIC`s, parts per million (two
/// crystal oscillators of ±100 ppm each; an NTP-disciplined clock is far better).
pub const DRIFT_PPM: u64 = 200;

/// One probe's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClockSample {
    /// The peer's clock minus ours, ns.
    pub offset_ns: i64,
    /// The probe's round trip, ns: the offset is within half of it.
    pub rtt_ns: u64,
    /// When the answer arrived (this host's clock), ns.
    pub taken_ns: u64,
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
            taken_ns: t1_ns,
        })
    }

    /// The bound on this sample's error at `now_ns`, ns: half the round trip (rounded
    /// up), and the drift since it was taken.
    pub fn error_ns(&self, now_ns: u64) -> u64 {
        let age_ns = now_ns.saturating_sub(self.taken_ns);
        self.rtt_ns.div_ceil(2) + age_ns / 1_000_000 * DRIFT_PPM
    }
}

/// The estimate of the peer's clock at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeerClock {
    /// The peer's clock minus ours, ns.
    pub offset_ns: i64,
    /// The true offset is within this of `offset_ns`, ns.
    pub error_ns: u64,
    /// The round trip of the probe it came from, ns.
    pub rtt_ns: u64,
}

impl PeerClock {
    /// The offset that moves a peer's stamp to the earliest time on this host's clock
    /// that it can be (`local = peer - offset`, with the largest offset possible): a
    /// message moved by it is judged at least as old as it is, and at most older by
    /// `2 * error_ns`.
    pub fn safe_offset_ns(&self) -> i64 {
        self.offset_ns
            .saturating_add(i64::try_from(self.error_ns).unwrap_or(i64::MAX))
    }
}

/// The recent probes and the estimate they give.
#[derive(Debug, Clone)]
pub struct ClockEstimate {
    recent: VecDeque<ClockSample>,
    max_rtt_ns: u64,
    discarded: u64,
}

/// How many recent probes the estimate chooses from (at the default 200 ms, 1.6 s).
pub const PROBE_WINDOW: usize = 8;

impl ClockEstimate {
    /// An estimate that discards probes whose round trip exceeds `max_rtt_ns`.
    pub fn new(max_rtt_ns: u64) -> Self {
        Self {
            recent: VecDeque::with_capacity(PROBE_WINDOW),
            max_rtt_ns,
            discarded: 0,
        }
    }

    /// Adds a probe's answer; `false` (and counted) when its round trip is over the
    /// bound.
    pub fn add(&mut self, sample: ClockSample) -> bool {
        if sample.rtt_ns > self.max_rtt_ns {
            self.discarded += 1;
            return false;
        }
        if self.recent.len() == PROBE_WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(sample);
        true
    }

    /// Counts a probe that no answer came back to within the bound (the query's
    /// timeout is the bound, so a later answer is never seen).
    pub fn add_unanswered(&mut self) {
        self.discarded += 1;
    }

    /// Probes discarded for their round trip, or unanswered within the bound.
    pub fn discarded(&self) -> u64 {
        self.discarded
    }

    /// Forgets every probe: the peer was lost, and the host that comes back may have
    /// rebooted (a new clock).
    pub fn reset(&mut self) {
        self.recent.clear();
    }

    /// The estimate at `now_ns`: the recent probe with the smallest error bound then.
    pub fn best(&self, now_ns: u64) -> Option<PeerClock> {
        self.recent
            .iter()
            .map(|s| PeerClock {
                offset_ns: s.offset_ns,
                error_ns: s.error_ns(now_ns),
                rtt_ns: s.rtt_ns,
            })
            .min_by_key(|c| c.error_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_symmetric_probe_gives_the_offset_exactly() {
        // The peer is 1 s ahead; 100 us each way.
        let t0 = 5_000_000;
        let peer = t0 + 100_000 + 1_000_000_000;
        let t1 = t0 + 200_000;
        let s = ClockSample::from_probe(t0, peer, t1).unwrap();
        assert_eq!(s.offset_ns, 1_000_000_000);
        assert_eq!(s.rtt_ns, 200_000);
        assert_eq!(s.error_ns(t1), 100_000);
        assert_eq!(ClockSample::from_probe(10, 0, 5), None, "time ran back");
    }

    #[test]
    fn the_smallest_error_wins_and_a_reset_forgets() {
        let mut e = ClockEstimate::new(40 * MS);
        assert_eq!(e.best(0), None);
        // A probe delayed 5 ms on the way back errs by 2.5 ms; the prompt one by none.
        e.add(ClockSample::from_probe(0, 1_000 + 50_000, 5_100_000).unwrap());
        e.add(
            ClockSample::from_probe(10_000_000, 10_000_000 + 1_000 + 50_000, 10_100_000).unwrap(),
        );
        let best = e.best(10_100_000).unwrap();
        assert_eq!(best.rtt_ns, 100_000);
        assert_eq!(best.offset_ns, 1_000);
        for k in 0..PROBE_WINDOW as u64 {
            e.add(ClockSample {
                offset_ns: 7,
                rtt_ns: MS + k,
                taken_ns: 20 * MS,
            });
        }
        assert_eq!(
            e.best(20 * MS).unwrap().offset_ns,
            7,
            "old probes leave the window"
        );
        e.reset();
        assert_eq!(e.best(20 * MS), None);
    }

    #[test]
    fn a_slow_probe_is_discarded_and_an_old_one_loses_to_drift() {
        let mut e = ClockEstimate::new(40 * MS);
        assert!(!e.add(ClockSample::from_probe(0, 0, 41 * MS).unwrap()));
        assert_eq!((e.best(41 * MS), e.discarded()), (None, 1));
        e.add(ClockSample::from_probe(0, 0, 2 * MS).unwrap());
        // 1 s later the 2 ms probe's bound is 1 ms + 200 us; a fresh 2.2 ms one wins.
        assert_eq!(e.best(1002 * MS).unwrap().error_ns, MS + 200_000);
        e.add(ClockSample::from_probe(1000 * MS, 1, 1002 * MS + 200_000).unwrap());
        assert_eq!(e.best(1002 * MS + 200_000).unwrap().error_ns, MS + 100_000);
    }

    /// Every way a reply can be late (on the way out, at the peer, on the way back),
    /// up to the bound: a stamp moved by the safe offset is never younger than it is,
    /// and at most older by the bound; so control's 0.2 s staleness limit, read in
    /// true time, is between 0.2 s - the bound and 0.2 s, never above.
    #[test]
    fn a_delayed_reply_never_makes_a_message_look_younger() {
        let max_rtt = 40 * MS;
        let true_offset: i64 = 3_000_000_000; // the peer's clock is 3 s ahead
        for out_ms in [0u64, 1, 5, 19, 30] {
            for held_ms in [0u64, 2, 10, 25] {
                for back_ms in [0u64, 1, 7, 15] {
                    let mut e = ClockEstimate::new(max_rtt);
                    let t0 = 1_000 * MS;
                    let at_peer = t0 + out_ms * MS; // the peer reads its clock
                    let peer_ns = (at_peer as i64 + true_offset) as u64;
                    let t1 = at_peer + held_ms * MS + back_ms * MS;
                    let kept = e.add(ClockSample::from_probe(t0, peer_ns, t1).unwrap());
                    assert_eq!(kept, t1 - t0 <= max_rtt);
                    let Some(clock) = e.best(t1) else { continue };
                    // A measurement made on the peer at `t1 - age` (true time).
                    for age_ms in [0u64, 50, 199, 200] {
                        let made = t1 - age_ms * MS;
                        let peer_stamp = made as i64 + true_offset;
                        let judged_made = peer_stamp - clock.safe_offset_ns();
                        let judged_age = t1 as i64 - judged_made;
                        let true_age = (age_ms * MS) as i64;
                        assert!(
                            judged_age >= true_age,
                            "out {out_ms} held {held_ms} back {back_ms}: judged younger"
                        );
                        assert!(
                            judged_age - true_age <= max_rtt as i64 + 1,
                            "judged older by more than the bound"
                        );
                    }
                }
            }
        }
    }
}
