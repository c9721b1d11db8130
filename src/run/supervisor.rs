//! The supervisor's phases, one method each:
//!
//! 1. [`Plan::prepare`]: check everything and decide what to start; nothing runs yet.
//! 2. [`Supervisor::start`]: this host's processes (`[supervisor] processes`) in order (drive, link, camera, vision, control),
//!    each awaited until it prints `READY`.
//! 3. [`Supervisor::supervise`]: watch the run, kill hung processes (no heartbeat
//!    within `hang_timeout_ms`), restart crashed ones under their [`RestartPolicy`],
//!    show progress, until convergence, the time limit, a signal, a crash loop, or an
//!    error.
//! 4. [`Supervisor::stop`]: stop the robot first (control sends its last held
//!    command and exits; the drive reports zero velocity after that), then the rest.
//!    It runs whatever ended phase 2 or 3, errors included, and from `Drop` if the
//!    supervisor is left any other way.

use super::children::{ChildSpec, CrashVerdict, ReadyReport, RestartPolicy, Supervised};
use super::deployment_file::DeploymentFile;
use super::link_watch::LinkWatch;
use super::live_view::LiveView;
use super::liveness::Heartbeats;
use super::monitor::Monitor;
use super::realtime::RealtimeSettings;
use super::run_lock::RunLock;
use super::token_file::TokenFile;
use super::{recorder, Outcome, RunOptions};
use anyhow::{anyhow, bail, Context, Result};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::time::{Duration, Instant};
use vs_geometry::Pose2;
use vs_ipc_types::monotonic_ns;
use vs_ipc_types::services::{config_with_prefix, remove_dead_nodes};

/// Phase 1: what the run will start, checked before anything starts.
pub struct Plan {
    /// The whole deployment file.
    pub file: DeploymentFile,
    /// The iceoryx2 prefix.
    pub prefix: String,
    /// Its iceoryx2 configuration.
    pub ipc_config: Config,
    /// Where the robot starts.
    pub initial: Pose2,
    /// The processes, in [`super::host_processes::START_ORDER`].
    pub specs: Vec<ChildSpec>,
    /// The process logs.
    pub log_dir: PathBuf,
    /// Whether control and the drive got the real-time settings they asked for
    /// (`None`: not asked for; `Some(Err)`: not permitted, the reason).
    pub realtime: Option<std::result::Result<(), String>>,
    /// The run's session token (drive and control act only on requests with it).
    pub session_token: u64,
}

/// Whether the real-time settings were probed (`None`: not asked for), and why they
/// were refused.
type RealtimeProbe = Option<std::result::Result<(), String>>;

