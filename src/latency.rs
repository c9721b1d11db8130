//! Per-stage latency from the stage stamps that every message carries, measured on
//! the drive state's `frame_stamps`: the first command computed from each frame, as
//! the drive applied it. Each stage runs between two stamps of
//! `vs_ipc_types::StageStamps`; [`STAGES`] says which, and what the time holds (the
//! run report prints the same table, `docs/LATENCY.md` explains it).

use hdrhistogram::Histogram;
use serde::Serialize;
use vs_ipc_types::StageStamps;

/// One latency stage: its name, the two stamps it runs between, and what it holds.
pub struct Stage {
    /// The name in the summary and the report.
    pub name: &'static str,
    /// The stamp it starts at.
    pub from: &'static str,
    /// The stamp it ends at.
    pub to: &'static str,
    /// What the time between them is.
    pub holds: &'static str,
    span: fn(&StageStamps) -> (u64, u64),
}

/// The stages, in pipeline order.
pub const STAGES: [Stage; 8] = [
    Stage {
        name: "camera",
        from: "capture_ns",
        to: "camera_out_ns",
        holds: "the camera's own work: the simulated camera renders the frame into shared memory (blur and noise included); a real one converts OpenCV's image into it",
        span: |s| (s.capture_ns, s.camera_out_ns),
    },
    Stage {
        name: "camera_to_vision",
        from: "camera_out_ns",
        to: "vision_in_ns",
        holds: "the frame event waking vision, and its drain of the frame queue",
        span: |s| (s.camera_out_ns, s.vision_in_ns),
    },
    Stage {
        name: "capture_to_vision",
        from: "capture_ns",
        to: "vision_in_ns",
        holds: "the two above",
        span: |s| (s.capture_ns, s.vision_in_ns),
    },
    Stage {
        name: "vision",
        from: "vision_in_ns",
        to: "vision_out_ns",
        holds: "features, geometry and the measurement",
        span: |s| (s.vision_in_ns, s.vision_out_ns),
    },
    Stage {
        name: "vision_to_control",
        from: "vision_out_ns",
        to: "control_in_ns",
        holds: "the measurement event waking control",
        span: |s| (s.vision_out_ns, s.control_in_ns),
    },
    Stage {
        name: "control",
        from: "control_in_ns",
        to: "control_out_ns",
        holds: "the command computed from the measurement, in the same wake-up",
        span: |s| (s.control_in_ns, s.control_out_ns),
    },
    Stage {
        name: "control_to_drive",
        from: "control_out_ns",
        to: "drive_applied_ns",
        holds: "the command event waking the drive, which applies it",
        span: |s| (s.control_out_ns, s.drive_applied_ns),
    },
    Stage {
        name: "end_to_end",
        from: "capture_ns",
        to: "drive_applied_ns",
        holds: "all of it: from the frame's capture to the first command from it at the motors",
        span: |s| (s.capture_ns, s.drive_applied_ns),
    },
];

/// p50, p99 and max of one stage, milliseconds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StageFigures {
    /// The stage.
    pub stage: &'static str,
    /// Frames measured.
    pub count: u64,
    /// Median, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Maximum, ms.
    pub max_ms: f64,
}

/// One histogram per stage, in microseconds (1 us to 100 s, 3 significant digits).
pub struct StageLatency {
    histograms: Vec<Histogram<u64>>,
    last_capture_ns: u64,
}

impl Default for StageLatency {
    fn default() -> Self {
        Self::new()
    }
}

impl StageLatency {
    /// Empty histograms.
    pub fn new() -> Self {
        let histograms = STAGES
            .iter()
            .map(|_| {
                Histogram::new_with_bounds(1, 100_000_000, 3)
                    .expect("static histogram bounds are valid")
            })
            .collect();
        Self {
            histograms,
            last_capture_ns: 0,
        }
    }

    /// Records the stamps of a drive state once per camera frame: the first state that
    /// carries a new capture stamp with every stage passed. (Control keeps sending
    /// commands computed from the same frame until the next arrives; only the first
    /// command after a frame measures the pipeline.)
    ///
    /// Returns the new frame's time per stage, ms, in [`STAGES`]' order (`None` for a
    /// state that measures nothing new).
    pub fn record(&mut self, stamps: &StageStamps) -> Option<[f64; STAGES.len()]> {
        let all = [
            stamps.capture_ns,
            stamps.camera_out_ns,
            stamps.vision_in_ns,
            stamps.vision_out_ns,
            stamps.control_in_ns,
            stamps.control_out_ns,
            stamps.drive_applied_ns,
        ];
        if all.contains(&0) || stamps.capture_ns == self.last_capture_ns {
            return None;
        }
        self.last_capture_ns = stamps.capture_ns;
        let mut ms = [0.0; STAGES.len()];
        for ((h, stage), ms) in self.histograms.iter_mut().zip(STAGES.iter()).zip(&mut ms) {
            let (from, to) = (stage.span)(stamps);
            let ns = to.saturating_sub(from);
            h.saturating_record((ns / 1000).max(1));
            *ms = ns as f64 / 1e6;
        }
        Some(ms)
    }

    /// The figures per stage.
    pub fn figures(&self) -> Vec<StageFigures> {
        self.histograms
            .iter()
            .zip(STAGES.iter())
            .map(|(h, stage)| StageFigures {
                stage: stage.name,
                count: h.len(),
                p50_ms: h.value_at_quantile(0.5) as f64 / 1000.0,
                p99_ms: h.value_at_quantile(0.99) as f64 / 1000.0,
                max_ms: h.max() as f64 / 1000.0,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_frame_is_counted_once_per_stage() {
        let mut l = StageLatency::new();
        let s = StageStamps {
            capture_ns: 1_000_000,
            camera_out_ns: 1_500_000,
            vision_in_ns: 2_000_000,
            vision_out_ns: 7_000_000,
            control_in_ns: 8_000_000,
            control_out_ns: 9_000_000,
            drive_applied_ns: 10_000_000,
        };
        let first = l.record(&s).expect("a new frame");
        assert!((first[3] - 5.0).abs() < 1e-9, "vision, ms: {first:?}");
        assert_eq!(l.record(&s), None, "the same frame again");
        l.record(&StageStamps {
            drive_applied_ns: 0,
            ..s
        }); // incomplete
        let f = l.figures();
        assert_eq!(f[3].stage, "vision");
        assert_eq!(f[3].count, 1);
        assert!((f[3].p50_ms - 5.0).abs() < 0.01, "{:?}", f[3]);
        assert!((f[0].p50_ms - 0.5).abs() < 0.01, "{:?}", f[0]);
        assert_eq!(f[7].stage, "end_to_end");
        assert!((f[7].max_ms - 9.0).abs() < 0.01, "{:?}", f[7]);
    }
}
