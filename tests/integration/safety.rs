//! The paths that move the robot, end to end (issue 16): the real binaries under
//! `vservo run` or alone, real shared memory, and, where a motor board is involved,
//! the serial backend on a real pseudo-terminal with the simulated board
//! (`vs_drive::serial::board_sim`) on its other end.
//!
//! Every wait is bounded by a watchdog; no figure of time is asserted beyond the
//! limits the code itself enforces (the drive's 100 ms deadline, control's 0.2 s
//! staleness limit), each with its margin stated.

use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use vs_drive::serial::board_sim::{Pty, SimBoard};
use vs_drive::serial::frame::StatusFlags;
use vs_drive::serial::kinematics::DiffDrive;
use vs_ipc_types::services::{
    config_with_prefix, open_command_events, open_drive_state, open_velocity_commands,
    remove_dead_nodes,
};
use vs_ipc_types::{
    monotonic_ns, DriveFault, DriveState, MeasurementStatus, MessageHeader, VelocityCommand,
};
use vs_test_support::*;

/// `configs/hil-serial.toml`'s base.
const BASE: DiffDrive = DiffDrive {
    wheel_radius_m: 0.05,
    track_width_m: 0.30,
    ticks_per_revolution: 4096.0,
};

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
    remove_prefix(prefix);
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
    Command::new(bin("vservo"))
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
    let mut sup = Command::new(bin("vservo"))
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
        .arg(bin("vservo"))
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

/// The session token the lone drives are started with, as `vservo run` starts its
/// drive; the test's commands carry it.
const LONE_TOKEN: u64 = 0x5e55_10f0_7e57_0001;

/// A `vs-drive` on the pty board, driven by the test's own command publisher.
struct LoneDrive {
    child: Child,
    _node: Node<ipc::Service>,
    commands: iceoryx2::port::publisher::Publisher<ipc::Service, VelocityCommand, ()>,
    events: iceoryx2::port::notifier::Notifier<ipc::Service>,
    states: iceoryx2::port::subscriber::Subscriber<ipc::Service, DriveState, ()>,
    sequence: u64,
    prefix: String,
    _dir: Option<tempfile::TempDir>,
    /// Last: dropped after the node and its ports.
    _cleanup: PrefixCleanup,
}

/// Removes a prefix's resources once everything before it in its struct is dropped.
struct PrefixCleanup(String);

impl Drop for PrefixCleanup {
    fn drop(&mut self) {
        if std::thread::panicking() {
            // The test failed already: clean up without a second panic.
            let config = config_with_prefix(&self.0).unwrap();
            remove_dead_nodes(&config);
            // SAFETY: every process of this test's prefix has exited.
            let _ =
                unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };
        } else {
            clean_prefix(&self.0);
        }
    }
}

/// Wheel commands the board received from index `from` on that were not zero.
fn nonzero_since(board: &SimBoard, from: usize) -> usize {
    board.received()[from..]
        .iter()
        .filter(|r| (r.left_mrad_s, r.right_mrad_s) != (0, 0))
        .count()
}

impl LoneDrive {
    /// A simulated board on a fresh pty, and a lone drive on it (`hil-serial.toml`)
    /// under a prefix named `name`, already moving the board.
    fn on_moving_board(name: &str) -> (Self, SimBoard) {
        let dir = tempfile::tempdir().unwrap();
        let pty = Pty::open().unwrap();
        let board = SimBoard::start(pty.master, BASE);
        let prefix = format!("vs_{name}_{}_", std::process::id());
        let config = hil_config(dir.path(), &pty.slave_path, |t| t);
        let mut drive = Self::start(&config, &prefix);
        drive._dir = Some(dir);
        let until = Instant::now() + Duration::from_secs(20);
        while nonzero_since(&board, 0) < 100 {
            assert!(
                Instant::now() < until,
                "watchdog: the drive never moved the board"
            );
            drive.command_for(0.3, Duration::from_millis(50));
        }
        (drive, board)
    }

    fn start(config: &Path, prefix: &str) -> Self {
        let child = Command::new(bin("vs-drive"))
            .arg("--config")
            .arg(config)
            .args(["--prefix", prefix])
            .env(
                vs_ipc_types::session::SESSION_TOKEN_ENV,
                vs_ipc_types::session::format_token(LONE_TOKEN),
            )
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let node = vs_test_support::node(prefix);
        let commands = vs_test_support::publisher(open_velocity_commands(&node));
        let events = vs_test_support::notifier(open_command_events(&node));
        let states = vs_test_support::subscriber(open_drive_state(&node));
        Self {
            child,
            _node: node,
            commands,
            events,
            states,
            sequence: 0,
            prefix: prefix.to_string(),
            _dir: None,
            _cleanup: PrefixCleanup(prefix.to_string()),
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
                hold_source: Default::default(),
                session_token: LONE_TOKEN,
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
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = Command::new("kill")
                .args(["-TERM", &self.child.id().to_string()])
                .status();
        }
        let _ = self.child.wait();
    }
}