/// Control's and the drive's real-time settings, if asked for and permitted.
fn realtime_settings(
    file: &DeploymentFile,
) -> Result<(RealtimeProbe, [Option<RealtimeSettings>; 2])> {
    let sup = &file.supervisor;
    if !sup.realtime {
        return Ok((None, [None, None]));
    }
    let cpus: Vec<usize> = sup.realtime_cpu.into_iter().collect();
    let control =
        RealtimeSettings::new(sup.control_priority, &cpus).context("supervisor.realtime_cpu")?;
    let drive =
        RealtimeSettings::new(sup.drive_priority, &cpus).context("supervisor.realtime_cpu")?;
    match control.probe().and_then(|()| drive.probe()) {
        Ok(()) => {
            tracing::info!(control = ?control, drive = ?drive, "real-time settings for control and the drive");
            Ok((Some(Ok(())), [Some(control), Some(drive)]))
        }
        Err(e) => {
            tracing::warn!(reason = %e, "real-time settings not permitted (root, CAP_SYS_NICE or an RLIMIT_RTPRIO of the priority is needed): control and the drive run without them");
            Ok((Some(Err(e.to_string())), [None, None]))
        }
    }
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

impl Plan {
    /// Reads and checks the deployment file, finds the binaries, renders the desired
    /// view of a simulated scene, and draws the run's session token.
    pub fn prepare(opts: &RunOptions) -> Result<Self> {
        let file: DeploymentFile = vs_deployment::load(&opts.config)?;
        let prefix = opts
            .prefix
            .clone()
            .unwrap_or_else(|| file.iceoryx.prefix.clone());
        let ipc_config = config_with_prefix(&prefix).context("prefix")?;
        let initial = opts.initial.unwrap_or(file.scene.initial_pose.pose());
        let bins = bin_dir(opts)?;
        for name in file.supervisor.processes.names() {
            let program = bins.join(format!("vs-{name}"));
            if !program.is_file() {
                bail!("{} not found in {}: build the processes with `cargo build --release --workspace --bins`", program.display(), bins.display());
            }
        }
        // A calibration with a wrong shape or NaNs is refused before anything starts,
        // not by a camera process in a restart loop.
        if let Some(cal) = &file.scene.calibration_file {
            vs_imaging::calibration::read_camera(cal).context("[scene] calibration_file")?;
        }
        // So are photographs that are missing or not images.
        if let Some(photos) = &file.scene.photos {
            vs_imaging::PhotoTarget::from_scene(photos)?;
        }
        let log_dir = opts.out.join("logs");
        std::fs::create_dir_all(&log_dir)
            .with_context(|| format!("create {}", log_dir.display()))?;
        let desired = match &file.vision.desired_image {
            Some(p) => p.clone(),
            None => {
                let p = opts.out.join("desired.png");
                super::render_desired(&file, &p)?;
                p
            }
        };
        let token = vs_ipc_types::session::new_token().context("draw the session token")?;
        let session = vec![(
            vs_ipc_types::session::SESSION_TOKEN_ENV.to_string(),
            vs_ipc_types::session::format_token(token),
        )];
        let mut common = vec![
            "--config".to_string(),
            opts.config.to_string_lossy().to_string(),
            "--prefix".to_string(),
            prefix.clone(),
        ];
        if opts.log_json {
            common.push("--log-json".into());
        }
        let (realtime, [control_rt, drive_rt]) = realtime_settings(&file)?;
        let spec = |name: &'static str,
                    extra: &[String],
                    initial,
                    env: &[(String, String)],
                    realtime: Option<RealtimeSettings>| {
            let mut args = common.clone();
            args.extend_from_slice(extra);
            ChildSpec {
                name,
                program: bins.join(format!("vs-{name}")),
                args,
                initial,
                env: env.to_vec(),
                realtime,
            }
        };
        let all = [
            spec("ros2-robot", &[], Some(initial), &[], None),
            spec("drive", &[], Some(initial), &session, drive_rt),
            spec("link", &[], None, &[], None),
            spec("camera", &[], None, &[], None),
            spec(
                "vision",
                &["--desired".into(), desired.to_string_lossy().to_string()],
                None,
                &[],
                None,
            ),
            spec("control", &[], None, &session, control_rt),
        ];
        let here = file.supervisor.processes;
        let specs: Vec<ChildSpec> = all.into_iter().filter(|s| here.runs(s.name)).collect();
        Ok(Self {
            file,
            prefix,
            ipc_config,
            initial,
            specs,
            log_dir,
            realtime,
            session_token: token,
        })
    }
}

/// Why supervision ended early: the process in a crash loop, and what it said last.
#[derive(Debug, Clone)]
pub struct CrashLoop {
    /// The process.
    pub name: &'static str,
    /// Its crashes within the window.
    pub count: u32,
    /// The window, s.
    pub window_s: f64,
    /// The last line of its log.
    pub last_log_line: String,
}

impl std::fmt::Display for CrashLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} crashed {} times within {} s (a crash loop): the robot and every process were stopped; its last log line: {}",
            self.name, self.count, self.window_s, self.last_log_line
        )
    }
}

/// Phases 2-4: the running pipeline.
pub struct Supervisor {
    /// The plan it runs.
    pub plan: Plan,
    /// Its node (dropped last).
    pub node: Node<ipc::Service>,
    /// What it has seen of the pipeline.
    pub monitor: Monitor,
    /// The processes' heartbeats and tick counts.
    pub heartbeats: Heartbeats,
    /// The link to the other host, where this host runs one.
    pub link: Option<LinkWatch>,
    /// The crash loop that ended the run, if one did.
    pub crash_loop: Option<CrashLoop>,
    /// The processes started so far, in [`super::host_processes::START_ORDER`].
    pub children: Vec<Supervised>,
    ready_tx: Sender<ReadyReport>,
    ready_rx: Receiver<ReadyReport>,
    policy: RestartPolicy,
    stopped: bool,
    /// When supervision began (all processes ready).
    pub started: Option<Instant>,
    /// The token left for `vservo rearm` (removed with the run).
    _token_file: TokenFile,
    /// This run's hold on its prefix (dropped last: the processes are gone by then).
    _run_lock: RunLock,
}

