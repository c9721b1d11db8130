//! Per-stage latency from the stage stamps that every message carries.

use hdrhistogram::Histogram;
use serde::Serialize;
use vs_ipc_types::StageStamps;

/// The stamps a stage runs between.
type Span = fn(&StageStamps) -> (u64, u64);

/// The stages, in pipeline order: name, and the stamps it runs between.
const STAGES: [(&str, Span); 6] = [
    ("capture_to_vision", |s| (s.capture_ns, s.vision_in_ns)),
    ("vision", |s| (s.vision_in_ns, s.vision_out_ns)),
    ("vision_to_control", |s| (s.vision_out_ns, s.control_in_ns)),
    ("control", |s| (s.control_in_ns, s.control_out_ns)),
    ("control_to_drive", |s| {
        (s.control_out_ns, s.drive_applied_ns)
    }),
    ("end_to_end", |s| (s.capture_ns, s.drive_applied_ns)),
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
    pub fn record(&mut self, stamps: &StageStamps) {
        let all = [
            stamps.capture_ns,
            stamps.vision_in_ns,
            stamps.vision_out_ns,
            stamps.control_in_ns,
            stamps.control_out_ns,
            stamps.drive_applied_ns,
        ];
        if all.contains(&0) || stamps.capture_ns == self.last_capture_ns {
            return;
        }
        self.last_capture_ns = stamps.capture_ns;
        for (h, (_, span)) in self.histograms.iter_mut().zip(STAGES.iter()) {
            let (from, to) = span(stamps);
            let us = to.saturating_sub(from) / 1000;
            h.saturating_record(us.max(1));
        }
    }

    /// The figures per stage.
    pub fn figures(&self) -> Vec<StageFigures> {
        self.histograms
            .iter()
            .zip(STAGES.iter())
            .map(|(h, (stage, _))| StageFigures {
                stage,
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
            vision_in_ns: 2_000_000,
            vision_out_ns: 7_000_000,
            control_in_ns: 8_000_000,
            control_out_ns: 9_000_000,
            drive_applied_ns: 10_000_000,
        };
        l.record(&s);
        l.record(&s); // the same frame again
        l.record(&StageStamps {
            drive_applied_ns: 0,
            ..s
        }); // incomplete
        let f = l.figures();
        assert_eq!(f[1].stage, "vision");
        assert_eq!(f[1].count, 1);
        assert!((f[1].p50_ms - 5.0).abs() < 0.01, "{:?}", f[1]);
        assert!((f[5].max_ms - 9.0).abs() < 0.01, "{:?}", f[5]);
    }
}
