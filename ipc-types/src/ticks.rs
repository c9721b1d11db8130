//! Tick accounting of a fixed-rate loop: how many ticks were due and how many of them
//! were missed.
//!
//! Tick `k` is due at `origin + k T`: the loops tick on a [`crate::PeriodicTimer`]
//! (a timerfd), whose phase does not drift. A wake-up at `now` runs the tick `k` nearest below
//! it (`k = floor((now - origin + T/4) / T)`, so a wake-up a hair early still counts as
//! its own tick). Every tick due since the previous wake-up but this one never ran:
//! missed. This one is missed if it runs more than half a period late. A second
//! wake-up within the same period (a measurement event between ticks) is no tick.
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Ticks due and ticks missed since the loop started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::TickCounts")]
#[repr(C)]
pub struct TickCounts {
    /// Ticks that were due.
    pub ticks: u64,
    /// Of those, ticks that ran more than half a period late or not at all.
    pub missed: u64,
}

/// Counts the ticks of a loop with period `period_ns` whose tick 0 is due at
/// `origin_ns`.
#[derive(Debug, Clone)]
pub struct TickCounter {
    period_ns: u64,
    origin_ns: u64,
    last_tick: Option<u64>,
    counts: TickCounts,
}

impl TickCounter {
    /// A counter for a loop with this period, ns (at least 1), started at `origin_ns`.
    pub fn new(period_ns: u64, origin_ns: u64) -> Self {
        Self {
            period_ns: period_ns.max(1),
            origin_ns,
            last_tick: None,
            counts: TickCounts::default(),
        }
    }

    /// The loop woke for its tick at `now_ns`. Returns the ticks missed by this
    /// wake-up (0 when it ran on time, or when no new tick was due).
    pub fn on_tick(&mut self, now_ns: u64) -> u64 {
        let t = self.period_ns;
        let elapsed = now_ns.saturating_sub(self.origin_ns);
        let k = (elapsed + t / 4) / t;
        let late_ns = elapsed as i128 - (k * t) as i128;
        let due = match self.last_tick {
            Some(last) if k <= last => return 0,
            Some(last) => k - last,
            None => k + 1,
        };
        self.last_tick = Some(k);
        let missed = (due - 1) + u64::from(2 * late_ns > t as i128);
        self.counts.ticks += due;
        self.counts.missed += missed;
        missed
    }

    /// The counts so far.
    pub fn counts(&self) -> TickCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: u64 = 5_000_000;

    #[test]
    fn a_loop_on_time_within_half_a_period_misses_nothing() {
        let origin = 1_000_000;
        let mut c = TickCounter::new(T, origin);
        for k in 0..1000u64 {
            // From 0.2 T early to 0.45 T late around the schedule.
            let jitter = (k % 14) as i64 * (T as i64 / 20) - 4 * (T as i64 / 20);
            let now = (origin + k * T) as i64 + jitter;
            assert_eq!(c.on_tick(now as u64), 0, "tick {k}");
        }
        assert_eq!(
            c.counts(),
            TickCounts {
                ticks: 1000,
                missed: 0
            }
        );
    }

    #[test]
    fn late_and_skipped_ticks_are_missed_and_extra_wake_ups_are_not_ticks() {
        let mut c = TickCounter::new(T, 0);
        assert_eq!(c.on_tick(0), 0);
        assert_eq!(c.on_tick(T), 0);
        // A measurement event between ticks: no tick.
        assert_eq!(c.on_tick(T + T / 2), 0);
        // Tick 2 runs 0.6 T late.
        assert_eq!(c.on_tick(2 * T + 6 * T / 10), 1);
        // Ticks 3 and 4 never run; tick 5 on time.
        assert_eq!(c.on_tick(5 * T + T / 10), 2);
        assert_eq!(
            c.counts(),
            TickCounts {
                ticks: 6,
                missed: 3
            }
        );
        // A loop that runs 10% slow loses ticks, and they are counted.
        let mut now = 5 * T + T / 10;
        for _ in 0..100 {
            now += 11 * T / 10;
            c.on_tick(now);
        }
        let counts = c.counts();
        assert_eq!(counts.ticks, 6 + 110);
        assert!(counts.missed >= 3 + 10, "{counts:?}");
    }
}
