//! The supervisor's view of the running pipeline: it subscribes to the drive state, the
//! commands and the measurements, tracks the step timeline and the latency, and
//! formats the progress line.

use super::live_view::{LiveView, LiveViewSummary};
use super::method_counts::MethodCounts;
use super::recorder::{RawFrame, Recorder};
use super::recorder_thread::RecorderThread;
use crate::latency::StageLatency;
use anyhow::{anyhow, Result};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;
use vs_geometry::Pose2;
use vs_ipc_types::services::{
    open_drive_state, open_epipole_measurements, open_image_frames, open_velocity_commands,
};
use vs_ipc_types::{
    monotonic_ns, DriveFault, DriveState, EpipoleMeasurement, ImageFrame, MeasurementStatus,
    VelocityCommand,
};

/// The step value of a converged controller on the wire.
pub const DONE_STEP: u32 = 4;

/// The drive's faults over a run, for the summary.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DriveFaultSummary {
    /// How often the drive entered each fault (`"None"` is not counted).
    pub entered: BTreeMap<String, u64>,
    /// The fault in the last state received.
    pub final_fault: Option<String>,
    /// Commands refused as older than the deadline, over every drive generation.
    pub stale_commands_refused: u64,
    /// Commands refused for want of the run's session token.
    pub foreign_commands_refused: u64,
    /// Commands refused for a field that was not a valid value.
    pub malformed_commands_refused: u64,
}

/// A counter the drive publishes, summed over restarts (a new drive counts from 0).
#[derive(Debug, Clone, Copy, Default)]
struct Accumulated {
    earlier_generations: u64,
    current: u64,
}

impl Accumulated {
    fn update(&mut self, value: u64) {
        if value < self.current {
            self.earlier_generations += self.current;
        }
        self.current = value;
    }

    fn total(&self) -> u64 {
        self.earlier_generations + self.current
    }
}

/// What the supervisor has seen.
pub struct Monitor {
    states: Subscriber<ipc::Service, DriveState, ()>,
    commands: Subscriber<ipc::Service, VelocityCommand, ()>,
    measurements: Subscriber<ipc::Service, EpipoleMeasurement, ()>,
    /// Latest drive state.
    pub state: Option<DriveState>,
    /// Latest command.
    pub command: Option<VelocityCommand>,
    /// Latest measurement.
    pub measurement: Option<EpipoleMeasurement>,
    /// Wall time at which each step (1-4) was first commanded, s since the start.
    pub step_started_s: [Option<f64>; 5],
    /// Measurements by status: valid, and not.
    pub valid_measurements: u64,
    /// Measurements flagged invalid.
    pub invalid_measurements: u64,
    /// Of those, the frames whose heading jumped (`Inconsistent`).
    pub inconsistent_measurements: u64,
    /// Measurements by the model that produced them.
    pub methods: MethodCounts,
    /// The same, for measurements that arrived while control commanded step 2.
    pub step2_methods: MethodCounts,
    /// Per-stage latency.
    pub latency: StageLatency,
    fault: Option<DriveFault>,
    faults_entered: BTreeMap<String, u64>,
    refused: [Accumulated; 3],
    /// With `--record`: the recorder.
    recorder: Option<RecorderThread>,
    /// With `--live`: the live view.
    live: Option<LiveView>,
    /// The frames, for the recorder and the live view (one subscription for both).
    frames: Option<Subscriber<ipc::Service, ImageFrame, ()>>,
    start: Instant,
    /// Commands issued before this (a servoing cycle's start, `vservo soak`) belong to
    /// the previous cycle: they set neither the step timeline nor convergence.
    cycle_started_ns: u64,
    /// Until control's first command of the new cycle (sequence 0: it restarted its
    /// controller), the commands are still the old cycle's.
    awaiting_cycle_start: bool,
}

