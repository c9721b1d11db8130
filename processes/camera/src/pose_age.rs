//! The simulated camera renders only a pose the drive reported recently. A real camera
//! always images the present; the simulated one images the newest drive state it
//! received, and that state can stop arriving while the rest of the pipeline runs on:
//! over the two-host link, after a reconnection the PC drops what the robot sends until
//! its clock is synchronised again (96 and 141 messages over two reconnections in two
//! runs of `two_hosts_a_third_host_without_the_pinned_certificate_...`, against 2 and
//! 11 on the robot's side), while the robot, synchronised sooner, already acts on the
//! PC's measurements. Frames of that frozen
//! pose, stamped with the time they were rendered, would pass control's age check and
//! steer the robot on where it was. Past [`PoseAgeGate`]'s limit the camera sends
//! nothing, as a camera that has gone quiet: vision reports no frame and control holds.

/// Whether the newest drive pose is recent enough to render.
#[derive(Debug, Clone)]
pub struct PoseAgeGate {
    max_age_ns: u64,
    /// Frames not rendered since the pose went stale (0 while fresh).
    skipped_in_stretch: u64,
    /// Frames not rendered since the start.
    skipped_total: u64,
}

impl PoseAgeGate {
    /// A pose older than `max_age_ms` (by its `published_ns`, on this host's clock) is
    /// not rendered.
    pub fn new(max_age_ms: u64) -> Self {
        Self {
            max_age_ns: max_age_ms.saturating_mul(1_000_000),
            skipped_in_stretch: 0,
            skipped_total: 0,
        }
    }

    /// Whether to render a frame at `now_ns` from a pose published at `published_ns`
    /// (both ns of `CLOCK_MONOTONIC`). A stamp in the future (a clock offset that
    /// overshot) counts as fresh: the age check is against a frozen pose, not clock
    /// error. Logs where a stale stretch starts and ends.
    pub fn admit(&mut self, published_ns: u64, now_ns: u64) -> bool {
        let age_ns = now_ns.saturating_sub(published_ns);
        if age_ns <= self.max_age_ns {
            if self.skipped_in_stretch > 0 {
                tracing::info!(
                    skipped = self.skipped_in_stretch,
                    "the drive's pose is fresh again; rendering"
                );
                self.skipped_in_stretch = 0;
            }
            return true;
        }
        if self.skipped_in_stretch == 0 {
            tracing::warn!(
                age_ms = age_ns as f64 * 1e-6,
                max_age_ms = self.max_age_ns as f64 * 1e-6,
                "the drive's newest pose is stale; sending no frames until a fresh one arrives"
            );
        }
        self.skipped_in_stretch += 1;
        self.skipped_total += 1;
        false
    }

    /// Frames not rendered because the pose was stale, since the start.
    pub fn skipped_total(&self) -> u64 {
        self.skipped_total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_pose_within_the_limit_is_rendered_and_one_past_it_is_not() {
        let mut g = PoseAgeGate::new(100);
        assert!(g.admit(1_000 * MS, 1_000 * MS));
        assert!(g.admit(1_000 * MS, 1_100 * MS), "exactly at the limit");
        assert!(!g.admit(1_000 * MS, 1_100 * MS + 1));
        assert!(!g.admit(1_000 * MS, 2_000 * MS));
        assert_eq!(g.skipped_total(), 2);
        assert!(g.admit(2_000 * MS, 2_010 * MS), "a fresh pose again");
        assert!(!g.admit(2_000 * MS, 2_200 * MS));
        assert_eq!(g.skipped_total(), 3);
    }

    #[test]
    fn a_stamp_ahead_of_the_clock_is_not_stale() {
        let mut g = PoseAgeGate::new(100);
        assert!(g.admit(5_000 * MS, 4_990 * MS));
    }
}