/// Defect 2, through the real drive process and `vservo rearm`: after the emergency
/// stop is released, fresh commands keep arriving and none reaches the board until
/// the operator re-arms; the drive state says `AwaitingRearm` meanwhile. A re-arm
/// without the run's session token (issue 29) is refused; with `--token-file` it
/// re-arms.
#[test]
fn after_an_emergency_stop_is_released_the_drive_waits_for_vservo_rearm() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut drive, board) = LoneDrive::on_moving_board("estop");
    let prefix = drive.prefix.clone();
    let nonzero_since = |from: usize| nonzero_since(&board, from);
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
    // Someone without the token asks: refused, and the board stays still.
    let refused = Command::new(bin("vservo"))
        .args(["rearm", "--prefix", &prefix, "--timeout-s", "0.5"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let asked_at = board.received().len();
    let s = drive.command_for(0.3, Duration::from_millis(700)).unwrap();
    let out = refused.wait_with_output().unwrap();
    eprintln!(
        "vservo rearm without the token: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !out.status.success(),
        "a re-arm without the token succeeded"
    );
    assert_eq!(s.fault, DriveFault::AwaitingRearm);
    assert_eq!(nonzero_since(asked_at), 0, "re-armed without the token");
    // The operator re-arms with it; commands move the robot again.
    let token_dir = tempfile::tempdir().unwrap();
    let token_file = token_dir.path().join("session.env");
    std::fs::write(
        &token_file,
        format!(
            "VSERVO_SESSION_TOKEN={}\n",
            vs_ipc_types::session::format_token(LONE_TOKEN)
        ),
    )
    .unwrap();
    let rearm = Command::new(bin("vservo"))
        .args(["rearm", "--prefix", &prefix, "--token-file"])
        .arg(&token_file)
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

/// Defect 3, the drive's side: frozen for a second while commands queued up, then
/// released with control silent, the drive used to stamp each queued command on
/// arrival and drive the board for another 100 ms on a command a second old. It now
/// refuses every command issued longer ago than its deadline.
#[test]
fn a_drive_frozen_for_a_second_does_not_replay_the_commands_queued_meanwhile() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut drive, board) = LoneDrive::on_moving_board("frozen_drive");
    let pid = drive.child.id();
    kill(pid, "-STOP");
    // Commands queue up while it is frozen; then control falls silent for a second.
    drive.command_for(0.3, Duration::from_millis(200));
    std::thread::sleep(Duration::from_secs(1));
    let resumed_at = board.received().len();
    kill(pid, "-CONT");
    std::thread::sleep(Duration::from_millis(500));
    let after: Vec<_> = board.received()[resumed_at..].to_vec();
    let moving = after
        .iter()
        .filter(|r| (r.left_mrad_s, r.right_mrad_s) != (0, 0))
        .count();
    let s = drive.command_for(0.0, Duration::from_millis(50)).unwrap();
    eprintln!(
        "after the resume: {} wheel commands, {moving} non-zero; refused as stale: {}",
        after.len(),
        s.stale_commands_refused
    );
    assert!(after.len() > 100, "the drive runs again");
    assert_eq!(
        moving, 0,
        "a command queued during the freeze reached the board"
    );
    assert!(s.stale_commands_refused >= 30, "{s:?}");
}

