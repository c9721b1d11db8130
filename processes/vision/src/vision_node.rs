//! What the vision process does with each input, without the ports: the newest frame
//! through the configured target's [`FrameMeasurer`], a "no frame" measurement when
//! the camera is silent, and the frame counts it logs. `main.rs` receives from
//! iceoryx2 and calls one handler per input; the clock comes in as arguments.

use crate::frame_message::FrameMeasurer;
use vs_ipc_types::{EpipoleMeasurement, ImageFrame, MeasurementStatus, MessageHeader};

/// Frames seen and dropped since the start.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct FrameCounts {
    /// Measured and published.
    pub processed: u64,
    /// Received but superseded by a newer frame before processing.
    pub superseded: u64,
    /// Sequence numbers never received (overwritten in the queue).
    pub lost: u64,
    /// Measured but flagged: the heading jumped faster than the robot turns.
    pub inconsistent: u64,
    last_sequence: Option<u64>,
}

impl FrameCounts {
    /// A frame with camera sequence number `sequence` was received.
    pub fn on_received(&mut self, sequence: u64) {
        if let Some(last) = self.last_sequence {
            self.lost += sequence.saturating_sub(last + 1);
        }
        self.last_sequence = Some(sequence);
    }

    /// Logs the counts with `message`.
    pub fn log(&self, message: &str) {
        tracing::info!(
            processed = self.processed,
            superseded = self.superseded,
            lost = self.lost,
            inconsistent = self.inconsistent,
            "{message}"
        );
    }
}

/// The vision process's state between wake-ups.
pub struct VisionNode {
    measurer: FrameMeasurer,
    frame_deadline_ms: u64,
    counts: FrameCounts,
    missed_deadlines: u64,
    sequence: u64,
}

impl VisionNode {
    /// Around the configured measurer; `frame_deadline_ms` is `[vision]`'s, for the
    /// log.
    pub fn new(measurer: FrameMeasurer, frame_deadline_ms: u64) -> Self {
        Self {
            measurer,
            frame_deadline_ms,
            counts: FrameCounts::default(),
            missed_deadlines: 0,
            sequence: 0,
        }
    }

    /// The frame counts so far, with the frames the heading's continuity check
    /// flagged.
    pub fn counts(&self) -> FrameCounts {
        FrameCounts {
            inconsistent: self.measurer.inconsistent_frames(),
            ..self.counts
        }
    }

    /// Counts a received frame; `superseded` when it replaces one not yet measured.
    pub fn on_frame_received(&mut self, camera_sequence: u64, superseded: bool) {
        self.counts.on_received(camera_sequence);
        self.counts.superseded += u64::from(superseded);
    }

    /// No camera frame within the deadline: the measurement that says so, stamped
    /// `now_ns`, so that control holds the robot now.
    pub fn on_missed_deadline(&mut self, now_ns: u64) -> EpipoleMeasurement {
        self.missed_deadlines += 1;
        if self.missed_deadlines == 1 || self.missed_deadlines.is_multiple_of(20) {
            tracing::warn!(
                deadline_ms = self.frame_deadline_ms,
                missed = self.missed_deadlines,
                "no camera frame within the deadline"
            );
        }
        let mut header = self.next_header();
        header.stamps.vision_out_ns = now_ns;
        EpipoleMeasurement::invalid(header, MeasurementStatus::NoFrame)
    }

    /// The newest frame, taken at `vision_in_ns`, measured. The caller releases the
    /// shared-memory frame, then stamps the message with [`VisionNode::published`].
    pub fn measure(&mut self, frame: &ImageFrame, vision_in_ns: u64) -> EpipoleMeasurement {
        let mut header = self.next_header();
        header.stamps = frame.header.stamps;
        header.stamps.vision_in_ns = vision_in_ns;
        self.measurer.measure(frame, header)
    }

    /// `message` leaves vision at `now_ns`.
    pub fn published(&mut self, message: &mut EpipoleMeasurement, now_ns: u64) {
        message.header.stamps.vision_out_ns = now_ns;
        tracing::debug!(status = ?message.status, ms = now_ns.saturating_sub(message.header.stamps.vision_in_ns) as f64 * 1e-6, "measured");
        self.counts.processed += 1;
    }

    fn next_header(&mut self) -> MessageHeader {
        let header = MessageHeader::new(self.sequence);
        self.sequence += 1;
        header
    }
}
