//! The recorder on a thread of its own: the supervisor's loop only copies messages
//! into a channel, so encoding frames (PNG takes several milliseconds) never delays
//! its draining of the small channels, and nothing the replay needs is lost.

use super::recorder::{RawFrame, Recorder};
use anyhow::{anyhow, Result};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use vs_ipc_types::{DriveState, EpipoleMeasurement, VelocityCommand};

/// Frames waiting to be encoded before new ones are dropped (and counted): 64
/// 640x480 RGB frames are 59 MB, two seconds of video. With 16, a PNG recording lost
/// 85 frames while other builds loaded both cores of this machine (the encoder keeps
/// up on an idle one).
pub const MAX_QUEUED_FRAMES: usize = 64;

enum Item {
    Frame(RawFrame, u64),
    Measurement(Box<EpipoleMeasurement>, u64),
    Command(VelocityCommand, u64),
    State(DriveState, u64),
}

/// A recorder running on its own thread.
pub struct RecorderThread {
    tx: Option<Sender<Item>>,
    worker: Option<JoinHandle<Result<()>>>,
    queued_frames: Arc<AtomicUsize>,
    /// Frames dropped because [`MAX_QUEUED_FRAMES`] were waiting.
    pub dropped_frames: u64,
}

impl RecorderThread {
    /// Starts the thread that owns `recorder`.
    pub fn start(mut recorder: Recorder) -> Result<Self> {
        let (tx, rx) = channel::<Item>();
        let queued_frames = Arc::new(AtomicUsize::new(0));
        let queued = Arc::clone(&queued_frames);
        let worker =
            std::thread::Builder::new()
                .name("recorder".into())
                .spawn(move || -> Result<()> {
                    for item in rx {
                        match item {
                            Item::Frame(f, t) => {
                                queued.fetch_sub(1, Ordering::Relaxed);
                                recorder.frame(&f, t)?;
                            }
                            Item::Measurement(m, t) => recorder.measurement(&m, t)?,
                            Item::Command(c, t) => recorder.command(&c, t)?,
                            Item::State(s, t) => recorder.state(&s, t)?,
                        }
                    }
                    recorder.finish()
                })?;
        Ok(Self {
            tx: Some(tx),
            worker: Some(worker),
            queued_frames,
            dropped_frames: 0,
        })
    }

    fn send(&self, item: Item) -> Result<()> {
        // A send fails only if the worker stopped on an error; `finish` reports it.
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
        self.queued_frames.fetch_add(1, Ordering::Relaxed);
        self.send(Item::Frame(frame, log_time_ns))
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

    /// Writes what is queued, closes the file and returns the thread's outcome.
    pub fn finish(mut self) -> Result<()> {
        drop(self.tx.take());
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(anyhow!("the recorder thread panicked")),
            None => Ok(()),
        }
    }
}
