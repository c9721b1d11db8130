//! The paths that move the robot, end to end (issue 16): the real binaries under
//! `vservo run` or alone, real shared memory, and, where a motor board is involved,
//! the serial backend on a real pseudo-terminal with the simulated board
//! (`vs_drive::serial::board_sim`) on its other end.
//!
//! Every wait is bounded by a watchdog; no figure of time is asserted beyond the
//! limits the code itself enforces (the drive's 100 ms deadline, control's 0.2 s
//! staleness limit), each with its margin stated.

mod support;

use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use support::*;
use vs_drive::serial::board_sim::{Pty, SimBoard};
use vs_drive::serial::frame::StatusFlags;
use vs_drive::serial::kinematics::DiffDrive;
use vs_ipc_types::services::{
    config_with_prefix, open_command_events, open_drive_state, open_velocity_commands,
    remove_dead_nodes,
};
use vs_ipc_types::{monotonic_ns, DriveFault, DriveState, MessageHeader, VelocityCommand};

/// `configs/hil-serial.toml`'s base.
const BASE: DiffDrive = DiffDrive {
    wheel_radius_m: 0.05,
    track_width_m: 0.30,
    ticks_per_revolution: 4096.0,
};

fn bin(name: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_vservo")).with_file_name(name)
}

/// `configs/hil-serial.toml` with the board on `port`, written into `dir`.
fn hil_config(dir: &Path, port: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("configs/hil-serial.toml")).unwrap();
    assert!(text.contains("\"/dev/ttyACM0\""));
    let text = text.replace(
        "\"/dev/ttyACM0\"",
        &format!("{:?}", port.display().to_string()),
    );
    let path = dir.join("hil.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// Removes what a SIGKILLed supervisor left of `prefix`, and checks nothing remains.
fn clean_prefix(prefix: &str) {
    let config = config_with_prefix(prefix).unwrap();
    remove_dead_nodes(&config);
    // SAFETY: every process of this test's prefix has exited.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };
    let left = leftovers(prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}

fn wait_until(what: &str, timeout: Duration, mut pred: impl FnMut() -> bool) {
    let until = Instant::now() + timeout;
    while !pred() {
        assert!(Instant::now() < until, "watchdog: {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn spawn_run(config: &Path, prefix: &str, out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_vservo"))
        .arg("run")
        .arg("--config")
        .arg(config)
        .args(["--prefix", prefix, "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Defect 1: with the serial backend, a SIGKILL of the supervisor left the board at a
/// non-zero setpoint in 4 of 5 runs (the drive exited on the death signal without a
/// last zero command). Now the drive's every way out ends in a zero command: 20 of 20
/// runs, each killed while the board is receiving non-zero setpoints.
#[test]
fn a_sigkill_of_the_supervisor_leaves_the_board_commanded_to_zero_in_20_of_20_runs() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let runs = 20;
    let mut zero = 0;
    for run in 0..runs {
        let dir = tempfile::tempdir().unwrap();
        let pty = Pty::open().unwrap();
        let board = SimBoard::start(pty.master, BASE);
        let prefix = format!("vs_kill_{}_{run}_", std::process::id());
        let config = hil_config(dir.path(), &pty.slave_path, |t| t);
        let mut sup = spawn_run(&config, &prefix, &dir.path().join("out"));
        // Moving: the board receives wheel speeds well away from zero.
        wait_until(
            "the board receives non-zero setpoints",
            Duration::from_secs(60),
            || {
                board
                    .last_setpoint()
                    .is_some_and(|(l, r)| l.abs().max(r.abs()) > 500)
            },
        );
        let moving = board.last_setpoint();
        kill(sup.id(), "-KILL");
        let _ = sup.wait();
        wait_until(
            "every child exits after the supervisor's death",
            Duration::from_secs(10),
            || {
                ["vs-drive", "vs-camera", "vs-vision", "vs-control"]
                    .iter()
                    .all(|p| pids_of(p, &prefix).is_empty())
            },
        );
        std::thread::sleep(Duration::from_millis(20)); // the board reads asynchronously
        let last = board.last_setpoint();
        eprintln!("run {run}: moving at {moving:?}, last setpoint {last:?}");
        zero += usize::from(last == Some((0, 0)));
        clean_prefix(&prefix);
    }
    assert_eq!(
        zero, runs,
        "{zero} of {runs} runs ended with the board at zero"
    );
}

/// What a supervisor that failed mid-run must have done: the summary says what
/// failed; control stopped before the drive (their last log lines); the board's last
/// setpoint is zero; nothing is left in shared memory.
fn check_failed_run(json: &Path, out: &Path, board: &SimBoard, prefix: &str, cause: &str) {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    eprintln!(
        "outcome {}, error {}, wall time {} s",
        s["outcome"], s["error"], s["wall_time_s"]
    );
    assert_eq!(s["outcome"], "failed");
    assert!(s["error"].as_str().unwrap().contains(cause), "{s}");
    assert!(
        s["valid_measurements"].as_u64().unwrap() > 0,
        "it failed mid-run: {s}"
    );
    std::thread::sleep(Duration::from_millis(20));
    assert!(board.received().len() > 100, "the drive ran");
    assert_eq!(board.last_setpoint(), Some((0, 0)));
    let last_time = |name: &str| -> String {
        let log = std::fs::read_to_string(out.join(format!("logs/{name}.log"))).unwrap();
        let line = log
            .lines()
            .rev()
            .find(|l| l.contains("\"timestamp\""))
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        v["timestamp"].as_str().unwrap().to_string()
    };
    let (control, drive) = (last_time("control"), last_time("drive"));
    assert!(
        control < drive,
        "control ended at {control}, the drive at {drive}"
    );
    let left = leftovers(prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}

fn wait_exit(child: &mut Child, timeout: Duration) -> std::process::ExitStatus {
    let until = Instant::now() + timeout;
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(
            Instant::now() < until,
            "watchdog: the supervisor did not exit"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Defect 1, the supervisor's own errors: a crashed process whose restart fails (its
/// binary is gone). The supervisor used to return at once and SIGKILL the drive first.
/// Now it stops control first (its last, held command), waits for the drive to report
/// zero velocity, then the rest.
#[test]
fn a_failed_restart_stops_control_first_then_the_drive_and_leaves_the_board_at_zero() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let bins = dir.path().join("bin");
    std::fs::create_dir(&bins).unwrap();
    for name in ["vs-drive", "vs-camera", "vs-vision", "vs-control"] {
        std::os::unix::fs::symlink(bin(name), bins.join(name)).unwrap();
    }
    let pty = Pty::open().unwrap();
    let board = SimBoard::start(pty.master, BASE);
    let prefix = format!("vs_err_{}_", std::process::id());
    let config = hil_config(dir.path(), &pty.slave_path, |t| t);
    let (json, out) = (dir.path().join("summary.json"), dir.path().join("out"));
    let mut sup = Command::new(env!("CARGO_BIN_EXE_vservo"))
        .arg("run")
        .arg("--config")
        .arg(&config)
        .args(["--prefix", &prefix, "--log-json", "--bin-dir"])
        .arg(&bins)
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .arg(&json)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_until(
        "the board receives non-zero setpoints",
        Duration::from_secs(60),
        || {
            board
                .last_setpoint()
                .is_some_and(|(l, r)| l.abs().max(r.abs()) > 500)
        },
    );
    std::fs::remove_file(bins.join("vs-camera")).unwrap();
    for pid in pids_of("vs-camera", &prefix) {
        kill(pid, "-KILL");
    }
    assert!(!wait_exit(&mut sup, Duration::from_secs(30)).success());
    check_failed_run(&json, &out, &board, &prefix, "start camera");
}

/// The same for a recording onto a full disk: a 3 MB tmpfs, mounted in a mount
/// namespace of the supervisor's own (the test's machine sees no mount), fills a few
/// seconds in. Also checks that the recorder reports the error instead of panicking
/// (`mcap` 0.24's writer panics in `Drop` after a failed write). Skipped, with the
/// reason printed, where the namespace or the mount cannot be made (not root).
#[test]
fn a_recording_onto_a_full_disk_stops_control_first_then_the_drive() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let probe = Command::new("unshare")
        .args(["-m", "sh", "-c", "mount -t tmpfs -o size=1m tmpfs /mnt"])
        .output();
    match probe {
        Ok(o) if o.status.success() => {}
        other => {
            eprintln!(
                "SKIPPED: cannot mount a tmpfs in a private mount namespace here ({other:?})"
            );
            return;
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let disk = dir.path().join("disk");
    std::fs::create_dir(&disk).unwrap();
    let pty = Pty::open().unwrap();
    let board = SimBoard::start(pty.master, BASE);
    let prefix = format!("vs_full_{}_", std::process::id());
    let config = hil_config(dir.path(), &pty.slave_path, |t| t);
    let (json, out) = (dir.path().join("summary.json"), dir.path().join("out"));
    let mut sup = Command::new("unshare")
        .args(["-m", "sh", "-c"])
        .arg(r#"mount -t tmpfs -o size=3m tmpfs "$6" && exec "$0" run --config "$1" --prefix "$2" --out "$3" --json "$4" --record "$5" --log-json"#)
        .arg(env!("CARGO_BIN_EXE_vservo"))
        .arg(&config)
        .arg(&prefix)
        .arg(&out)
        .arg(&json)
        .arg(disk.join("run.mcap"))
        .arg(&disk)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert!(!wait_exit(&mut sup, Duration::from_secs(90)).success());
    check_failed_run(&json, &out, &board, &prefix, "MCAP");
}

/// A `vs-drive` on the pty board, driven by the test's own command publisher.
struct LoneDrive {
    child: Child,
    _node: Node<ipc::Service>,
    commands: iceoryx2::port::publisher::Publisher<ipc::Service, VelocityCommand, ()>,
    events: iceoryx2::port::notifier::Notifier<ipc::Service>,
    states: iceoryx2::port::subscriber::Subscriber<ipc::Service, DriveState, ()>,
    sequence: u64,
}

impl LoneDrive {
    fn start(config: &Path, prefix: &str) -> Self {
        let child = Command::new(bin("vs-drive"))
            .arg("--config")
            .arg(config)
            .args(["--prefix", prefix])
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let node = NodeBuilder::new()
            .config(&config_with_prefix(prefix).unwrap())
            .create::<ipc::Service>()
            .unwrap();
        let commands = open_velocity_commands(&node)
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap();
        let events = open_command_events(&node)
            .unwrap()
            .notifier_builder()
            .create()
            .unwrap();
        let states = open_drive_state(&node)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        Self {
            child,
            _node: node,
            commands,
            events,
            states,
            sequence: 0,
        }
    }

    /// Sends a fresh command every 5 ms for `duration`; returns the last state.
    fn command_for(&mut self, v_m_s: f64, duration: Duration) -> Option<DriveState> {
        let until = Instant::now() + duration;
        let mut last = None;
        while Instant::now() < until {
            let mut c = VelocityCommand {
                header: MessageHeader::new(self.sequence),
                v_m_s,
                omega_rad_s: 0.0,
                step: 3,
                holding: false.into(),
                session_token: 0,
            };
            c.header.stamps.control_out_ns = monotonic_ns();
            self.sequence += 1;
            self.commands.send_copy(c).unwrap();
            self.events.notify().unwrap();
            std::thread::sleep(Duration::from_millis(5));
            while let Some(s) = self.states.receive().unwrap() {
                last = Some(*s);
            }
        }
        last
    }
}

impl Drop for LoneDrive {
    fn drop(&mut self) {
        kill(self.child.id(), "-TERM");
        let _ = self.child.wait();
    }
}

/// Defect 2, through the real drive process and `vservo rearm`: after the emergency
/// stop is released, fresh commands keep arriving and none reaches the board until
/// the operator re-arms; the drive state says `AwaitingRearm` meanwhile.
#[test]
fn after_an_emergency_stop_is_released_the_drive_waits_for_vservo_rearm() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let pty = Pty::open().unwrap();
    let board = SimBoard::start(pty.master, BASE);
    let prefix = format!("vs_estop_{}_", std::process::id());
    let config = hil_config(dir.path(), &pty.slave_path, |t| t);
    let mut drive = LoneDrive::start(&config, &prefix);
    let nonzero_since = |from: usize| {
        board.received()[from..]
            .iter()
            .filter(|r| (r.left_mrad_s, r.right_mrad_s) != (0, 0))
            .count()
    };
    let mut moving = 0;
    let until = Instant::now() + Duration::from_secs(20);
    while moving < 100 {
        assert!(
            Instant::now() < until,
            "watchdog: the drive never moved the board"
        );
        drive.command_for(0.3, Duration::from_millis(100));
        moving = nonzero_since(0);
    }
    board.set_flags(StatusFlags::EMERGENCY_STOP);
    let s = drive.command_for(0.3, Duration::from_millis(300)).unwrap();
    assert_eq!(s.fault, DriveFault::EmergencyStop);
    let released_at = board.received().len();
    board.set_flags(0);
    let s = drive.command_for(0.3, Duration::from_millis(800)).unwrap();
    assert_eq!(s.fault, DriveFault::AwaitingRearm);
    assert_eq!((s.applied_v_m_s, s.applied_omega_rad_s), (0.0, 0.0));
    assert_eq!(
        nonzero_since(released_at),
        0,
        "wheel commands reached the board after the release, before a re-arm"
    );
    // The operator re-arms; commands move the robot again.
    let rearm = Command::new(env!("CARGO_BIN_EXE_vservo"))
        .args(["rearm", "--prefix", &prefix])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rearmed_at = board.received().len();
    let s = drive.command_for(0.3, Duration::from_millis(800)).unwrap();
    let out = rearm.wait_with_output().unwrap();
    eprintln!("vservo rearm: {}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success());
    assert_eq!(s.fault, DriveFault::None);
    assert!(nonzero_since(rearmed_at) > 50);
    drop(drive);
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(
        board.last_setpoint(),
        Some((0, 0)),
        "SIGTERM: zero on the way out"
    );
}