impl Supervisor {
    /// Joins the deployment's shared memory (after removing what dead nodes of an
    /// earlier run left) and subscribes to what it watches and records.
    pub fn new(plan: Plan, opts: &RunOptions) -> Result<Self> {
        let run_lock = RunLock::acquire(&plan.prefix, &opts.config)?;
        let token_file = TokenFile::write(&plan.prefix, plan.session_token)?;
        let cleaned = remove_dead_nodes(&plan.ipc_config);
        if cleaned > 0 {
            tracing::warn!(cleaned, prefix = %plan.prefix, "removed resources of dead nodes from an earlier run");
        }
        let node = NodeBuilder::new()
            .config(&plan.ipc_config)
            .create::<ipc::Service>()
            .map_err(|e| anyhow!("create supervisor node: {e:?}"))?;
        let mut monitor = Monitor::new(&node)?;
        if let Some(path) = &opts.record {
            monitor.record(
                &node,
                recorder::Recorder::create(path, opts.record_images, opts.record_format)?,
            )?;
        }
        if let Some(address) = opts.live {
            let view = LiveView::start(address, opts.live_frame_hz)?;
            eprintln!(
                "live view: in Foxglove, Open connection -> ws://{}",
                view.address()
            );
            monitor.stream_live(&node, view)?;
        }
        let heartbeats = Heartbeats::new(&node)?;
        let link = match (&plan.file.link, plan.file.supervisor.processes.runs("link")) {
            (Some(config), true) => {
                let protection = super::link_watch::protection(config);
                if config.is_open_plaintext() {
                    tracing::warn!(%protection, "link");
                    eprintln!("WARNING: link: {protection}");
                } else {
                    tracing::info!(%protection, "link");
                }
                Some(LinkWatch::new(&node, config)?)
            }
            _ => None,
        };
        let sup = plan.file.supervisor;
        let policy = RestartPolicy {
            initial: Duration::from_millis(sup.restart_backoff_initial_ms),
            max: Duration::from_millis(sup.restart_backoff_max_ms),
            reset_after: Duration::from_secs_f64(sup.restart_backoff_reset_s),
            max_restarts: sup.max_restarts,
            crash_loop_count: sup.crash_loop_count,
            crash_loop_window: Duration::from_secs_f64(sup.crash_loop_window_s),
            hang_timeout: Duration::from_millis(sup.hang_timeout_ms),
            first_beat_timeout: Duration::from_secs_f64(sup.ready_timeout_s),
        };
        let (ready_tx, ready_rx) = channel();
        Ok(Self {
            plan,
            node,
            monitor,
            heartbeats,
            link,
            crash_loop: None,
            children: Vec::new(),
            ready_tx,
            ready_rx,
            policy,
            stopped: false,
            started: None,
            _token_file: token_file,
            _run_lock: run_lock,
        })
    }

    /// Phase 2: starts the processes in order, each awaited until ready.
    pub fn start(&mut self) -> Result<()> {
        let timeout = Duration::from_secs_f64(self.plan.file.supervisor.ready_timeout_s);
        for spec in self.plan.specs.clone() {
            let child = Supervised::start(spec, self.policy, &self.plan.log_dir, &self.ready_tx)?;
            self.children.push(child);
            let child = self.children.last_mut().context("just started")?;
            await_ready(&self.ready_rx, child, timeout)?;
            tracing::info!(name = child.spec.name, pid = child.pid(), "ready");
            if let (Some(rt), Some(pid)) = (&child.spec.realtime, child.pid()) {
                let policies = super::realtime::thread_policies(pid);
                let fifo = policies
                    .iter()
                    .filter(|(p, prio)| *p == libc::SCHED_FIFO && *prio == rt.priority)
                    .count();
                tracing::info!(name = child.spec.name, threads = policies.len(), fifo, priority = rt.priority, cpus = ?rt.cpus(), "real-time scheduling");
            }
        }
        self.started = Some(Instant::now());
        Ok(())
    }

