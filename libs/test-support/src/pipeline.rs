//! The whole pipeline in a test: `vservo run` in the background under its own iceoryx2
//! prefix, the test's own subscriptions, process lookup and `vservo replay`.
//!
//! The pipeline tests run one at a time ([`SERIAL`]): each pipeline uses about one
//! core, and the machine may have two.

use crate::binaries::{bin, repo};
use crate::ports::{iceoryx_config, leftovers, node, subscriber};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use vs_ipc_types::services::{open_drive_state, open_epipole_measurements, open_velocity_commands};
use vs_ipc_types::{monotonic_ns, DriveState, MeasurementStatus};

/// Held by every test that runs a pipeline or otherwise needs the machine's cores.
pub static SERIAL: Mutex<()> = Mutex::new(());

/// `configs/sim.toml` with `edit` applied to its text, written into `dir`.
pub fn config(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    config_from(dir, "configs/sim.toml", edit)
}

/// The repository's deployment file `base` with `edit` applied, written into `dir`.
/// A file it `extends` is named by its absolute path, since the copy is elsewhere.
pub fn config_from(dir: &Path, base: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let base_path = repo().join(base);
    let base_dir = base_path.parent().expect("a file has a folder");
    let text = std::fs::read_to_string(&base_path)
        .unwrap()
        .lines()
        .map(|l| match l.strip_prefix("extends = \"") {
            Some(rest) if !rest.starts_with('/') => {
                format!(
                    "extends = {:?}",
                    base_dir
                        .join(rest.trim_end_matches('"'))
                        .display()
                        .to_string()
                )
            }
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    let path = dir.join("deployment.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// Pids of running processes whose command line holds `program` and `prefix`.
pub fn pids_of(program: &str, prefix: &str) -> Vec<u32> {
    let mut out = vec![];
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let is_zombie = std::fs::read_to_string(e.path().join("stat"))
            .is_ok_and(|s| s.split(' ').nth(2) == Some("Z"));
        if !is_zombie
            && args.first().is_some_and(|a| a.ends_with(program))
            && args.iter().any(|a| a == prefix)
        {
            out.push(pid);
        }
    }
    out
}

/// Sends `signal` (`-TERM`, `-KILL`, ...) to `pid`.
pub fn kill(pid: u32, signal: &str) {
    assert!(Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap()
        .success());
}

/// A `vservo run` in the background.
pub struct Run {
    /// The supervisor.
    pub child: Child,
    /// Its iceoryx2 prefix.
    pub prefix: String,
    /// Where it writes its summary.
    pub json: PathBuf,
    /// The run's folder: its deployment file and `out/`.
    pub dir: tempfile::TempDir,
}

impl Run {
    /// `configs/sim.toml` with `edit` applied, run as test `name`.
    pub fn start(name: &str, until_converged: bool, edit: impl Fn(String) -> String) -> Self {
        Self::start_with(name, until_converged, edit, |_| vec![])
    }

    /// As `start`, with extra arguments computed from the run's temporary folder.
    pub fn start_with(
        name: &str,
        until_converged: bool,
        edit: impl Fn(String) -> String,
        extra: impl Fn(&Path) -> Vec<String>,
    ) -> Self {
        Self::start_from("configs/sim.toml", name, until_converged, edit, extra)
    }

    /// As `start_with`, from the deployment file `base` of the repository.
    pub fn start_from(
        base: &str,
        name: &str,
        until_converged: bool,
        edit: impl Fn(String) -> String,
        extra: impl Fn(&Path) -> Vec<String>,
    ) -> Self {
        Self::start_in(None, base, name, until_converged, edit, extra)
    }

    /// As `start_from`, inside the network namespace `ns` if one is given (a
    /// pipeline with ROS 2 backends: DDS must not multicast off the machine).
    pub fn start_in(
        ns: Option<&crate::netns::NetNamespace>,
        base: &str,
        name: &str,
        until_converged: bool,
        edit: impl Fn(String) -> String,
        extra: impl Fn(&Path) -> Vec<String>,
    ) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let prefix = format!("vs_pipe_{name}_{}_", std::process::id());
        let cfg = config_from(dir.path(), base, edit);
        let json = dir.path().join("summary.json");
        let mut cmd = match ns {
            Some(ns) => ns.command(bin("vservo")),
            None => Command::new(bin("vservo")),
        };
        cmd.args(["run", "--config"])
            .arg(&cfg)
            .args(["--prefix", &prefix, "--json"])
            .arg(&json)
            .arg("--out")
            .arg(dir.path().join("out"));
        if until_converged {
            cmd.arg("--until-converged");
        }
        cmd.args(extra(dir.path()));
        let child = cmd.stdout(Stdio::null()).spawn().unwrap();
        Self {
            child,
            prefix,
            json,
            dir,
        }
    }

    /// Waits for the supervisor to exit; its exit code.
    pub fn wait(&mut self, timeout: Duration) -> i32 {
        let until = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status.code().unwrap_or(-1);
            }
            assert!(
                Instant::now() < until,
                "watchdog: vservo run did not finish"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The run's JSON summary.
    pub fn summary(&self) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&self.json).unwrap()).unwrap()
    }

    /// Stops the supervisor with SIGTERM; its exit code.
    pub fn terminate(&mut self) -> i32 {
        kill(self.child.id(), "-TERM");
        self.wait(Duration::from_secs(15))
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = Command::new("kill")
                .args(["-TERM", &self.child.id().to_string()])
                .status();
            let until = Instant::now() + Duration::from_secs(10);
            while self.child.try_wait().ok().flatten().is_none() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The test's own view of the running pipeline.
pub struct Probe {
    /// Keeps the subscriptions' node alive.
    _node: Node<ipc::Service>,
    /// `vs/drive/state`.
    pub states: iceoryx2::port::subscriber::Subscriber<ipc::Service, DriveState, ()>,
    /// `vs/vision/epipoles`.
    pub measurements:
        iceoryx2::port::subscriber::Subscriber<ipc::Service, vs_ipc_types::EpipoleMeasurement, ()>,
    /// `vs/control/velocity`.
    pub commands:
        iceoryx2::port::subscriber::Subscriber<ipc::Service, vs_ipc_types::VelocityCommand, ()>,
}

impl Probe {
    /// Subscribes to the pipeline under `prefix`.
    pub fn new(prefix: &str) -> Self {
        let node = node(prefix);
        let states = subscriber(open_drive_state(&node));
        let measurements = subscriber(open_epipole_measurements(&node));
        let commands = subscriber(open_velocity_commands(&node));
        Self {
            _node: node,
            states,
            measurements,
            commands,
        }
    }

    /// Polls every millisecond until `pred` holds for a drive state; the receive time.
    pub fn until_state(
        &self,
        what: &str,
        timeout: Duration,
        pred: impl Fn(&DriveState) -> bool,
    ) -> u64 {
        let until = Instant::now() + timeout;
        loop {
            while let Some(s) = self.states.receive().unwrap() {
                if pred(&s) {
                    return monotonic_ns();
                }
            }
            assert!(Instant::now() < until, "watchdog: {what}");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Drains the measurements; whether one had `status`.
    pub fn saw_measurement(&self, status: MeasurementStatus) -> bool {
        let mut seen = false;
        while let Some(m) = self.measurements.receive().unwrap() {
            seen |= m.status == status;
        }
        seen
    }

    /// Drains the commands; whether one was a zero hold.
    pub fn saw_hold(&self) -> bool {
        let mut seen = false;
        while let Some(c) = self.commands.receive().unwrap() {
            seen |= c.holding.is_true() && c.v_m_s == 0.0 && c.omega_rad_s == 0.0;
        }
        seen
    }

    /// Drops the ports and the node, removes the prefix's management segment (the
    /// supervisor is gone, so this test is its last user), and checks nothing is left.
    pub fn finish(self, prefix: &str) {
        let config = iceoryx_config(prefix);
        drop(self);
        // SAFETY: every process and node of this test's prefix is gone.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };
        let left = leftovers(prefix);
        assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
    }
}

/// Whether the base moves (over 5 cm/s).
pub fn moving(s: &DriveState) -> bool {
    s.applied_v_m_s.abs() > 0.05
}

/// Whether the base applies exactly zero.
pub fn stopped(s: &DriveState) -> bool {
    s.applied_v_m_s == 0.0 && s.applied_omega_rad_s == 0.0
}

/// `vservo replay MCAP --config CONFIG`: its JSON, after checking that its exit code
/// agrees with its verdict.
pub fn replay(mcap: &Path, config: &Path) -> serde_json::Value {
    let json = mcap.with_extension("replay.json");
    let out = Command::new(bin("vservo"))
        .arg("replay")
        .arg(mcap)
        .arg("--config")
        .arg(config)
        .arg("--json")
        .arg(&json)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let text = std::fs::read_to_string(&json).unwrap_or_else(|e| {
        panic!(
            "no replay JSON ({e}): {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    eprintln!("replay: {v:#}");
    let agrees = v["control_exact"] == true && v["frames_agree"] == true;
    assert_eq!(
        out.status.code(),
        Some(i32::from(!agrees)),
        "exit code against the verdict"
    );
    v
}
