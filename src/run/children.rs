//! One supervised child process: how it is started (with its real-time settings),
//! its restart policy, crash and crash-loop detection, hang detection from its
//! heartbeat, and how it is stopped.

use super::realtime::RealtimeSettings;
use anyhow::{Context, Result};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};
use vs_geometry::Pose2;

/// A child's readiness report: its name and the generation (restart count) it
/// belongs to.
pub type ReadyReport = (&'static str, u32);

/// How to start one process.
#[derive(Debug, Clone)]
pub struct ChildSpec {
    /// Short name (`camera`, `vision`, `control`, `drive`).
    pub name: &'static str,
    /// The executable.
    pub program: PathBuf,
    /// Its arguments, but for `--initial`.
    pub args: Vec<String>,
    /// The pose it starts from (`--initial X,Y,THETA`), for the drive and the
    /// simulated ROS 2 robot: the run's initial pose at first, the last reported pose
    /// when it is restarted, so that a restart does not jump the robot back to the
    /// start.
    pub initial: Option<Pose2>,
    /// Environment variables it gets beyond the supervisor's own.
    pub env: Vec<(String, String)>,
    /// SCHED_FIFO and CPU affinity, applied between fork and exec, so that every
    /// thread of the process has them (`[supervisor] realtime`).
    pub realtime: Option<RealtimeSettings>,
}

impl ChildSpec {
    fn command_args(&self) -> Vec<String> {
        let mut a = self.args.clone();
        if let Some(p) = self.initial {
            a.push("--initial".into());
            a.push(format!("{},{},{}", p.x_m, p.y_m, p.theta_rad));
        }
        a
    }
}

/// When a crashed process is started again, and when the run gives up on it.
#[derive(Debug, Clone, Copy)]
pub struct RestartPolicy {
    /// First delay.
    pub initial: Duration,
    /// Longest delay.
    pub max: Duration,
    /// Uptime after which the delay is reset.
    pub reset_after: Duration,
    /// Restarts after which the run is abandoned.
    pub max_restarts: u32,
    /// This many crashes ...
    pub crash_loop_count: u32,
    /// ... within this long are a crash loop: the run stops.
    pub crash_loop_window: Duration,
    /// A process that has beaten once and then not for this long is hung.
    pub hang_timeout: Duration,
    /// Before its first beat, a (re)started process has this long (it may be loading
    /// its desired image): the start-up timeout.
    pub first_beat_timeout: Duration,
}

/// What the supervisor does about a process that exited.
#[derive(Debug, Clone, PartialEq)]
pub enum CrashVerdict {
    /// Start it again after this delay.
    Restart(Duration),
    /// `count` crashes within `window`: stop everything.
    CrashLoop {
        /// Crashes within the window.
        count: u32,
        /// The window.
        window: Duration,
    },
    /// `max_restarts` used up.
    RestartsUsedUp,
}

/// One supervised process.
#[derive(Debug)]
pub struct Supervised {
    /// How it is started.
    pub spec: ChildSpec,
    policy: RestartPolicy,
    child: Option<Child>,
    started_at: Instant,
    /// Restarts after crashes so far.
    pub restarts: u32,
    backoff: Duration,
    restart_due: Option<Instant>,
    /// Its log file (its stderr).
    pub log_path: PathBuf,
    /// When it crashed, within the crash-loop window.
    crashes: VecDeque<Instant>,
    /// When the current generation last beat (`None`: not yet).
    last_beat: Option<Instant>,
    /// Times it was killed as hung.
    pub hangs: u32,
    /// The current generation was sent SIGKILL as hung and is not reaped yet.
    killed_as_hung: bool,
}

/// Sends `sig` to a child.
fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) with a pid we own; at worst it fails with ESRCH.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