/// Receives for `duration`, checking every command, drive state and measurement on
/// the way: a command that moves the robot acts on a measurement at most 0.2 s old
/// (plus one 5 ms control period), the drive applies no command issued longer ago
/// than its 100 ms deadline (plus 5 ms for its state to be published), and no frame
/// is rendered from a drive pose older than the camera's `pose_max_age_ms` (100 ms,
/// plus 5 ms between the gate and the capture stamp): a frozen drive is a frozen
/// pose, and frames of it stamped now would pass control's age check. Returns the
/// count of moving commands seen. `newest_state_ns` carries the newest drive
/// state's stamp from one call to the next (no state arrives during a freeze).
fn watch_freshness(probe: &Probe, duration: Duration, newest_state_ns: &mut u64) -> usize {
    let until = Instant::now() + duration;
    let mut moving = 0;
    while Instant::now() < until {
        while let Some(c) = probe.commands.receive().unwrap() {
            if c.holding == false {
                let age = c.header.stamps.control_out_ns - c.header.stamps.capture_ns;
                assert!(
                    age <= 205_000_000,
                    "a moving command on a measurement {age} ns old: {c:?}"
                );
                moving += 1;
            }
        }
        while let Some(s) = probe.states.receive().unwrap() {
            *newest_state_ns = (*newest_state_ns).max(s.published_ns);
            if !stopped(&s) {
                let age = s.published_ns - s.header.stamps.control_out_ns;
                assert!(
                    age <= 105_000_000,
                    "the drive applied a command {age} ns old: {s:?}"
                );
            }
        }
        while let Some(m) = probe.measurements.receive().unwrap() {
            let capture_ns = m.header.stamps.capture_ns;
            if m.status != MeasurementStatus::NoFrame && *newest_state_ns > 0 {
                assert!(
                    capture_ns <= *newest_state_ns + 105_000_000,
                    "a frame captured {} ms after the drive's newest pose ({:?})",
                    (capture_ns - *newest_state_ns) as f64 * 1e-6,
                    m.status
                );
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    moving
}

/// Defect 3 in the running pipeline: control, then the drive, frozen (SIGSTOP) for
/// 0.4 s in step 2, less than the supervisor's 500 ms heartbeat deadline (a longer
/// freeze is a hang: `tests/integration/realtime.rs`). No command that moves the robot acts on a
/// measurement older than 0.2 s, the drive applies none older than its deadline, and
/// the run still converges with no restart (a short SIGSTOP/SIGCONT is not a crash).
#[test]
fn freezing_control_or_the_drive_moves_nothing_on_old_input_and_the_run_converges() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("freeze", true, |t| t);
    let probe = Probe::new(&run.prefix);
    probe.until_state("step 2 under way", Duration::from_secs(60), |s| {
        moving(s) && s.true_pose.y_m > 1.5
    });
    let mut newest_state_ns = 0;
    for name in ["vs-control", "vs-drive"] {
        let freeze = Duration::from_millis(400);
        let pids = pids_of(name, &run.prefix);
        assert_eq!(pids.len(), 1, "{name}: {pids:?}");
        watch_freshness(&probe, Duration::from_millis(200), &mut newest_state_ns);
        kill(pids[0], "-STOP");
        watch_freshness(&probe, freeze, &mut newest_state_ns);
        kill(pids[0], "-CONT");
        let moving = watch_freshness(&probe, Duration::from_millis(600), &mut newest_state_ns);
        eprintln!("{name} frozen for {freeze:?}: {moving} moving commands in the 0.6 s after");
        assert_eq!(pids_of(name, &run.prefix), pids, "{name} was not replaced");
    }
    let code = run.wait(Duration::from_secs(180));
    let s = run.summary();
    eprintln!("summary: {s:#}");
    assert_eq!(code, 0, "{s}");
    assert_eq!(s["outcome"], "converged");
    assert!(
        s["restarts"].as_object().unwrap().values().all(|v| v == 0),
        "{s}"
    );
    assert!(s["position_error_m"].as_f64().unwrap() <= 0.04, "{s}");
    assert!(s["heading_error_deg"].as_f64().unwrap() <= 1.0, "{s}");
    probe.finish(&run.prefix);
}

/// Defect 4: iceoryx2 handles many harmless signals, and every interrupted wait used
/// to be taken for a stop: SIGCONT alone made `vs-control` exit with status 0, which
/// systemd's `Restart=on-failure` does not restart; SIGURG, SIGWINCH and SIGCONT made
/// all four processes exit. Each of SIGCONT, SIGURG, SIGWINCH and SIGHUP, sent to the
/// supervisor and to each process, now stops nothing, and the run converges with no
/// restart.
#[test]
fn sigcont_sigurg_sigwinch_and_sighup_stop_no_process() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("signals", true, |t| t);
    let probe = Probe::new(&run.prefix);
    probe.until_state("the robot moving", Duration::from_secs(60), moving);
    let names = ["vs-camera", "vs-vision", "vs-control", "vs-drive"];
    let before: Vec<Vec<u32>> = names.iter().map(|n| pids_of(n, &run.prefix)).collect();
    for signal in ["-CONT", "-URG", "-WINCH", "-HUP"] {
        kill(run.child.id(), signal);
        for pids in &before {
            assert_eq!(pids.len(), 1, "{before:?}");
            kill(pids[0], signal);
        }
        std::thread::sleep(Duration::from_millis(300));
        let now: Vec<Vec<u32>> = names.iter().map(|n| pids_of(n, &run.prefix)).collect();
        assert_eq!(now, before, "after SIG{}: a process stopped", &signal[1..]);
        assert!(
            run.child.try_wait().unwrap().is_none(),
            "the supervisor stopped on SIG{}",
            &signal[1..]
        );
    }
    let code = run.wait(Duration::from_secs(180));
    let s = run.summary();
    eprintln!("summary: {s:#}");
    assert_eq!(code, 0, "{s}");
    assert_eq!(s["outcome"], "converged");
    assert!(
        s["restarts"].as_object().unwrap().values().all(|v| v == 0),
        "{s}"
    );
    probe.finish(&run.prefix);
}

/// A `vs-control` started by hand on the deployment's prefix holds the single command
/// publisher slot, and the supervised one cannot start. The drive used to obey
/// whoever held the slot. Now the drive, started by the supervisor with the run's
/// session token, refuses every command without it: the robot never moves, the
/// refusals are counted in the summary, and the run fails, naming control.
#[test]
fn a_command_publisher_the_supervisor_did_not_start_moves_nothing() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("vs_pipe_foreign_{}_", std::process::id());
    let dir = tempfile::tempdir().unwrap();
    let config = config(dir.path(), |t| t);
    let mut intruder = Command::new(bin("vs-control"))
        .arg("--config")
        .arg(&config)
        .args(["--prefix", &prefix])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let json = dir.path().join("summary.json");
    let mut sup = Command::new(bin("vservo"))
        .arg("run")
        .arg("--config")
        .arg(&config)
        .args(["--prefix", &prefix, "--json"])
        .arg(&json)
        .arg("--out")
        .arg(dir.path().join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let probe = Probe::new(&prefix);
    let until = Instant::now() + Duration::from_secs(90);
    let mut states = 0;
    let status = loop {
        while let Some(s) = probe.states.receive().unwrap() {
            states += 1;
            assert!(stopped(&s), "the robot moved on a foreign command: {s:?}");
        }
        if let Some(status) = sup.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < until, "watchdog: the run did not end");
        std::thread::sleep(Duration::from_millis(5));
    };
    kill(intruder.id(), "-TERM");
    let _ = intruder.wait();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    eprintln!("{states} drive states, all stopped; summary: {s:#}");
    assert!(!status.success());
    assert!(
        s["outcome"] == "failed" || s["outcome"] == "too-many-restarts",
        "{s}"
    );
    assert!(
        s["error"].as_str().unwrap_or("").contains("control")
            || s["restarts"]["control"].as_u64().unwrap() > 0,
        "{s}"
    );
    assert!(
        s["drive"]["foreign_commands_refused"].as_u64().unwrap() > 20,
        "{s}"
    );
    assert!(states > 20);
    probe.finish(&prefix);
}

