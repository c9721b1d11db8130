//! `vservo run`: starts the four processes under supervision, shows progress, restarts
//! crashed processes, stops the robot first on a signal, and writes a summary.

mod children;
pub mod deployment_file;
mod latency;
pub use latency::StageLatency;
mod monitor;
pub mod recorder;
mod recorder_thread;

use anyhow::{anyhow, bail, Context, Result};
use children::{Backoff, ChildSpec, ReadyReport, Supervised};
use deployment_file::DeploymentFile;
use iceoryx2::prelude::*;
use latency::StageFigures;
use monitor::Monitor;
use opencv::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_ipc_types::services::{config_with_prefix, remove_dead_nodes};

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
}

/// The JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// How the run ended.
    pub outcome: Outcome,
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
    /// Valid measurements received.
    pub valid_measurements: u64,
    /// Invalid measurements received (no target, bad frame, ...).
    pub invalid_measurements: u64,
    /// Latency per stage.
    pub latency: Vec<StageFigures>,
    /// Frames left out of `--record`'s file because its encoder fell behind.
    pub recording_dropped_frames: u64,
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
    let r = vs_camera::Renderer::new(file.scene.camera, file.scene.target);
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(&DESIRED_POSE, &mut px);
    if file.camera.blur_sigma_px > 0.0 {
        vs_camera::sensor::blur_gray(&mut px, w, h, file.camera.blur_sigma_px)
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

fn bin_dir(opts: &RunOptions) -> Result<PathBuf> {
    if let Some(d) = opts
        .bin_dir
        .clone()
        .or_else(|| std::env::var_os("VSERVO_BIN_DIR").map(PathBuf::from))
    {
        return Ok(d);
    }
    let exe = std::env::current_exe().context("locate vservo")?;
    exe.parent()
        .map(Path::to_path_buf)
        .ok_or_else(|| anyhow!("vservo has no parent directory"))
}

/// Waits for `name`'s READY (generation `generation`) or fails after `timeout`.
fn await_ready(
    ready: &Receiver<ReadyReport>,
    child: &mut Supervised,
    timeout: Duration,
) -> Result<()> {
    let until = Instant::now() + timeout;
    loop {
        if let Some(status) = child.reap() {
            bail!(
                "{} exited during start-up ({status}); see {}",
                child.spec.name,
                child.log_path.display()
            );
        }
        match ready.recv_timeout(Duration::from_millis(20)) {
            Ok((name, generation)) if name == child.spec.name && generation == child.restarts => {
                return Ok(())
            }
            Ok(_) | Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(e) => bail!("readiness channel: {e}"),
        }
        if Instant::now() >= until {
            bail!(
                "{} not ready within {timeout:?}; see {}",
                child.spec.name,
                child.log_path.display()
            );
        }
    }
}

/// Runs the pipeline; returns the summary (already written to `--json`).
pub fn run(opts: &RunOptions) -> Result<RunSummary> {
    // Everything is checked before anything starts.
    let file: DeploymentFile = vs_deployment::load(&opts.config)?;
    let prefix = opts
        .prefix
        .clone()
        .unwrap_or_else(|| file.iceoryx.prefix.clone());
    let ipc_config = config_with_prefix(&prefix).context("prefix")?;
    let initial = opts.initial.unwrap_or(file.scene.initial_pose.pose());
    let bins = bin_dir(opts)?;
    for name in ["vs-drive", "vs-camera", "vs-vision", "vs-control"] {
        if !bins.join(name).is_file() {
            bail!("{} not found in {}: build the processes with `cargo build --release --workspace --bins`", name, bins.display());
        }
    }
    let log_dir = opts.out.join("logs");
    std::fs::create_dir_all(&log_dir).with_context(|| format!("create {}", log_dir.display()))?;
    let desired = match &file.vision.desired_image {
        Some(p) => p.clone(),
        None => {
            let p = opts.out.join("desired.png");
            render_desired(&file, &p)?;
            p
        }
    };
    let cleaned = remove_dead_nodes(&ipc_config);
    if cleaned > 0 {
        tracing::warn!(cleaned, %prefix, "removed resources of dead nodes from an earlier run");
    }
    let node = NodeBuilder::new()
        .config(&ipc_config)
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create supervisor node: {e:?}"))?;
    let mut monitor = Monitor::new(&node)?;
    if let Some(path) = &opts.record {
        monitor.record(&node, recorder::Recorder::create(path, opts.record_images)?)?;
    }

    let config_arg = opts.config.to_string_lossy().to_string();
    let common = |extra: &[String]| -> Vec<String> {
        let mut a = vec![
            "--config".to_string(),
            config_arg.clone(),
            "--prefix".to_string(),
            prefix.clone(),
        ];
        if opts.log_json {
            a.push("--log-json".into());
        }
        a.extend_from_slice(extra);
        a
    };
    let specs = [
        ChildSpec {
            name: "drive",
            program: bins.join("vs-drive"),
            args: common(&[
                "--initial".into(),
                format!("{},{},{}", initial.x_m, initial.y_m, initial.theta_rad),
            ]),
        },
        ChildSpec {
            name: "camera",
            program: bins.join("vs-camera"),
            args: common(&[]),
        },
        ChildSpec {
            name: "vision",
            program: bins.join("vs-vision"),
            args: common(&["--desired".into(), desired.to_string_lossy().to_string()]),
        },
        ChildSpec {
            name: "control",
            program: bins.join("vs-control"),
            args: common(&[]),
        },
    ];
    let sup = file.supervisor;
    let (ready_tx, ready_rx) = channel();
    let mut children: Vec<Supervised> = Vec::new();
    for spec in specs {
        let mut child = Supervised::start(spec, &log_dir, &ready_tx)?;
        if let Err(e) = await_ready(
            &ready_rx,
            &mut child,
            Duration::from_secs_f64(sup.ready_timeout_s),
        ) {
            children.push(child);
            shutdown(
                &mut children,
                &mut monitor,
                &node,
                Duration::from_millis(sup.stop_timeout_ms),
            );
            remove_dead_nodes(&ipc_config);
            return Err(e);
        }
        tracing::info!(name = child.spec.name, pid = child.pid(), "ready");
        children.push(child);
    }

    let backoff = Backoff {
        initial: Duration::from_millis(sup.restart_backoff_initial_ms),
        max: Duration::from_millis(sup.restart_backoff_max_ms),
        reset_after: Duration::from_secs_f64(sup.restart_backoff_reset_s),
    };
    let start = Instant::now();
    let mut next_progress = Instant::now();
    let outcome = loop {
        monitor.poll()?;
        if opts.until_converged && monitor.converged() {
            break Outcome::Converged;
        }
        if start.elapsed().as_secs_f64() >= sup.max_run_s {
            break if monitor.converged() {
                Outcome::Converged
            } else {
                Outcome::TimeLimit
            };
        }
        let mut too_many = false;
        for c in children.iter_mut() {
            if let Some(status) = c.reap() {
                let cleaned = remove_dead_nodes(&ipc_config);
                let delay = c.schedule_restart(&backoff);
                tracing::warn!(name = c.spec.name, %status, cleaned, ?delay, restarts = c.restarts, "process exited; restarting");
                too_many |= c.restarts >= sup.max_restarts;
            }
            if c.restart_if_due(&ready_tx)? {
                tracing::info!(
                    name = c.spec.name,
                    pid = c.pid(),
                    restarts = c.restarts,
                    "restarted"
                );
            }
        }
        while let Ok((name, generation)) = ready_rx.try_recv() {
            tracing::info!(name, generation, "ready again");
        }
        if too_many {
            break Outcome::TooManyRestarts;
        }
        if Instant::now() >= next_progress {
            let restarts = children.iter().map(|c| c.restarts).sum();
            eprintln!(
                "{}",
                monitor.progress_line(start.elapsed().as_secs_f64(), restarts)
            );
            next_progress += Duration::from_secs_f64(sup.progress_interval_s);
        }
        if node.wait(Duration::from_millis(10)).is_err() {
            break Outcome::Interrupted;
        }
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    tracing::info!(
        ?outcome,
        wall_time_s,
        "stopping the robot, then the processes"
    );
    shutdown(
        &mut children,
        &mut monitor,
        &node,
        Duration::from_millis(sup.stop_timeout_ms),
    );

    let dropped_frames = monitor.finish_recording()?;
    if dropped_frames > 0 {
        tracing::warn!(
            dropped_frames,
            "the recording misses frames: the recorder fell behind"
        );
    }
    let pose = monitor.pose();
    let summary = RunSummary {
        outcome,
        converged: monitor.converged(),
        wall_time_s,
        initial_pose: [initial.x_m, initial.y_m, initial.theta_rad],
        final_pose: pose.map(|p| [p.x_m, p.y_m, p.theta_rad]),
        position_error_m: pose.map(|p| p.distance_to_origin_m()),
        heading_error_deg: pose.map(|p| p.heading_error_rad().abs().to_degrees()),
        step_durations_s: monitor.step_durations_s(wall_time_s),
        restarts: children.iter().map(|c| (c.spec.name, c.restarts)).collect(),
        valid_measurements: monitor.valid_measurements,
        invalid_measurements: monitor.invalid_measurements,
        latency: monitor.latency.figures(),
        recording_dropped_frames: dropped_frames,
        logs: children
            .iter()
            .map(|c| (c.spec.name, c.log_path.clone()))
            .collect(),
    };
    drop(monitor);
    drop(node);
    remove_dead_nodes(&ipc_config);
    // Every node of this prefix is gone: the per-prefix management segment can go too.
    // SAFETY: the children have exited and this process's only node is dropped; a
    // concurrent user of the same prefix would be a second deployment with the same
    // name, which the prefix exists to prevent.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&ipc_config) };
    if let Some(path) = &opts.json {
        std::fs::write(path, serde_json::to_string_pretty(&summary)? + "\n")
            .with_context(|| format!("write {}", path.display()))?;
    }
    if let Some(path) = &opts.record {
        let dir = opts.out.join("report");
        crate::report::write(path, &dir).context("write the run report")?;
        tracing::info!(report = %dir.join("report.md").display(), "report written");
    }
    Ok(summary)
}

/// Stops the robot first (control sends a last zero, held command and exits; the
/// drive brakes), waits until the drive reports it stopped, then stops the others.
fn shutdown(
    children: &mut [Supervised],
    monitor: &mut Monitor,
    node: &Node<ipc::Service>,
    stop_timeout: Duration,
) {
    let by_name =
        |children: &mut [Supervised], name: &str| children.iter().position(|c| c.spec.name == name);
    if let Some(i) = by_name(children, "control") {
        children[i].terminate();
        children[i].wait_or_kill(stop_timeout);
    }
    let until = Instant::now() + stop_timeout;
    while Instant::now() < until {
        let _ = monitor.poll();
        if monitor
            .state
            .is_some_and(|s| s.applied_v_m_s == 0.0 && s.applied_omega_rad_s == 0.0)
        {
            break;
        }
        let _ = node.wait(Duration::from_millis(5));
    }
    for name in ["camera", "vision", "drive"] {
        if let Some(i) = by_name(children, name) {
            children[i].terminate();
        }
    }
    for c in children.iter_mut() {
        if !c.wait_or_kill(Duration::from_secs(3)) {
            tracing::warn!(name = c.spec.name, "did not exit on SIGTERM; killed");
        }
    }
}
