//! ROS time and the local monotonic clock.
//!
//! ROS stamps are wall-clock times (`CLOCK_REALTIME`); the pipeline's stamps and its
//! staleness limits are `CLOCK_MONOTONIC`. A stamp is carried over by its age: the
//! message is as old on the monotonic clock as it is on the wall clock. A stamp
//! from the future (a publisher's clock ahead of this host's) is taken as "now",
//! never as younger than now; a stamp of 0 (a publisher that does not stamp) is
//! "now" too, and the caller is told so.

use crate::messages::Time;

/// The wall clock now, as ROS time.
pub fn ros_now() -> Time {
    Time::from_ns(wall_ns())
}

/// The wall clock now, ns since the Unix epoch.
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// A stamp carried onto the monotonic clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LocalStamp {
    /// The stamp, ns of the monotonic clock.
    pub monotonic_ns: u64,
    /// The message's age, ns (0 when it was from the future or unstamped).
    pub age_ns: u64,
    /// The stamp was 0: the publisher does not stamp.
    pub unstamped: bool,
    /// The stamp was ahead of this host's wall clock.
    pub from_the_future: bool,
}

/// `stamp` carried onto the monotonic clock, given both clocks' readings now.
pub fn to_monotonic(stamp: Time, wall_now_ns: u64, monotonic_now_ns: u64) -> LocalStamp {
    let stamp_ns = stamp.as_ns();
    let unstamped = stamp_ns == 0;
    let from_the_future = !unstamped && stamp_ns > wall_now_ns;
    let age_ns = if unstamped {
        0
    } else {
        wall_now_ns.saturating_sub(stamp_ns)
    };
    LocalStamp {
        monotonic_ns: monotonic_now_ns.saturating_sub(age_ns),
        age_ns,
        unstamped,
        from_the_future,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_age_on_the_wall_clock_is_the_age_on_the_monotonic_clock() {
        let wall = 1_700_000_000_000_000_000;
        let s = to_monotonic(Time::from_ns(wall - 30_000_000), wall, 5_000_000_000);
        assert_eq!(s.monotonic_ns, 4_970_000_000);
        assert_eq!(s.age_ns, 30_000_000);
        assert!(!s.unstamped && !s.from_the_future);
    }

    #[test]
    fn a_stamp_from_the_future_or_none_is_now_never_younger() {
        let wall = 1_700_000_000_000_000_000;
        let f = to_monotonic(Time::from_ns(wall + 1_000_000_000), wall, 5_000_000_000);
        assert_eq!((f.monotonic_ns, f.from_the_future), (5_000_000_000, true));
        let u = to_monotonic(Time::default(), wall, 5_000_000_000);
        assert_eq!((u.monotonic_ns, u.unstamped), (5_000_000_000, true));
    }
}
