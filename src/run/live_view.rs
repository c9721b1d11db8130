//! `vservo run --live [ADDR:PORT]`: the running pipeline in Foxglove, live. A Foxglove
//! WebSocket server (subprotocol `foxglove.sdk.v1`; in Foxglove, "Open connection" to
//! `ws://ADDR:PORT`) with a channel per topic of [`super::foxglove_messages`]: the
//! camera frames (JPEG), the measurements (epipoles, `D`, the method), the commands
//! (with the step), the drive state (with the pose), and each frame's latency per
//! stage.
//!
//! A slow viewer never slows the pipeline:
//! - the supervisor logs each small message in microseconds, and only while a viewer
//!   subscribes; Foxglove's server queues a bounded backlog per viewer and drops the
//!   oldest when it is full;
//! - frames are offered at most `frame_hz` times a second, to an encoder thread that
//!   keeps only the newest: a frame still waiting when the next comes is dropped and
//!   counted.

use super::foxglove_messages::{
    compressed_image_json_at_quality, latency_json, latency_schema, message_schemas, ImageEncoding,
    RawFrame, TopicSchema,
};
use anyhow::{anyhow, Context, Result};
use foxglove::{ChannelBuilder, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};
use serde::Serialize;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;
use vs_ipc_types::{DriveState, EpipoleMeasurement, VelocityCommand};

/// JPEG quality of the live frames: a viewer needs less than the recording.
pub const LIVE_JPEG_QUALITY: i32 = 80;

/// Messages Foxglove's server queues per viewer before it drops the oldest: about 2 s
/// of the small channels.
pub const BACKLOG_MESSAGES: usize = 1024;

/// The live view over a run, for the summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LiveViewSummary {
    /// Where it served.
    pub address: String,
    /// Frames encoded and logged.
    pub frames_sent: u64,
    /// Frames dropped because the encoder had not taken the previous one yet.
    pub frames_superseded: u64,
    /// Other messages logged.
    pub messages_sent: u64,
    /// The longest the supervisor spent logging one message, microseconds: what a
    /// viewer costs its loop.
    pub max_log_us: f64,
}

/// The newest frame waiting for the encoder, and whether the view is closing.
#[derive(Default)]
struct FrameSlot {
    frame: Option<RawFrame>,
    closing: bool,
}

/// The running live view.
pub struct LiveView {
    /// The channels' context: the server holds it weakly, so it lives here.
    _context: Arc<foxglove::Context>,
    address: SocketAddr,
    server: Option<WebSocketServerHandle>,
    /// Measurements, commands, drive state, latency.
    channels: [Arc<RawChannel>; 4],
    image: Arc<RawChannel>,
    slot: Arc<(Mutex<FrameSlot>, Condvar)>,
    encoder: Option<JoinHandle<Result<()>>>,
    frames_sent: Arc<AtomicU64>,
    frames_superseded: u64,
    messages_sent: u64,
    max_log_us: f64,
    frame_period_ns: u64,
    next_frame_ns: u64,
}

fn channel(ctx: &Arc<foxglove::Context>, t: &TopicSchema) -> Result<Arc<RawChannel>> {
    ChannelBuilder::new(t.topic)
        .context(ctx)
        .message_encoding("json")
        .schema(Schema::new(t.schema_name, "jsonschema", t.schema.clone()))
        .build_raw()
        .map_err(|e| anyhow!("live view channel {}: {e}", t.topic))
}

impl LiveView {
    /// Serves at `address` (port 0: any free one), frames at most `frame_hz`.
    pub fn start(address: SocketAddr, frame_hz: f64) -> Result<Self> {
        let ctx = foxglove::Context::new();
        let [image, measurements, commands, states] = message_schemas()?;
        let image = channel(&ctx, &image)?;
        let channels = [
            channel(&ctx, &measurements)?,
            channel(&ctx, &commands)?,
            channel(&ctx, &states)?,
            channel(&ctx, &latency_schema())?,
        ];
        let server = WebSocketServer::new()
            .name("vservo")
            .bind(address.ip().to_string(), address.port())
            .context(&ctx)
            .message_backlog_size(BACKLOG_MESSAGES)
            .start_blocking()
            .map_err(|e| anyhow!("start the live view on {address}: {e}"))?;
        let address = SocketAddr::new(address.ip(), server.port());
        let slot = Arc::new((Mutex::new(FrameSlot::default()), Condvar::new()));
        let frames_sent = Arc::new(AtomicU64::new(0));
        let encoder = {
            let (slot, image, sent) = (slot.clone(), image.clone(), frames_sent.clone());
            std::thread::Builder::new()
                .name("live-frames".into())
                .spawn(move || encode_frames(&slot, &image, &sent))
                .context("start the live view's frame encoder")?
        };
        tracing::info!(%address, "live view: in Foxglove, Open connection -> ws://{address}");
        Ok(Self {
            _context: ctx,
            address,
            server: Some(server),
            channels,
            image,
            slot,
            encoder: Some(encoder),
            frames_sent,
            frames_superseded: 0,
            messages_sent: 0,
            max_log_us: 0.0,
            frame_period_ns: (1e9 / frame_hz) as u64,
            next_frame_ns: 0,
        })
    }