/// Defect 1 for SIGINT (SIGTERM is checked at the end of the e-stop test): the drive
/// writes a zero wheel command on its way out.
#[test]
fn sigint_to_the_drive_leaves_the_board_commanded_to_zero() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut drive, board) = LoneDrive::on_moving_board("sigint");
    // Commands keep coming while the signal arrives.
    let pid = drive.child.id();
    kill(pid, "-INT");
    drive.command_for(0.3, Duration::from_millis(100));
    let status = wait_exit(&mut drive.child, Duration::from_secs(5));
    assert!(status.success(), "{status}");
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(board.last_setpoint(), Some((0, 0)));
}

/// Regression: a restarted drive started again from the run's `--initial` pose, so
/// the simulated robot (or the odometry, on hardware) jumped back to the start mid-run.
/// The supervisor now restarts it from the last pose it reported.
#[test]
fn a_restarted_drive_carries_on_from_the_last_reported_pose() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("drive_restart", false, |t| t);
    let probe = Probe::new(&run.prefix);
    probe.until_state("well away from the start", Duration::from_secs(60), |s| {
        s.true_pose.y_m > 2.0
    });
    let old = pids_of("vs-drive", &run.prefix);
    assert_eq!(old.len(), 1);
    kill(old[0], "-KILL");
    // The last state of the killed drive, then the first of the new one (its sequence
    // starts again at 0).
    let (mut last_old, mut first_new) = (None, None);
    let until = Instant::now() + Duration::from_secs(20);
    while first_new.is_none() {
        assert!(
            Instant::now() < until,
            "watchdog: no state from a restarted drive"
        );
        while let Some(s) = probe.states.receive().unwrap() {
            if s.header.sequence < 3 && last_old.is_some() {
                first_new.get_or_insert(*s);
            } else if first_new.is_none() {
                last_old = Some(*s);
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let (a, b) = (last_old.unwrap().true_pose, first_new.unwrap().true_pose);
    let jump_m = (a.x_m - b.x_m).hypot(a.y_m - b.y_m);
    eprintln!("last pose before the kill {a:?}, first after the restart {b:?}: {jump_m:.4} m");
    assert!(
        jump_m < 0.05 && (a.theta_rad - b.theta_rad).abs() < 0.05,
        "{a:?} -> {b:?}"
    );
    assert!(b.y_m > 2.0, "not the initial pose: {b:?}");
    assert_eq!(run.terminate(), 0);
    assert_eq!(run.summary()["restarts"]["drive"], 1);
    probe.finish(&run.prefix);
}
