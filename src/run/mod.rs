//! `vservo run`: starts the four processes under supervision, shows progress, restarts
//! crashed processes, stops the robot first on a signal or an error, and writes a
//! summary. The phases are in [`supervisor`]; a child and its restart policy in
//! `children.rs`.

mod children;
pub mod deployment_file;
#[cfg(test)]
mod deployment_file_fuzz;
pub mod foxglove_messages;
pub mod host_processes;
mod link_watch;
pub mod live_view;
mod liveness;
mod method_counts;
mod monitor;
pub mod realtime;
pub mod recorder;
mod recorder_thread;
pub mod run_lock;
pub mod supervisor;
mod token_file;

use crate::latency::StageFigures;
use anyhow::{Context, Result};
use deployment_file::DeploymentFile;
use opencv::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use supervisor::{Plan, Supervisor};
use vs_geometry::{Pose2, DESIRED_POSE};

/// What `vservo run` was asked to do (its command line).
#[derive(Debug, Clone, clap::Args)]
pub struct RunOptions {
    /// Deployment file.
    #[arg(long, default_value = "configs/sim.toml")]
    pub config: PathBuf,
    /// Initial pose of the simulated robot `X,Y,THETA` (THETA may end in `pi`),
    /// overriding `[scene] initial_pose`.
    #[arg(long, value_parser = crate::args::parse_pose, allow_hyphen_values = true)]
    pub initial: Option<Pose2>,
    /// End when the controller reports convergence (exit code 1 if it does not
    /// within `supervisor.max_run_s`).
    #[arg(long)]
    pub until_converged: bool,
    /// Where to write the summary.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Folder for the desired image and the process logs.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// iceoryx2 prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// Folder of the process executables (default: next to vservo, or `VSERVO_BIN_DIR`).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// The processes log one JSON object per line (to `OUT/logs/NAME.log`).
    #[arg(long)]
    pub log_json: bool,
    /// Record every stage's messages to this MCAP file (Foxglove opens it).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// How the recording encodes frames: `jpeg` (small) or `png` (lossless, for exact
    /// replays).
    #[arg(long, value_enum, default_value = "jpeg")]
    pub record_images: recorder::ImageEncoding,
    /// The recording's form: `foxglove` (JSON) or `ros2` (CDR with ROS 2 message
    /// definitions, as `ros2 bag record` writes MCAP; docs/ROS2.md, "Recordings").
    /// `vservo report` and `vservo replay` read both.
    #[arg(long, value_enum, default_value = "foxglove")]
    pub record_format: recorder::RecordFormat,
    /// Serve the running pipeline to Foxglove (WebSocket, `foxglove.sdk.v1`) at
    /// ADDR:PORT, 127.0.0.1:8765 if none is given; port 0 takes a free one (the
    /// summary's `live_view.address` says which).
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "ADDR:PORT")]
    pub live: Option<std::net::SocketAddr>,
    /// The live view's frames per second at most.
    #[arg(long, default_value_t = 10.0, value_parser = crate::args::parse_positive_hz)]
    pub live_frame_hz: f64,
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The controller reported convergence.
    Converged,
    /// `supervisor.max_run_s` passed first.
    TimeLimit,
    /// SIGINT or SIGTERM.
    Interrupted,
    /// A process crashed more than `supervisor.max_restarts` times.
    TooManyRestarts,
    /// A process crashed `supervisor.crash_loop_count` times within
    /// `crash_loop_window_s` (the summary's `error` names it and its last log line).
    CrashLoop,
    /// The supervisor itself failed (the summary's `error` says how); the robot was
    /// stopped first all the same.
    Failed,
}