    /// Where it serves.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    fn log(&mut self, index: usize, data: impl FnOnce() -> Result<Vec<u8>>) -> Result<()> {
        let channel = &self.channels[index];
        if !channel.has_sinks() {
            return Ok(());
        }
        let started = Instant::now();
        channel.log(&data()?);
        self.max_log_us = self.max_log_us.max(started.elapsed().as_secs_f64() * 1e6);
        self.messages_sent += 1;
        Ok(())
    }

    /// A measurement.
    pub fn measurement(&mut self, m: &EpipoleMeasurement) -> Result<()> {
        self.log(0, || Ok(serde_json::to_vec(m)?))
    }

    /// A command.
    pub fn command(&mut self, c: &VelocityCommand) -> Result<()> {
        self.log(1, || Ok(serde_json::to_vec(c)?))
    }

    /// A drive state.
    pub fn state(&mut self, s: &DriveState) -> Result<()> {
        self.log(2, || Ok(serde_json::to_vec(s)?))
    }

    /// One frame's latency per stage, ms.
    pub fn latency(&mut self, stage_ms: &[f64]) -> Result<()> {
        self.log(3, || Ok(latency_json(stage_ms)))
    }

    /// Whether a frame captured at `capture_ns` is wanted: a viewer subscribes to the
    /// frames and the last one offered is `1 / frame_hz` old.
    pub fn wants_frame(&self, capture_ns: u64) -> bool {
        self.image.has_sinks() && capture_ns >= self.next_frame_ns
    }

    /// Offers a frame to the encoder; the one still waiting, if any, is dropped.
    pub fn frame(&mut self, frame: RawFrame) {
        self.next_frame_ns = frame.capture_ns + self.frame_period_ns;
        let (lock, ready) = &*self.slot;
        let mut slot = lock.lock().unwrap_or_else(|e| e.into_inner());
        if slot.frame.replace(frame).is_some() {
            self.frames_superseded += 1;
        }
        ready.notify_one();
    }

    /// Stops the server and the encoder; the figures.
    pub fn finish(mut self) -> Result<LiveViewSummary> {
        {
            let (lock, ready) = &*self.slot;
            lock.lock().unwrap_or_else(|e| e.into_inner()).closing = true;
            ready.notify_one();
        }
        let encoded = match self.encoder.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(anyhow!("the live view's frame encoder panicked")),
            None => Ok(()),
        };
        if let Some(server) = self.server.take() {
            // The server closes its connections in the background: a viewer that
            // stopped reading must not hold the supervisor's exit.
            server.stop().detach_all();
        }
        encoded?;
        Ok(LiveViewSummary {
            address: self.address.to_string(),
            frames_sent: self.frames_sent.load(Ordering::Relaxed),
            frames_superseded: self.frames_superseded,
            messages_sent: self.messages_sent,
            max_log_us: self.max_log_us,
        })
    }
}

/// The encoder thread: the newest frame, JPEG-encoded, to the image channel.
fn encode_frames(
    slot: &(Mutex<FrameSlot>, Condvar),
    image: &RawChannel,
    sent: &AtomicU64,
) -> Result<()> {
    let (lock, ready) = slot;
    loop {
        let frame = {
            let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                if s.closing {
                    return Ok(());
                }
                if let Some(f) = s.frame.take() {
                    break f;
                }
                s = ready.wait(s).unwrap_or_else(|e| e.into_inner());
            }
        };
        let data = compressed_image_json_at_quality(
            &frame,
            ImageEncoding::Jpeg,
            LIVE_JPEG_QUALITY,
            frame.capture_ns,
        )?;
        image.log(&data);
        sent.fetch_add(1, Ordering::Relaxed);
    }
}
