//! The supervisor's view of the running pipeline: it subscribes to the drive state, the
//! commands and the measurements, tracks the step timeline and the latency, and
//! formats the progress line.

use super::latency::StageLatency;
use super::recorder::{RawFrame, Recorder};
use super::recorder_thread::RecorderThread;
use anyhow::{anyhow, Result};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::Instant;
use vs_geometry::Pose2;
use vs_ipc_types::services::{
    open_drive_state, open_epipole_measurements, open_image_frames, open_velocity_commands,
};
use vs_ipc_types::{
    monotonic_ns, DriveState, EpipoleMeasurement, ImageFrame, MeasurementStatus, VelocityCommand,
};

/// The step value of a converged controller on the wire.
pub const DONE_STEP: u32 = 4;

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
    /// Per-stage latency.
    pub latency: StageLatency,
    /// With `--record`: the recorder and its frame subscription.
    recorder: Option<(RecorderThread, Subscriber<ipc::Service, ImageFrame, ()>)>,
    start: Instant,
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
            latency: StageLatency::new(),
            recorder: None,
            start: Instant::now(),
        })
    }

    /// Records every stage's messages from now on (`--record`).
    pub fn record(&mut self, node: &Node<ipc::Service>, recorder: Recorder) -> Result<()> {
        let frames = open_image_frames(node)?
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow!("record frames: {e:?}"))?;
        self.recorder = Some((RecorderThread::start(recorder)?, frames));
        Ok(())
    }

    /// Closes the recording, if any; returns the frames it had to drop.
    pub fn finish_recording(&mut self) -> Result<u64> {
        match self.recorder.take() {
            Some((r, _)) => {
                let dropped = r.dropped_frames;
                r.finish()?;
                Ok(dropped)
            }
            None => Ok(0),
        }
    }

    /// Drains every subscription.
    pub fn poll(&mut self) -> Result<()> {
        if let Some((rec, frames)) = self.recorder.as_mut() {
            while let Some(f) = frames
                .receive()
                .map_err(|e| anyhow!("receive frame: {e:?}"))?
            {
                rec.frame(RawFrame::copy_of(&f), monotonic_ns())?;
            }
        }
        let mut rec = self.recorder.as_mut().map(|(r, _)| r);
        while let Some(s) = self
            .states
            .receive()
            .map_err(|e| anyhow!("receive drive state: {e:?}"))?
        {
            self.latency.record(&s.header.stamps);
            if let Some(r) = rec.as_deref_mut() {
                r.state(&s, monotonic_ns())?;
            }
            self.state = Some(*s);
        }
        while let Some(c) = self
            .commands
            .receive()
            .map_err(|e| anyhow!("receive command: {e:?}"))?
        {
            let step = c.step as usize;
            if step < self.step_started_s.len() && self.step_started_s[step].is_none() {
                self.step_started_s[step] = Some(self.start.elapsed().as_secs_f64());
            }
            if let Some(r) = rec.as_deref_mut() {
                r.command(&c, monotonic_ns())?;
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
            }
            if let Some(r) = rec.as_deref_mut() {
                r.measurement(&m, monotonic_ns())?;
            }
            self.measurement = Some(*m);
        }
        Ok(())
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
            if c.holding {
                format!("{} (holding)", c.step)
            } else {
                c.step.to_string()
            }
        });
        let epipoles = match &self.measurement {
            Some(m) if m.status == MeasurementStatus::Valid && m.epipoles_defined => {
                let d = if m.feature_error_defined && m.desired_norm_sq_m2 > 0.0 {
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
        format!(
            "t {elapsed_s:6.1} s | step {step} | {epipoles} | goal {pose}{v} | restarts {restarts}"
        )
    }
}
