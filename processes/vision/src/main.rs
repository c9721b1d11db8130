//! `vs-vision`: the vision process. Wires iceoryx2 to [`vs_vision::VisionNode`]: sleeps
//! in a WaitSet until the camera signals a frame, takes the newest frame (dropping and
//! counting older ones), runs the per-frame pipeline and publishes an
//! `EpipoleMeasurement`, valid or with its reason.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::Duration;
use vs_deployment::{announce_ready, init_logging};
use vs_ipc_types::event_loop::{run_until_signal_or_error, LoopEnd};
use vs_ipc_types::services::{
    open_epipole_measurements, open_frame_events, open_image_frames, open_measurement_events,
    process_node,
};
use vs_ipc_types::{
    monotonic_ns, EpipoleMeasurement, HeartbeatSender, ImageFrame, ProcessRole, TickCounts,
    HEARTBEAT_PERIOD_MS,
};
use vs_vision::config::VisionFile;
use vs_vision::frame_message::FrameMeasurer;
use vs_vision::VisionNode;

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

/// Vision's iceoryx2 ports.
struct Ports {
    frames: Subscriber<ipc::Service, ImageFrame, ()>,
    frame_events: Listener<ipc::Service>,
    measurements: Publisher<ipc::Service, EpipoleMeasurement, ()>,
    /// Control wakes on this event and computes its command at once.
    measurement_events: Notifier<ipc::Service>,
}

impl Ports {
    fn open(node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            frames: open_image_frames(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("subscribe to frames: {e:?}"))?,
            frame_events: open_frame_events(node)?
                .listener_builder()
                .create()
                .map_err(|e| anyhow!("listen to frame events: {e:?}"))?,
            measurements: open_epipole_measurements(node)?
                .publisher_builder()
                .create()
                .map_err(|e| anyhow!("publish measurements: {e:?}"))?,
            measurement_events: open_measurement_events(node)?
                .notifier_builder()
                .create()
                .map_err(|e| anyhow!("notify measurements: {e:?}"))?,
        })
    }

    fn publish(&self, message: EpipoleMeasurement) -> Result<()> {
        self.measurements
            .send_copy(message)
            .map_err(|e| anyhow!("publish measurement: {e:?}"))?;
        self.measurement_events
            .notify()
            .map_err(|e| anyhow!("notify measurement: {e:?}"))?;
        Ok(())
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    // Only SIGINT and SIGTERM stop the process; SIGHUP is ignored.
    vs_ipc_types::shutdown::install()?;
    let file: VisionFile = vs_deployment::load_or_default(args.config.as_deref())?;
    let cfg = file.section.clone();
    let Some(desired_path) = args.desired.or(cfg.desired_image.clone()) else {
        bail!("no desired image: pass --desired or set [vision] desired_image")
    };
    let measurer = FrameMeasurer::new(&file.scene, &cfg, &desired_path)?;
    let mut vision = VisionNode::new(measurer, cfg.frame_deadline_ms);
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let ports = Ports::open(&node)?;
    let mut heartbeat = HeartbeatSender::new(&node, ProcessRole::Vision).map_err(|e| anyhow!(e))?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create waitset: {e:?}"))?;
    let frame_guard = waitset
        .attach_deadline(
            &ports.frame_events,
            Duration::from_millis(cfg.frame_deadline_ms),
        )
        .map_err(|e| anyhow!("attach frame events: {e:?}"))?;
    let stats_guard = waitset
        .attach_interval(Duration::from_secs(5))
        .map_err(|e| anyhow!("attach stats interval: {e:?}"))?;
    let heartbeat_guard = waitset
        .attach_interval(Duration::from_millis(HEARTBEAT_PERIOD_MS))
        .map_err(|e| anyhow!("attach heartbeat interval: {e:?}"))?;
    announce_ready();
    tracing::info!(%prefix, desired = %desired_path.display(), "vision ready");
    let end = run_until_signal_or_error(&waitset, |id| -> Result<()> {
        // Every wake-up beats (at most every HEARTBEAT_PERIOD_MS); the interval makes
        // sure there are wake-ups.
        heartbeat
            .beat_if_due(TickCounts::default())
            .map_err(|e| anyhow!(e))?;
        if id.has_event_from(&heartbeat_guard) {
            return Ok(());
        }
        if id.has_event_from(&stats_guard) {
            vision.counts().log("frame counts");
            return Ok(());
        }
        if id.has_missed_deadline(&frame_guard) {
            // The camera is silent: say so, so that control holds the robot now.
            return ports.publish(vision.on_missed_deadline(monotonic_ns()));
        }
        if !id.has_event_from(&frame_guard) {
            return Ok(());
        }
        // Consume the notifications, then take the newest frame.
        let _ = ports.frame_events.try_wait(|_| {});
        let mut newest = None;
        while let Some(frame) = ports
            .frames
            .receive()
            .map_err(|e| anyhow!("receive frame: {e:?}"))?
        {
            let sequence = frame.header.sequence;
            let superseded = newest.replace(frame).is_some();
            vision.on_frame_received(sequence, superseded);
        }
        let Some(frame) = newest else { return Ok(()) };
        let _span = tracing::debug_span!("frame", sequence = frame.header.sequence).entered();
        let mut message = vision.measure(&frame, monotonic_ns());
        drop(frame); // release the shared-memory frame before publishing
        vision.published(&mut message, monotonic_ns());
        ports.publish(message)
    });
    if matches!(end, Ok(Ok(LoopEnd::Signal))) {
        tracing::info!("signal received, vision stopping");
    }
    vision.counts().log("vision stopped");
    end.map_err(|e| anyhow!("waitset: {e:?}"))??;
    Ok(())
}
