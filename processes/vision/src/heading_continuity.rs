//! Temporal consistency of the measured heading: a frame whose heading (the rotation
//! between the current and the desired view, eq. 7's `theta`) jumps by more than the
//! robot can turn since the last believed frame is flagged
//! ([`MeasurementStatus::Inconsistent`](vs_ipc_types::MeasurementStatus::Inconsistent))
//! rather than acted on. The bound is physical: `max_turn_rate_rad_s` times the time
//! between the two frames' capture stamps, plus `tolerance_rad` for the measurement's
//! own noise.
//!
//! The reference is the last `window_frames` frames as measured, flagged or not, and
//! a frame is believed when it agrees with at least half of them (each within its own
//! bound). A single wrong frame disagrees with all its neighbours and is flagged; the
//! next good frame agrees with the good ones before the wrong one and is believed
//! again. A heading that has really moved to a new level (a tracker restart, a long
//! gap) is believed from its third frame there, with a window of three. Against the
//! last *believed* frame instead, a wrong frame that slipped under the bound made the
//! good frames after it look like jumps (`markers_along_path -- configs/sim-3d.toml 2
//! 1 0.3`: a frame 8.8 deg off at t = 0.43 s, then two good ones flagged).
//!
//! Only the heading is checked: it is continuous on every path of the robot. The
//! epipoles are not: their bearings move at `v / distance` and pass through infinity
//! near the singular configurations (Remark 1), so no bound holds for them close to
//! the goal.

/// The gate's tuning (`[vision.heading_continuity]`). Turn it off for frames that
/// are not one camera's sequence (a folder of unrelated stills through the `file`
/// backend): their headings jump by design.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeadingContinuityConfig {
    /// Check frames at all. Default on.
    pub enabled: bool,
    /// The robot's fastest turn, rad/s: at least `[control.limits] omega_max_rad_s`.
    /// Default 2.0, the default robot's limit.
    pub max_turn_rate_rad_s: f64,
    /// The heading's measurement noise allowed on top, rad. Default 0.035 (2 deg):
    /// the chessboard path's occasional frame 1.5 deg off near the goal axis
    /// (`configs/sim.toml`) is not a jump.
    pub tolerance_rad: f64,
    /// How many of the latest frames a new one is checked against; it must agree
    /// with at least half of them (rounded up). Default 3.
    pub window_frames: usize,
}

impl Default for HeadingContinuityConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            max_turn_rate_rad_s: 2.0,
            tolerance_rad: 0.035,
            window_frames: 3,
        }
    }
}

/// The latest frames' headings and the count of flagged ones.
#[derive(Debug, Clone)]
pub struct HeadingContinuity {
    cfg: HeadingContinuityConfig,
    /// `(capture_ns, heading_rad)` of the latest frames, oldest first, flagged or not.
    recent: std::collections::VecDeque<(u64, f64)>,
    flagged_total: u64,
}

impl HeadingContinuity {
    /// A gate with no frame yet.
    pub fn new(cfg: HeadingContinuityConfig) -> Self {
        Self {
            cfg,
            recent: std::collections::VecDeque::with_capacity(cfg.window_frames.max(1)),
            flagged_total: 0,
        }
    }

    fn consistent(&self, (t0, h0): (u64, f64), (t1, h1): (u64, f64)) -> bool {
        let dt_s = t1.abs_diff(t0) as f64 * 1e-9;
        vs_geometry::wrap_angle(h1 - h0).abs() <= self.cfg.max_turn_rate_rad_s * dt_s + self.cfg.tolerance_rad
    }

    /// Whether the heading `heading_rad` of the frame captured at `capture_ns` may be
    /// acted on. The first frame is believed.
    pub fn admit(&mut self, capture_ns: u64, heading_rad: f64) -> bool {
        let now = (capture_ns, heading_rad);
        let agreeing = self
            .recent
            .iter()
            .filter(|&&before| self.consistent(before, now))
            .count();
        let believed = !self.cfg.enabled || 2 * agreeing >= self.recent.len();
        if self.recent.len() >= self.cfg.window_frames.max(1) {
            self.recent.pop_front();
        }
        self.recent.push_back(now);
        if !believed {
            self.flagged_total += 1;
            tracing::debug!(
                heading_deg = heading_rad.to_degrees(),
                agreeing,
                of = self.recent.len() - 1,
                "a heading jump faster than the robot turns: frame flagged"
            );
        }
        believed
    }