impl Monitor {
    /// Subscribes on `node`.
    pub fn new(node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            states: open_drive_state(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("monitor drive state: {e:?}"))?,
            commands: open_velocity_commands(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("monitor commands: {e:?}"))?,
            measurements: open_epipole_measurements(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("monitor measurements: {e:?}"))?,
            state: None,
            command: None,
            measurement: None,
            step_started_s: [None; 5],
            valid_measurements: 0,
            invalid_measurements: 0,
            inconsistent_measurements: 0,
            methods: MethodCounts::default(),
            step2_methods: MethodCounts::default(),
            latency: StageLatency::new(),
            fault: None,
            faults_entered: BTreeMap::new(),
            refused: [Accumulated::default(); 3],
            recorder: None,
            live: None,
            frames: None,
            start: Instant::now(),
            cycle_started_ns: 0,
            awaiting_cycle_start: false,
        })
    }

    fn subscribe_frames(&mut self, node: &Node<ipc::Service>) -> Result<()> {
        if self.frames.is_none() {
            self.frames = Some(
                open_image_frames(node)?
                    .subscriber_builder()
                    .create()
                    .map_err(|e| anyhow!("subscribe to frames: {e:?}"))?,
            );
        }
        Ok(())
    }

    /// Records every stage's messages from now on (`--record`).
    pub fn record(&mut self, node: &Node<ipc::Service>, recorder: Recorder) -> Result<()> {
        self.subscribe_frames(node)?;
        self.recorder = Some(RecorderThread::start(recorder)?);
        Ok(())
    }

    /// Streams every stage's messages to `view` from now on (`--live`).
    pub fn stream_live(&mut self, node: &Node<ipc::Service>, view: LiveView) -> Result<()> {
        self.subscribe_frames(node)?;
        self.live = Some(view);
        Ok(())
    }

    /// Stops the live view, if any; its figures.
    pub fn finish_live_view(&mut self) -> Result<Option<LiveViewSummary>> {
        self.live.take().map(LiveView::finish).transpose()
    }

    /// Closes the recording, if any; returns the frames it had to drop.
    pub fn finish_recording(&mut self) -> Result<u64> {
        match self.recorder.take() {
            Some(r) => {
                let dropped = r.dropped_frames;
                r.finish()?;
                Ok(dropped)
            }
            None => Ok(0),
        }
    }

    /// Drains every subscription.
    pub fn poll(&mut self) -> Result<()> {
        if let Some(frames) = self.frames.as_ref() {
            while let Some(f) = frames
                .receive()
                .map_err(|e| anyhow!("receive frame: {e:?}"))?
            {
                let live = self
                    .live
                    .as_mut()
                    .filter(|l| l.wants_frame(f.header.stamps.capture_ns));
                if self.recorder.is_none() && live.is_none() {
                    continue;
                }
                let Some(raw) = RawFrame::copy_of(&f) else {
                    tracing::warn!(
                        format = f.format.raw(),
                        width = f.width_px,
                        height = f.height_px,
                        "a frame with an invalid size or format is neither recorded nor shown"
                    );
                    continue;
                };
                drop(f);
                match (self.recorder.as_mut(), live) {
                    (Some(rec), Some(live)) => {
                        live.frame(RawFrame {
                            pixels: raw.pixels.clone(),
                            ..raw
                        });
                        rec.frame(raw, monotonic_ns())?;
                    }
                    (Some(rec), None) => rec.frame(raw, monotonic_ns())?,
                    (None, Some(live)) => live.frame(raw),
                    (None, None) => {}
                }
            }
        }
        let mut rec = self.recorder.as_mut();
        while let Some(s) = self
            .states
            .receive()
            .map_err(|e| anyhow!("receive drive state: {e:?}"))?
        {
            let frame_latency = self.latency.record(&s.frame_stamps);
            if let Some(r) = rec.as_deref_mut() {
                r.state(&s, monotonic_ns())?;
            }
            if let Some(live) = self.live.as_mut() {
                live.state(&s)?;
                if let Some(ms) = frame_latency {
                    live.latency(&ms)?;
                }
            }
            let fault = s.fault.get();
            if fault != self.fault {
                if fault != Some(DriveFault::None) {
                    *self
                        .faults_entered
                        .entry(format!("{:?}", s.fault))
                        .or_default() += 1;
                }
                if fault.is_some_and(DriveFault::blocks_commands) {
                    tracing::error!(fault = ?s.fault, "the drive reports a fault");
                }
                self.fault = fault;
            }
            for (acc, v) in self.refused.iter_mut().zip([
                s.stale_commands_refused,
                s.foreign_commands_refused,
                s.malformed_commands_refused,
            ]) {
                acc.update(v);
            }
            self.state = Some(*s);
        }
        while let Some(c) = self
            .commands
            .receive()
            .map_err(|e| anyhow!("receive command: {e:?}"))?
        {
            // The token never leaves the supervisor: not into the recording, not to
            // the live view's clients.
            let shown = c.without_session_token();
            if let Some(r) = rec.as_deref_mut() {
                r.command(&shown, monotonic_ns())?;
            }
            if let Some(live) = self.live.as_mut() {
                live.command(&shown)?;
            }
            if c.header.stamps.control_out_ns < self.cycle_started_ns {
                continue;
            }
            if self.awaiting_cycle_start {
                if c.header.sequence != 0 {
                    continue;
                }
                self.awaiting_cycle_start = false;
            }
            let step = c.step as usize;
            if step < self.step_started_s.len() && self.step_started_s[step].is_none() {
                self.step_started_s[step] = Some(self.start.elapsed().as_secs_f64());
            }
            self.command = Some(*c);
        }
        while let Some(m) = self
            .measurements
            .receive()
            .map_err(|e| anyhow!("receive measurement: {e:?}"))?
        {
            if m.status == MeasurementStatus::Valid {
                self.valid_measurements += 1;
            } else {
                self.invalid_measurements += 1;
                self.inconsistent_measurements +=
                    u64::from(m.status == MeasurementStatus::Inconsistent);
            }
            self.methods.count(&m);
            if self.command.is_some_and(|c| c.step == 2) {
                self.step2_methods.count(&m);
            }
            if let Some(r) = rec.as_deref_mut() {
                r.measurement(&m, monotonic_ns())?;
            }
            if let Some(live) = self.live.as_mut() {
                live.measurement(&m)?;
            }
            self.measurement = Some(*m);
        }
        Ok(())
    }

    /// The drive's faults so far.
    pub fn drive_faults(&self) -> DriveFaultSummary {
        DriveFaultSummary {
            entered: self.faults_entered.clone(),
            final_fault: self.state.map(|s| format!("{:?}", s.fault)),
            stale_commands_refused: self.refused[0].total(),
            foreign_commands_refused: self.refused[1].total(),
            malformed_commands_refused: self.refused[2].total(),
        }
    }

    /// A new servoing cycle starts now (`vservo soak`): the step timeline and the
    /// convergence flag start over, and commands issued before now are the old
    /// cycle's.
    pub fn start_cycle(&mut self) {
        self.cycle_started_ns = monotonic_ns();
        self.awaiting_cycle_start = true;
        self.command = None;
        self.step_started_s = [None; 5];
    }

    /// Whether the controller reports convergence.
    pub fn converged(&self) -> bool {
        self.command.is_some_and(|c| c.step == DONE_STEP)
    }

    /// The robot's true pose (simulated drive), or odometry.
    pub fn pose(&self) -> Option<Pose2> {
        self.state
            .map(|s| Pose2::new(s.true_pose.x_m, s.true_pose.y_m, s.true_pose.theta_rad))
    }

    /// Durations of steps 1-3, s (0 for a step never entered).
    pub fn step_durations_s(&self, now_s: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (i, slot) in out.iter_mut().enumerate() {
            if let Some(start) = self.step_started_s[i + 1] {
                let end = self.step_started_s[i + 2..]
                    .iter()
                    .flatten()
                    .copied()
                    .fold(now_s, f64::min);
                *slot = (end - start).max(0.0);
            }
        }
        out
    }

    /// One line of progress.
    pub fn progress_line(&self, elapsed_s: f64, restarts: u32) -> String {
        let step = self.command.map_or("-".to_string(), |c| {
            if c.holding.is_true() {
                format!("{} (holding)", c.step)
            } else {
                c.step.to_string()
            }
        });
        let epipoles = match &self.measurement {
            Some(m) if m.status == MeasurementStatus::Valid && m.epipoles_defined.is_true() => {
                let d = if m.feature_error_defined.is_true() && m.desired_norm_sq_m2 > 0.0 {
                    format!(" D/sum|p_d|^2 {:+.1e}", m.d_m2 / m.desired_norm_sq_m2)
                } else {
                    String::new()
                };
                format!("e_au {:+.4} e_du {:+.4} m{d}", m.e_au_m, m.e_du_m)
            }
            Some(m) if m.status == MeasurementStatus::Valid => "epipoles undefined".to_string(),
            Some(m) => format!("no measurement ({:?})", m.status),
            None => "no measurement yet".to_string(),
        };
        let pose = self.pose().map_or("-".to_string(), |p| {
            format!(
                "{:.3} m at ({:.3}, {:.3}, {:.1} deg)",
                p.distance_to_origin_m(),
                p.x_m,
                p.y_m,
                p.theta_rad.to_degrees()
            )
        });
        let v = self.command.map_or(String::new(), |c| {
            format!(" | cmd ({:+.3} m/s, {:+.3} rad/s)", c.v_m_s, c.omega_rad_s)
        });
        let fault = match self.state.map(|s| s.fault.get()) {
            Some(Some(f)) if f.blocks_commands() => format!(" | DRIVE {f:?}"),
            Some(None) => " | DRIVE fault code invalid".to_string(),
            _ => String::new(),
        };
        let rearm = if self.fault == Some(DriveFault::AwaitingRearm) {
            " (check the robot, then `vservo rearm`)"
        } else {
            ""
        };
        format!(
            "t {elapsed_s:6.1} s | step {step} | {epipoles} | goal {pose}{v} | restarts {restarts}{fault}{rearm}"
        )
    }
}