    /// Phase 3: supervises until the run ends; an error ends it too (the caller then
    /// stops everything, robot first).
    pub fn supervise(&mut self, until_converged: bool) -> Result<Outcome> {
        let sup = self.plan.file.supervisor;
        let start = self.started.unwrap_or_else(Instant::now);
        let mut next_progress = Instant::now();
        loop {
            if let Some(outcome) = self.watch()? {
                return Ok(outcome);
            }
            if until_converged && self.monitor.converged() {
                return Ok(Outcome::Converged);
            }
            if start.elapsed().as_secs_f64() >= sup.max_run_s {
                return Ok(if self.monitor.converged() {
                    Outcome::Converged
                } else {
                    Outcome::TimeLimit
                });
            }
            if Instant::now() >= next_progress {
                eprintln!("{}", self.progress_line());
                next_progress += Duration::from_secs_f64(sup.progress_interval_s);
            }
            if !self.sleep(Duration::from_millis(10)) {
                return Ok(Outcome::Interrupted);
            }
        }
    }

    /// One look at the pipeline: drains what the processes published, kills hung
    /// processes, reaps and restarts crashed ones. Returns the outcome that ends the
    /// run if one does (a crash loop, the restarts used up).
    pub fn watch(&mut self) -> Result<Option<Outcome>> {
        self.monitor.poll()?;
        if let Some(link) = self.link.as_mut() {
            link.poll()?;
        }
        self.watch_heartbeats()?;
        match self.restart_crashed()? {
            None => {}
            Some(CrashVerdict::CrashLoop { .. }) => return Ok(Some(Outcome::CrashLoop)),
            Some(_) => return Ok(Some(Outcome::TooManyRestarts)),
        }
        while let Ok((name, generation)) = self.ready_rx.try_recv() {
            tracing::info!(name, generation, "ready again");
        }
        Ok(None)
    }

    /// The progress line, from the start of supervision.
    pub fn progress_line(&self) -> String {
        let elapsed = self.started.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let restarts = self.children.iter().map(|c| c.restarts).sum();
        let line = self.monitor.progress_line(elapsed, restarts);
        match &self.link {
            Some(l) if l.connected() => format!("{line} | link up"),
            Some(_) => format!("{line} | link DOWN"),
            None => line,
        }
    }

    /// Sleeps, or returns `false` on SIGINT or SIGTERM.
    pub fn sleep(&self, duration: Duration) -> bool {
        vs_ipc_types::shutdown::sleep(&self.node, duration)
    }

    /// The pids of the running processes, by name.
    pub fn pids(&self) -> Vec<(&'static str, u32)> {
        self.children
            .iter()
            .filter_map(|c| c.pid().map(|p| (c.spec.name, p)))
            .collect()
    }

    /// Notes every heartbeat, and kills a process that has been silent past its
    /// limit: [`Self::restart_crashed`] then reaps it and restarts it as a crash.
    fn watch_heartbeats(&mut self) -> Result<()> {
        let now = Instant::now();
        for beat in self.heartbeats.poll()? {
            if let Some(c) = self.child(beat.name) {
                c.on_heartbeat(beat.pid, now);
            }
        }
        for c in self.children.iter_mut() {
            if let Some(silent) = c.silent_for(now) {
                tracing::error!(
                    name = c.spec.name,
                    pid = c.pid(),
                    silent_ms = silent.as_millis() as u64,
                    "hung: no heartbeat; killing it (SIGKILL) to restart it"
                );
                c.kill_hung();
            }
        }
        Ok(())
    }