    /// Frames flagged since the start.
    pub fn flagged_total(&self) -> u64 {
        self.flagged_total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME_NS: u64 = 33_333_333;

    fn gate() -> HeadingContinuity {
        HeadingContinuity::new(HeadingContinuityConfig::default())
    }

    #[test]
    fn a_turn_at_the_robots_rate_passes_and_a_single_jump_is_flagged() {
        let mut g = gate();
        // 2 rad/s at 30 Hz: 0.0667 rad a frame, within 2 * 0.0333 + 0.035.
        for k in 0..30u64 {
            assert!(g.admit(k * FRAME_NS, k as f64 * 0.066), "frame {k}");
        }
        let h = 29.0 * 0.066;
        assert!(!g.admit(30 * FRAME_NS, h + 0.2), "0.2 rad in one frame");
        assert!(g.admit(31 * FRAME_NS, h + 0.05), "back on the track");
        assert_eq!(g.flagged_total(), 1);
    }

    #[test]
    fn the_bound_grows_with_the_time_since_the_last_believed_frame() {
        let mut g = gate();
        assert!(g.admit(0, 0.0));
        assert!(!g.admit(FRAME_NS, 0.5));
        // Half a second later, 0.5 rad is within 2 * 0.5 + 0.035 of the believed 0.
        assert!(g.admit(15 * FRAME_NS, 0.5));
    }

    #[test]
    fn a_heading_that_moves_and_stays_is_believed_from_its_third_frame() {
        let mut g = gate();
        assert!(g.admit(0, 0.0));
        assert!(g.admit(FRAME_NS, 0.0));
        assert!(g.admit(2 * FRAME_NS, 0.0));
        assert!(!g.admit(3 * FRAME_NS, 0.3), "agrees with none of three");
        assert!(!g.admit(4 * FRAME_NS, 0.3), "agrees with one of three");
        assert!(g.admit(5 * FRAME_NS, 0.31), "agrees with two of three");
        assert!(g.admit(6 * FRAME_NS, 0.31));
        assert_eq!(g.flagged_total(), 2);
    }

    /// The case that a reference of the last believed frame got wrong: a wrong frame
    /// within the bound does not make the good frames after it jumps.
    #[test]
    fn a_wrong_frame_under_the_bound_does_not_flag_the_good_ones_after_it() {
        let mut g = gate();
        let truth = |k: u64| -0.40 + 0.035 * k as f64;
        for k in 0..4 {
            assert!(g.admit(k * FRAME_NS, truth(k)));
        }
        // 0.09 rad off: within 2 rad/s * 33 ms + 0.035 of the frame before.
        assert!(g.admit(4 * FRAME_NS, truth(4) - 0.09));
        for k in 5..9 {
            assert!(g.admit(k * FRAME_NS, truth(k)), "frame {k}");
        }
        assert_eq!(g.flagged_total(), 0);
    }

    #[test]
    fn scattered_wrong_frames_stay_flagged_and_the_turn_wraps_at_pi() {
        let mut g = gate();
        assert!(g.admit(0, 3.1));
        assert!(g.admit(FRAME_NS, -3.1), "across +-pi: 0.083 rad");
        for (k, h) in [(2, 1.0), (3, -1.0), (4, 1.0), (5, -1.0)] {
            assert!(!g.admit(k * FRAME_NS, h), "frame {k}");
        }
        assert_eq!(g.flagged_total(), 4);
    }

    #[test]
    fn disabled_it_passes_everything() {
        let mut g = HeadingContinuity::new(HeadingContinuityConfig {
            enabled: false,
            ..Default::default()
        });
        assert!(g.admit(0, 0.0));
        assert!(g.admit(FRAME_NS, 3.0));
    }
}