impl Supervised {
    /// Starts the process. Its stdout is watched for the `READY` line, its stderr
    /// appended to `logs/NAME.log`.
    pub fn start(
        spec: ChildSpec,
        policy: RestartPolicy,
        log_dir: &Path,
        ready: &Sender<ReadyReport>,
    ) -> Result<Self> {
        let log_path = log_dir.join(format!("{}.log", spec.name));
        let mut s = Self {
            spec,
            policy,
            child: None,
            started_at: Instant::now(),
            restarts: 0,
            backoff: Duration::ZERO,
            restart_due: None,
            log_path,
            crashes: VecDeque::new(),
            last_beat: None,
            hangs: 0,
            killed_as_hung: false,
        };
        s.spawn(ready)?;
        Ok(s)
    }

    fn spawn(&mut self, ready: &Sender<ReadyReport>) -> Result<()> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.log_path)
            .with_context(|| format!("open {}", self.log_path.display()))?;
        let mut command = Command::new(&self.spec.program);
        command
            .args(self.spec.command_args())
            .envs(self.spec.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            // Its own process group: a Ctrl-C at the terminal reaches the supervisor
            // only, which then stops the robot before it stops the processes.
            .process_group(0);
        // SAFETY: getpid before the fork; the closure runs in the forked child before
        // exec and makes only async-signal-safe system calls.
        let supervisor = unsafe { libc::getpid() };
        let realtime = self.spec.realtime;
        let mut child = unsafe {
            command.pre_exec(move || {
                // The policy and the affinity survive exec and pass to every thread the
                // process creates. `Plan::prepare` checked that they are permitted;
                // should one fail all the same, the process runs without it (and
                // logs its policy at start-up).
                if let Some(rt) = &realtime {
                    let _ = rt.apply_to_this_process();
                }
                // If the supervisor dies (even by SIGKILL), the child gets SIGTERM:
                // no orphaned pipeline keeps driving the robot.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                // The supervisor may have died between the fork and the prctl: then
                // the death signal will never come, so do not start at all.
                if libc::getppid() != supervisor {
                    libc::_exit(1);
                }
                Ok(())
            })
        }
        .spawn()
        .with_context(|| format!("start {} ({})", self.spec.name, self.spec.program.display()))?;
        let stdout = child.stdout.take().context("child stdout")?;
        let (name, generation, tx) = (self.spec.name, self.restarts, ready.clone());
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if line.trim() == vs_deployment::READY_LINE {
                    let _ = tx.send((name, generation));
                }
            }
        });
        self.child = Some(child);
        self.started_at = Instant::now();
        self.last_beat = None;
        self.killed_as_hung = false;
        Ok(())
    }

    /// A heartbeat from `pid` arrived: it counts if `pid` is the current generation.
    pub fn on_heartbeat(&mut self, pid: u32, at: Instant) {
        if self.pid() == Some(pid) {
            self.last_beat = Some(at);
        }
    }

    /// How long the running process has been silent past its limit: the hang
    /// timeout after its first beat, the first-beat timeout before it. `None` while it
    /// is within its limit (or not running).
    pub fn silent_for(&self, now: Instant) -> Option<Duration> {
        self.child.as_ref()?;
        if self.killed_as_hung {
            return None; // killed already; reaped soon
        }
        let (since, limit) = match self.last_beat {
            Some(b) => (b, self.policy.hang_timeout),
            None => (self.started_at, self.policy.first_beat_timeout),
        };
        let silent = now.saturating_duration_since(since);
        (silent > limit).then_some(silent)
    }

    /// Kills a hung process (SIGKILL works on a stopped one too); the next
    /// [`Self::reap`] sees it exit, and it is restarted as after a crash.
    pub fn kill_hung(&mut self) {
        self.hangs += 1;
        self.killed_as_hung = true;
        if let Some(c) = &self.child {
            signal(c, libc::SIGKILL);
        }
    }

    /// The last non-empty line of its log (for the crash-loop message).
    pub fn last_log_line(&self) -> String {
        std::fs::read(&self.log_path)
            .ok()
            .and_then(|bytes| {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                text.lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .map(|l| l.trim().to_string())
            })
            .unwrap_or_else(|| "(its log is empty)".to_string())
    }

    /// The process id, if running.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Whether a process is running (or exited and not yet reaped).
    pub fn is_running(&self) -> bool {
        self.child.is_some()
    }

    /// Reaps the child if it has exited; returns its exit description. If the status
    /// cannot be read, the child is killed and waited for, so that it can never be
    /// replaced while it still runs.
    pub fn reap(&mut self) -> Option<String> {
        let child = self.child.as_mut()?;
        match child.try_wait() {
            Ok(Some(status)) => {
                self.child = None;
                Some(status.to_string())
            }
            Ok(None) => None,
            Err(e) => {
                let _ = child.kill();
                let waited = child.wait();
                self.child = None;
                Some(format!("status unreadable ({e}); killed ({waited:?})"))
            }
        }
    }

    /// After an exit: a crash loop (`crash_loop_count` crashes within
    /// `crash_loop_window`), the restarts used up, or a restart scheduled after the
    /// current backoff (doubled for next time).
    pub fn on_crash(&mut self) -> CrashVerdict {
        let now = Instant::now();
        self.crashes.push_back(now);
        while self
            .crashes
            .front()
            .is_some_and(|t| now.duration_since(*t) > self.policy.crash_loop_window)
        {
            self.crashes.pop_front();
        }
        if self.crashes.len() as u32 >= self.policy.crash_loop_count {
            return CrashVerdict::CrashLoop {
                count: self.crashes.len() as u32,
                window: self.policy.crash_loop_window,
            };
        }
        match self.schedule_restart() {
            Some(delay) => CrashVerdict::Restart(delay),
            None => CrashVerdict::RestartsUsedUp,
        }
    }

    /// Schedules a restart after the current backoff, doubling it for next time;
    /// returns the delay, or `None` when the policy's restarts are used up.
    fn schedule_restart(&mut self) -> Option<Duration> {
        if self.restarts >= self.policy.max_restarts {
            return None;
        }
        if self.started_at.elapsed() >= self.policy.reset_after || self.backoff.is_zero() {
            self.backoff = self.policy.initial;
        } else {
            self.backoff = (self.backoff * 2).min(self.policy.max);
        }
        self.restart_due = Some(Instant::now() + self.backoff);
        Some(self.backoff)
    }

    /// Restarts the process if its restart is due; returns whether it did.
    pub fn restart_if_due(&mut self, ready: &Sender<ReadyReport>) -> Result<bool> {
        match self.restart_due {
            Some(due) if Instant::now() >= due => {
                self.restart_due = None;
                self.restarts += 1;
                self.spawn(ready)?;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    /// Cancels a pending restart.
    pub fn cancel_restart(&mut self) {
        self.restart_due = None;
    }

    /// Asks the process to stop (SIGTERM), and cancels a pending restart.
    pub fn terminate(&mut self) {
        self.restart_due = None;
        if let Some(c) = &self.child {
            signal(c, libc::SIGTERM);
        }
    }

    /// Waits up to `timeout` for the process to exit after [`Self::terminate`], then
    /// kills it. Returns whether it exited by itself.
    pub fn wait_or_kill(&mut self, timeout: Duration) -> bool {
        self.restart_due = None;
        let Some(child) = self.child.as_mut() else {
            return true;
        };
        let until = Instant::now() + timeout;
        while Instant::now() < until {
            if let Ok(Some(_)) = child.try_wait() {
                self.child = None;
                return true;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill();
        let _ = child.wait();
        self.child = None;
        false
    }
}

impl Drop for Supervised {
    /// Never leave a child behind, whatever path the supervisor leaves by: SIGTERM
    /// first (the drive then commands its motors to zero), SIGKILL if it lingers.
    fn drop(&mut self) {
        if self.child.is_some() {
            self.terminate();
            self.wait_or_kill(Duration::from_secs(2));
        }
    }
}