    /// Reaps crashed processes and restarts those that are due; returns the verdict
    /// that ends the run (a crash loop, or the restarts used up), if any.
    fn restart_crashed(&mut self) -> Result<Option<CrashVerdict>> {
        let pose = self.monitor.pose();
        for c in self.children.iter_mut() {
            if let Some(status) = c.reap() {
                let cleaned = remove_dead_nodes(&self.plan.ipc_config);
                if c.spec.initial.is_some() {
                    // The drive and the simulated ROS 2 robot carry on from where the
                    // robot is, not from the run's start.
                    if let Some(p) = pose {
                        c.spec.initial = Some(p);
                    }
                }
                match c.on_crash() {
                    CrashVerdict::Restart(delay) => {
                        tracing::warn!(name = c.spec.name, %status, cleaned, ?delay, restarts = c.restarts, "process exited; restarting")
                    }
                    verdict @ CrashVerdict::CrashLoop { count, window } => {
                        let crash_loop = CrashLoop {
                            name: c.spec.name,
                            count,
                            window_s: window.as_secs_f64(),
                            last_log_line: c.last_log_line(),
                        };
                        tracing::error!(%status, "{crash_loop}");
                        self.crash_loop = Some(crash_loop);
                        return Ok(Some(verdict));
                    }
                    verdict @ CrashVerdict::RestartsUsedUp => {
                        tracing::error!(name = c.spec.name, %status, restarts = c.restarts, "process exited; too many restarts");
                        return Ok(Some(verdict));
                    }
                }
            }
            if c.restart_if_due(&self.ready_tx)? {
                tracing::info!(
                    name = c.spec.name,
                    pid = c.pid(),
                    restarts = c.restarts,
                    initial = ?c.spec.initial,
                    "restarted"
                );
            }
        }
        Ok(None)
    }

    fn child(&mut self, name: &str) -> Option<&mut Supervised> {
        self.children.iter_mut().find(|c| c.spec.name == name)
    }

    /// Phase 4: stops the robot first, then every process. Control gets SIGTERM and
    /// sends its last, held zero command; the supervisor then waits (up to
    /// `stop_timeout_ms`) for a drive state *published after control exited* that
    /// shows zero velocity, so a state from before the hold cannot pass for it; then
    /// camera, vision and drive get SIGTERM (the drive commands its motors to zero on
    /// the way out). Idempotent.
    pub fn stop(&mut self) {
        if self.stopped {
            return;
        }
        self.stopped = true;
        let stop_timeout = Duration::from_millis(self.plan.file.supervisor.stop_timeout_ms);
        for c in self.children.iter_mut() {
            // No restart from here on.
            c.cancel_restart();
        }
        if let Some(control) = self.child("control") {
            control.terminate();
            control.wait_or_kill(stop_timeout);
        }
        let control_gone_ns = monotonic_ns();
        let drive_running = self.child("drive").is_some_and(|d| d.is_running());
        if drive_running {
            let until = Instant::now() + stop_timeout;
            let mut stopped = false;
            while Instant::now() < until {
                let _ = self.monitor.poll();
                if self.monitor.state.is_some_and(|s| {
                    s.published_ns >= control_gone_ns
                        && s.applied_v_m_s == 0.0
                        && s.applied_omega_rad_s == 0.0
                }) {
                    stopped = true;
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            if !stopped {
                tracing::warn!(
                    ?stop_timeout,
                    "the drive did not report zero velocity after control stopped"
                );
            }
        }
        for name in ["camera", "vision", "drive", "link", "ros2-robot"] {
            if let Some(c) = self.child(name) {
                c.terminate();
            }
        }
        for c in self.children.iter_mut() {
            if !c.wait_or_kill(Duration::from_secs(3)) {
                tracing::warn!(name = c.spec.name, "did not exit on SIGTERM; killed");
            }
        }
        // Drain what the processes said last (the drive's final state).
        let _ = self.monitor.poll();
    }
}

impl Drop for Supervisor {
    /// Whatever way the supervisor is left, the robot is stopped first.
    fn drop(&mut self) {
        self.stop();
    }
}

/// After the supervisor (the last node of the prefix) is dropped: removes every
/// resource of the prefix, the per-prefix management segment included.
pub fn remove_prefix_resources(config: &Config) {
    remove_dead_nodes(config);
    // SAFETY: the children have exited and the supervisor's node is dropped; a
    // concurrent user of the same prefix would be a second deployment with the same
    // name, which the prefix exists to prevent.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(config) };
}

/// Waits for `child`'s READY (of its current generation) or fails after `timeout`.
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
        if vs_ipc_types::shutdown::requested() {
            bail!("interrupted while {} was starting", child.spec.name);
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