/// The JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// How the run ended.
    pub outcome: Outcome,
    /// What failed: the supervisor (outcome [`Outcome::Failed`]), or the recording.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Whether the controller reported convergence.
    pub converged: bool,
    /// From the processes being ready to the end, s.
    pub wall_time_s: f64,
    /// `(x, y, theta)` at the start, m, m, rad.
    pub initial_pose: [f64; 3],
    /// `(x, y, theta)` at the end (the simulated drive's true pose).
    pub final_pose: Option<[f64; 3]>,
    /// Distance of the final pose from the goal, m.
    pub position_error_m: Option<f64>,
    /// `|theta - pi/2|` at the end, degrees.
    pub heading_error_deg: Option<f64>,
    /// Wall time spent in steps 1, 2 and 3, s.
    pub step_durations_s: [f64; 3],
    /// Restarts per process.
    pub restarts: BTreeMap<&'static str, u32>,
    /// Of those, kills of a hung process (no heartbeat within `hang_timeout_ms`).
    pub hangs: BTreeMap<&'static str, u32>,
    /// Control's 200 Hz ticks that were due, over every generation.
    pub control_ticks: u64,
    /// Of those, ticks that ran more than half a period late or not at all.
    pub control_missed_ticks: u64,
    /// The drive's 1 kHz ticks that were due.
    pub drive_ticks: u64,
    /// Of those, the missed ones.
    pub drive_missed_ticks: u64,
    /// `[supervisor] realtime`: `"off"`, `"on"`, or why it was not permitted.
    pub realtime: String,
    /// Valid measurements received.
    pub valid_measurements: u64,
    /// Invalid measurements received (no target, bad frame, ...).
    pub invalid_measurements: u64,
    /// Of those, frames flagged because their heading jumped faster than the robot
    /// turns (vision's `heading_continuity`).
    pub inconsistent_measurements: u64,
    /// Measurements by the model that produced them: `fundamental`, `homography`,
    /// `pure_rotation`, `none` (invalid).
    pub measurement_methods: method_counts::MethodCounts,
    /// The same, over the measurements received while control commanded step 2.
    pub step2_measurement_methods: method_counts::MethodCounts,
    /// The drive's faults: how often it entered each (`CommandTimeout` counts the
    /// stops for want of a fresh command; board faults and `AwaitingRearm` the
    /// motor board's), and the fault it ended with.
    pub drive: monitor::DriveFaultSummary,
    /// Latency per stage.
    pub latency: Vec<StageFigures>,
    /// Frames left out of `--record`'s file because its encoder fell behind.
    pub recording_dropped_frames: u64,
    /// The link to the other host (`[link]`), where this host runs one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<link_watch::LinkSummary>,
    /// `--live`: where the view served, and what it sent and dropped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub live_view: Option<live_view::LiveViewSummary>,
    /// The processes this host ran (`[supervisor] processes`).
    pub processes: Vec<&'static str>,
    /// Where each process's log is.
    pub logs: BTreeMap<&'static str, PathBuf>,
}

impl RunSummary {
    /// The process exit code: 0 converged (or stopped by a signal without
    /// `--until-converged`), 1 otherwise.
    pub fn exit_code(&self, until_converged: bool) -> i32 {
        match self.outcome {
            Outcome::Converged => 0,
            Outcome::Interrupted | Outcome::TimeLimit if !until_converged => 0,
            _ => 1,
        }
    }
}

/// Renders the desired view of the simulated scene to `path`, blurred as the camera
/// blurs (without its noise: a desired image is usually an average of many frames).
fn render_desired(file: &DeploymentFile, path: &Path) -> Result<()> {
    let r = vs_imaging::SimView::new(
        file.scene.camera,
        file.scene.target,
        file.scene.markers.as_ref(),
        file.scene.photos.as_ref(),
    )?;
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(&DESIRED_POSE, &mut px)?;
    if file.camera.blur_sigma_px > 0.0 {
        vs_imaging::sensor::blur_gray(&mut px, w, h, file.camera.blur_sigma_px)
            .context("blur the desired view")?;
    }
    let m = opencv::core::Mat::from_slice(&px)?
        .reshape(1, h as i32)?
        .try_clone()?;
    opencv::imgcodecs::imwrite(
        path.to_string_lossy().as_ref(),
        &m,
        &opencv::core::Vector::new(),
    )
    .with_context(|| format!("write {}", path.display()))?;
    Ok(())
}

/// `vservo render-desired`: checks the deployment file and renders its desired view.
pub fn render_desired_file(config: &Path, out: &Path) -> Result<()> {
    let file: DeploymentFile = vs_deployment::load(config)?;
    render_desired(&file, out)
}

/// The processes a deployment file runs on its host, in start order; the file is
/// checked whole first (as `vservo run` checks it).
pub fn host_processes_of(config: &Path) -> Result<Vec<&'static str>> {
    let file: DeploymentFile = vs_deployment::load(config)?;
    Ok(file.supervisor.processes.names().collect())
}

