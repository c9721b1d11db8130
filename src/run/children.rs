//! The supervised child processes: spawning, readiness, crash detection, restart with
//! backoff, and an orderly stop.

use anyhow::{Context, Result};
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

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
    /// Its arguments.
    pub args: Vec<String>,
}

/// One supervised process.
#[derive(Debug)]
pub struct Supervised {
    /// How it is started.
    pub spec: ChildSpec,
    child: Option<Child>,
    started_at: Instant,
    /// Restarts after crashes so far.
    pub restarts: u32,
    backoff: Duration,
    restart_due: Option<Instant>,
    /// Its log file (its stderr).
    pub log_path: PathBuf,
}

/// Restart policy.
#[derive(Debug, Clone, Copy)]
pub struct Backoff {
    /// First delay.
    pub initial: Duration,
    /// Longest delay.
    pub max: Duration,
    /// Uptime after which the delay is reset.
    pub reset_after: Duration,
}

/// Sends SIGTERM (or SIGKILL) to a child.
fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) with a pid we own; at worst it fails with ESRCH.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

impl Supervised {
    /// Starts the process. Its stdout is watched for the `READY` line, its stderr
    /// appended to `logs/NAME.log`.
    pub fn start(spec: ChildSpec, log_dir: &Path, ready: &Sender<ReadyReport>) -> Result<Self> {
        let log_path = log_dir.join(format!("{}.log", spec.name));
        let mut s = Self {
            spec,
            child: None,
            started_at: Instant::now(),
            restarts: 0,
            backoff: Duration::ZERO,
            restart_due: None,
            log_path,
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
            .args(&self.spec.args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            // Its own process group: a Ctrl-C at the terminal reaches the supervisor
            // only, which then stops the robot before it stops the processes.
            .process_group(0);
        // SAFETY: the closure runs in the forked child before exec and only makes an
        // async-signal-safe system call.
        let mut child = unsafe {
            command.pre_exec(|| {
                // If the supervisor dies (even by SIGKILL), the child gets SIGTERM:
                // no orphaned pipeline keeps driving the robot.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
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
        Ok(())
    }

    /// The process id, if running.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Reaps the child if it has exited; returns its exit description.
    pub fn reap(&mut self) -> Option<String> {
        let child = self.child.as_mut()?;
        match child.try_wait() {
            Ok(Some(status)) => {
                self.child = None;
                Some(status.to_string())
            }
            Ok(None) => None,
            Err(e) => Some(format!("wait failed: {e}")),
        }
    }

    /// Schedules a restart after the current backoff, doubling it for next time.
    pub fn schedule_restart(&mut self, policy: &Backoff) -> Duration {
        if self.started_at.elapsed() >= policy.reset_after || self.backoff.is_zero() {
            self.backoff = policy.initial;
        } else {
            self.backoff = (self.backoff * 2).min(policy.max);
        }
        self.restart_due = Some(Instant::now() + self.backoff);
        self.backoff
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

    /// Asks the process to stop (SIGTERM).
    pub fn terminate(&self) {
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
    /// Never leave a child behind, whatever path the supervisor leaves by.
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
