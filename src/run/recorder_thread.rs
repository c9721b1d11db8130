//! The recorder on threads of its own: the supervisor's loop only copies messages
//! into a channel, so encoding frames never delays its draining of the small
//! channels, and nothing the replay needs is lost.
//!
//! Frames are encoded by a pool of [`encoder_threads`] threads, and one writer writes
//! every message to the file in the order the supervisor queued it: for a frame it
//! waits for that frame's encoding. A PNG frame (640x480 RGB with sensor noise) takes
//! 25-30 ms to encode on this machine's cores, nearly all of a 30 Hz camera's period:
//! one encoder fell behind whenever the pipeline loaded the other core (a cold CI run
//! dropped 118 frames of a PNG recording).

use super::recorder::{frame_message, ImageEncoding, RawFrame, RecordFormat, Recorder};
use anyhow::{anyhow, Result};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use vs_ipc_types::{DriveState, EpipoleMeasurement, VelocityCommand};

/// Frames waiting to be written before new ones are dropped (and counted): 64
/// 640x480 RGB frames are 59 MB, two seconds of video. With 16, a PNG recording lost
/// 85 frames while other builds loaded both cores of this machine.
pub const MAX_QUEUED_FRAMES: usize = 64;

/// Encoders: one per CPU, at most 4 (a 30 Hz camera needs two at most).
pub fn encoder_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().clamp(1, 4))
}

/// A frame's encoding, to come from the pool.
type Encoded = Receiver<Result<Vec<u8>>>;

/// A frame to encode, and where its encoding goes.
type EncodeJob = (RawFrame, SyncSender<Result<Vec<u8>>>);

enum Item {
    /// The encoding to wait for, the capture stamp, the log time.
    Frame(Encoded, u64, u64),
    Measurement(Box<EpipoleMeasurement>, u64),
    Command(VelocityCommand, u64),
    State(DriveState, u64),
}

/// A recorder running on its own threads.
pub struct RecorderThread {
    tx: Option<Sender<Item>>,
    jobs: Option<Sender<EncodeJob>>,
    worker: Option<JoinHandle<Result<()>>>,
    encoders: Vec<JoinHandle<()>>,
    queued_frames: Arc<AtomicUsize>,
    /// Frames dropped because [`MAX_QUEUED_FRAMES`] were waiting.
    pub dropped_frames: u64,
}

/// Encodes jobs until the job channel closes.
fn encode_loop(jobs: &Mutex<Receiver<EncodeJob>>, encoding: ImageEncoding, format: RecordFormat) {
    loop {
        let job = match jobs.lock() {
            Ok(rx) => rx.recv(),
            Err(_) => return,
        };
        let Ok((frame, done)) = job else {
            return;
        };
        // The writer may have stopped on an error: then nobody waits for this.
        let _ = done.send(frame_message(&frame, encoding, format));
    }
}

/// Writes every item in order until the item channel closes, then finishes the file.
fn write_loop(mut recorder: Recorder, items: Receiver<Item>, queued: &AtomicUsize) -> Result<()> {
    for item in items {
        match item {
            Item::Frame(encoded, capture_ns, t) => {
                let data = encoded
                    .recv()
                    .map_err(|_| anyhow!("a frame encoder stopped"))??;
                queued.fetch_sub(1, Ordering::Relaxed);
                recorder.encoded_frame(&data, capture_ns, t)?;
            }
            Item::Measurement(m, t) => recorder.measurement(&m, t)?,
            Item::Command(c, t) => recorder.command(&c, t)?,
            Item::State(s, t) => recorder.state(&s, t)?,
        }
    }
    recorder.finish()
}

impl RecorderThread {
    /// Starts the writer that owns `recorder`, and the encoders.
    pub fn start(recorder: Recorder) -> Result<Self> {
        let (encoding, format) = (recorder.encoding(), recorder.format());
        let (job_tx, job_rx) = channel::<EncodeJob>();
        let job_rx = Arc::new(Mutex::new(job_rx));
        let encoders = (0..encoder_threads())
            .map(|k| {
                let jobs = Arc::clone(&job_rx);
                std::thread::Builder::new()
                    .name(format!("frame-encoder-{k}"))
                    .spawn(move || encode_loop(&jobs, encoding, format))
            })
            .collect::<std::io::Result<Vec<_>>>()?;
        let (tx, rx) = channel::<Item>();
        let queued_frames = Arc::new(AtomicUsize::new(0));
        let queued = Arc::clone(&queued_frames);
        let worker = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || write_loop(recorder, rx, &queued))?;
        Ok(Self {
            tx: Some(tx),
            jobs: Some(job_tx),
            worker: Some(worker),
            encoders,
            queued_frames,
            dropped_frames: 0,
        })
    }

    fn send(&self, item: Item) -> Result<()> {
        // A send fails only if the writer stopped on an error; `finish` reports it.
        match &self.tx {
            Some(tx) => tx.send(item).map_err(|_| {
                anyhow!("the recorder thread stopped (see the error at the end of the run)")
            }),
            None => Ok(()),
        }
    }

    /// Queues a frame, or drops it if too many wait.
    pub fn frame(&mut self, frame: RawFrame, log_time_ns: u64) -> Result<()> {
        if self.queued_frames.load(Ordering::Relaxed) >= MAX_QUEUED_FRAMES {
            self.dropped_frames += 1;
            if self.dropped_frames == 1 || self.dropped_frames.is_multiple_of(30) {
                tracing::warn!(
                    dropped = self.dropped_frames,
                    "recorder behind: frames dropped from the recording"
                );
            }
            return Ok(());
        }
        let (done, encoded) = sync_channel(1);
        let capture_ns = frame.capture_ns;
        if let Some(jobs) = &self.jobs {
            jobs.send((frame, done))
                .map_err(|_| anyhow!("the frame encoders stopped"))?;
        }
        self.queued_frames.fetch_add(1, Ordering::Relaxed);
        self.send(Item::Frame(encoded, capture_ns, log_time_ns))
    }

    /// Queues a measurement.
    pub fn measurement(&self, m: &EpipoleMeasurement, log_time_ns: u64) -> Result<()> {
        self.send(Item::Measurement(Box::new(*m), log_time_ns))
    }

    /// Queues a command.
    pub fn command(&self, c: &VelocityCommand, log_time_ns: u64) -> Result<()> {
        self.send(Item::Command(*c, log_time_ns))
    }

    /// Queues a drive state.
    pub fn state(&self, s: &DriveState, log_time_ns: u64) -> Result<()> {
        self.send(Item::State(*s, log_time_ns))
    }

    /// Writes what is queued, closes the file and returns the writer's outcome.
    pub fn finish(mut self) -> Result<()> {
        drop(self.jobs.take());
        drop(self.tx.take());
        let result = match self.worker.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(anyhow!("the recorder thread panicked")),
            None => Ok(()),
        };
        for e in self.encoders.drain(..) {
            if e.join().is_err() && result.is_ok() {
                return Err(anyhow!("a frame encoder panicked"));
            }
        }
        result
    }
}