/// Runs the pipeline; returns the summary (already written to `--json`). On an
/// error after the start, the robot is stopped first, then the summary is written with
/// outcome `failed`, then the error is returned.
pub fn run(opts: &RunOptions) -> Result<RunSummary> {
    // Phase 1: everything is checked before anything starts.
    let plan = Plan::prepare(opts)?;
    let initial = plan.initial;
    let mut sup = Supervisor::new(plan, opts)?;
    // Phases 2 and 3.
    let result = sup
        .start()
        .and_then(|()| sup.supervise(opts.until_converged));
    let wall_time_s = sup.started.map_or(0.0, |t| t.elapsed().as_secs_f64());
    tracing::info!(outcome = ?result.as_ref().ok(), wall_time_s, "stopping the robot, then the processes");
    // Phase 4, whatever ended the run.
    sup.stop();
    let recording = sup.monitor.finish_recording();
    let live_view = match sup.monitor.finish_live_view() {
        Ok(v) => v,
        Err(e) => {
            tracing::warn!(error = %format!("{e:#}"), "the live view ended on an error");
            None
        }
    };
    // A failed recording reports its cause when it is closed: that is the error.
    let result = match (result, &recording) {
        (Err(e), Err(cause)) => Err(e.context(format!("{cause:#}"))),
        (r, _) => r,
    };
    let crash_loop = sup.crash_loop.as_ref().map(ToString::to_string);
    let (outcome, error) = match (&result, &recording) {
        (Err(e), _) => (Outcome::Failed, Some(format!("{e:#}"))),
        (Ok(Outcome::CrashLoop), _) => (Outcome::CrashLoop, crash_loop.clone()),
        // The run ended as it did; the recording of it failed.
        (Ok(o), Err(cause)) => (*o, Some(format!("the recording: {cause:#}"))),
        (Ok(o), Ok(_)) => (*o, None),
    };
    let dropped_frames = *recording.as_ref().unwrap_or(&0);
    if dropped_frames > 0 {
        tracing::warn!(
            dropped_frames,
            "the recording misses frames: the recorder fell behind"
        );
    }
    let restarts = sup
        .children
        .iter()
        .map(|c| (c.spec.name, c.restarts))
        .collect();
    let hangs = sup
        .children
        .iter()
        .map(|c| (c.spec.name, c.hangs))
        .collect();
    let control_ticks = sup.heartbeats.ticks(vs_ipc_types::ProcessRole::Control);
    let drive_ticks = sup.heartbeats.ticks(vs_ipc_types::ProcessRole::Drive);
    let realtime = match &sup.plan.realtime {
        None => "off".to_string(),
        Some(Ok(())) => "on".to_string(),
        Some(Err(why)) => format!("not permitted: {why}"),
    };
    let logs = sup
        .children
        .iter()
        .map(|c| (c.spec.name, c.log_path.clone()))
        .collect();
    let monitor = &sup.monitor;
    let pose = monitor.pose();
    let summary = RunSummary {
        outcome,
        error,
        converged: monitor.converged(),
        wall_time_s,
        initial_pose: [initial.x_m, initial.y_m, initial.theta_rad],
        final_pose: pose.map(|p| [p.x_m, p.y_m, p.theta_rad]),
        position_error_m: pose.map(|p| p.distance_to_origin_m()),
        heading_error_deg: pose.map(|p| p.heading_error_rad().abs().to_degrees()),
        step_durations_s: monitor.step_durations_s(wall_time_s),
        restarts,
        hangs,
        control_ticks: control_ticks.ticks,
        control_missed_ticks: control_ticks.missed,
        drive_ticks: drive_ticks.ticks,
        drive_missed_ticks: drive_ticks.missed,
        realtime,
        valid_measurements: monitor.valid_measurements,
        invalid_measurements: monitor.invalid_measurements,
        inconsistent_measurements: monitor.inconsistent_measurements,
        measurement_methods: monitor.methods.clone(),
        step2_measurement_methods: monitor.step2_methods.clone(),
        drive: monitor.drive_faults(),
        latency: monitor.latency.figures(),
        recording_dropped_frames: dropped_frames,
        link: sup.link.as_ref().map(link_watch::LinkWatch::summary),
        live_view,
        processes: sup.plan.file.supervisor.processes.names().collect(),
        logs,
    };
    let ipc_config = sup.plan.ipc_config.clone();
    drop(sup);
    supervisor::remove_prefix_resources(&ipc_config);
    if let Some(path) = &opts.json {
        crate::private_file::write(path, &(serde_json::to_string_pretty(&summary)? + "\n"))?;
    }
    result?;
    recording?;
    if let Some(crash_loop) = crash_loop {
        // Exit non-zero with the message; the summary is written.
        anyhow::bail!(crash_loop);
    }
    if let Some(path) = &opts.record {
        let dir = opts.out.join("report");
        crate::report::write(path, &dir).context("write the run report")?;
        tracing::info!(report = %dir.join("report.md").display(), "report written");
    }
    Ok(summary)
}
