//! `vs-vision`: the vision process. Sleeps in an iceoryx2 WaitSet until the camera
//! signals a frame, takes the newest frame (dropping and counting older ones), runs the
//! per-frame pipeline and publishes an `EpipoleMeasurement`, valid or with its reason.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use vs_deployment::{announce_ready, init_logging};
use vs_ipc_types::event_loop::{run_until_signal, LoopEnd};
use vs_ipc_types::services::{
    open_epipole_measurements, open_frame_events, open_image_frames, open_measurement_events,
    process_node,
};
use vs_ipc_types::{
    monotonic_ns, EpipoleMeasurement, HeartbeatSender, MeasurementStatus, MessageHeader,
    ProcessRole, TickCounts, HEARTBEAT_PERIOD_MS,
};
use vs_vision::frame_message::FrameMeasurer;
use vs_vision::process_config::VisionFile;

#[derive(Parser)]
#[command(name = "vs-vision", about = "Vision process: frames in, epipoles out")]
struct Args {
    /// Deployment file (`configs/sim.toml`); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The desired image, overriding `[vision] desired_image`.
    #[arg(long)]
    desired: Option<PathBuf>,
    /// iceoryx2 resource prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Log one JSON object per line.
    #[arg(long)]
    log_json: bool,
}

/// Frames seen and dropped since the start.
#[derive(Debug, Default)]
struct FrameCounts {
    processed: u64,
    /// Received but superseded by a newer frame before processing.
    superseded: u64,
    /// Sequence numbers never received (overwritten in the queue).
    lost: u64,
    last_sequence: Option<u64>,
}

impl FrameCounts {
    fn on_received(&mut self, sequence: u64) {
        if let Some(last) = self.last_sequence {
            self.lost += sequence.saturating_sub(last + 1);
        }
        self.last_sequence = Some(sequence);
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    // Only SIGINT and SIGTERM stop the process; SIGHUP is ignored.
    vs_ipc_types::shutdown::install()?;
    let file: VisionFile = vs_deployment::load_or_default(args.config.as_deref())?;
    let scene = file.scene;
    let cfg = file.vision.clone();
    let Some(desired_path) = args.desired.or(cfg.desired_image.clone()) else {
        bail!("no desired image: pass --desired or set [vision] desired_image")
    };
    let mut measurer = FrameMeasurer::new(&scene, &cfg, &desired_path)?;

    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let frames = open_image_frames(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to frames: {e:?}"))?;
    let listener = open_frame_events(&node)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("listen to frame events: {e:?}"))?;
    let publisher = open_epipole_measurements(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("publish measurements: {e:?}"))?;
    // Control wakes on this event and computes its command at once.
    let measurement_events = open_measurement_events(&node)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("notify measurements: {e:?}"))?;
    let publish = |message: EpipoleMeasurement| -> Result<()> {
        publisher
            .send_copy(message)
            .map_err(|e| anyhow!("publish measurement: {e:?}"))?;
        measurement_events
            .notify()
            .map_err(|e| anyhow!("notify measurement: {e:?}"))?;
        Ok(())
    };
    let mut heartbeat = HeartbeatSender::new(&node, ProcessRole::Vision).map_err(|e| anyhow!(e))?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create waitset: {e:?}"))?;
    let frame_guard = waitset
        .attach_deadline(
            &listener,
            std::time::Duration::from_millis(cfg.frame_deadline_ms),
        )
        .map_err(|e| anyhow!("attach frame events: {e:?}"))?;
    let stats_guard = waitset
        .attach_interval(std::time::Duration::from_secs(5))
        .map_err(|e| anyhow!("attach stats interval: {e:?}"))?;
    let heartbeat_guard = waitset
        .attach_interval(std::time::Duration::from_millis(HEARTBEAT_PERIOD_MS))
        .map_err(|e| anyhow!("attach heartbeat interval: {e:?}"))?;

    let mut counts = FrameCounts::default();
    let mut missed_deadlines = 0u64;
    let mut sequence = 0u64;
    let mut failure: Option<anyhow::Error> = None;
    announce_ready();
    tracing::info!(%prefix, desired = %desired_path.display(), "vision ready");
    let mut on_event = |id: WaitSetAttachmentId<ipc::Service>| {
        // Every wake-up beats (at most every HEARTBEAT_PERIOD_MS); the interval makes
        // sure there are wake-ups.
        if let Err(e) = heartbeat.beat_if_due(TickCounts::default()) {
            failure = Some(anyhow!(e));
            return CallbackProgression::Stop;
        }
        if id.has_event_from(&heartbeat_guard) {
            return CallbackProgression::Continue;
        }
        if id.has_event_from(&stats_guard) {
            tracing::info!(
                processed = counts.processed,
                superseded = counts.superseded,
                lost = counts.lost,
                "frame counts"
            );
            return CallbackProgression::Continue;
        }
        if id.has_missed_deadline(&frame_guard) {
            // The camera is silent: say so, so that control holds the robot now.
            missed_deadlines += 1;
            if missed_deadlines == 1 || missed_deadlines.is_multiple_of(20) {
                tracing::warn!(
                    deadline_ms = cfg.frame_deadline_ms,
                    missed = missed_deadlines,
                    "no camera frame within the deadline"
                );
            }
            let mut header = MessageHeader::new(sequence);
            header.stamps.vision_out_ns = monotonic_ns();
            if let Err(e) = publish(EpipoleMeasurement::invalid(
                header,
                MeasurementStatus::NoFrame,
            )) {
                failure = Some(e);
                return CallbackProgression::Stop;
            }
            sequence += 1;
            return CallbackProgression::Continue;
        }
        if !id.has_event_from(&frame_guard) {
            return CallbackProgression::Continue;
        }
        // Consume the notifications, then take the newest frame.
        let _ = listener.try_wait(|_| {});
        let mut newest = None;
        loop {
            match frames.receive() {
                Ok(Some(frame)) => {
                    counts.on_received(frame.header.sequence);
                    if newest.replace(frame).is_some() {
                        counts.superseded += 1;
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    failure = Some(anyhow!("receive frame: {e:?}"));
                    return CallbackProgression::Stop;
                }
            }
        }
        let Some(frame) = newest else {
            return CallbackProgression::Continue;
        };
        let vision_in_ns = monotonic_ns();
        let _span = tracing::debug_span!("frame", sequence = frame.header.sequence).entered();
        let mut header = MessageHeader::new(sequence);
        header.stamps = frame.header.stamps;
        header.stamps.vision_in_ns = vision_in_ns;
        let message = measurer.measure(&frame, header);
        drop(frame); // release the shared-memory frame before publishing
        let mut message = message;
        message.header.stamps.vision_out_ns = monotonic_ns();
        tracing::debug!(status = ?message.status, ms = (message.header.stamps.vision_out_ns - vision_in_ns) as f64 * 1e-6, "measured");
        if let Err(e) = publish(message) {
            failure = Some(e);
            return CallbackProgression::Stop;
        }
        counts.processed += 1;
        sequence += 1;
        CallbackProgression::Continue
    };
    if run_until_signal(&waitset, &mut on_event).map_err(|e| anyhow!("waitset: {e:?}"))?
        == LoopEnd::Signal
    {
        tracing::info!("signal received, vision stopping");
    }
    tracing::info!(
        processed = counts.processed,
        superseded = counts.superseded,
        lost = counts.lost,
        "vision stopped"
    );
    failure.map_or(Ok(()), Err)
}
