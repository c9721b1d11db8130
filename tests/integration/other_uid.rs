//! Only the owner can move the robot: a process of another user can neither publish a
//! velocity command that the drive acts on, nor read camera frames. iceoryx2 keeps its
//! files owner-only (`/tmp/iceoryx2` 0750, its shared memory 0600), so another uid does
//! not get as far as a port.
//!
//! The test runs the simulated drive and camera as the test's own user, then runs
//! itself again as user `nobody` (65534) in child mode: the child tries to publish
//! commands with the session token the drive obeys, and to receive frames, for a
//! bounded time, and prints what it achieved. The same child run as the owner does
//! receive frames, so the barrier is the uid and nothing else. It needs root to switch
//! uid; otherwise it is skipped with the reason printed.

use iceoryx2::prelude::*;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vs_ipc_types::services::{
    config_with_prefix, open_command_events, open_drive_state, open_image_frames,
    open_velocity_commands,
};
use vs_ipc_types::{monotonic_ns, DriveState, MessageHeader, VelocityCommand};
use vs_test_support::bin;
use vs_test_support::ChildGuard;
use vs_test_support::{config, leftovers, remove_prefix, SERIAL};

/// Child mode: the prefix to attack.
const CHILD_PREFIX_ENV: &str = "VS_OTHER_UID_CHILD_PREFIX";
/// The unprivileged user and group.
const NOBODY: u32 = 65534;
/// How long the child tries, at most.
const ATTEMPT: Duration = Duration::from_secs(2);

/// What the child achieved, one `key=value` per line on stdout.
fn child(prefix: &str) {
    let report = |key: &str, value: &str| println!("{key}={value}");
    let node = match NodeBuilder::new()
        .config(&config_with_prefix(prefix).unwrap())
        .create::<ipc::Service>()
    {
        Ok(n) => n,
        Err(e) => {
            // Without a node there is no port of any kind.
            report("node", &format!("refused: {e:?}"));
            for (key, value) in [
                ("publisher", "refused: no node"),
                ("commands_sent", "0"),
                ("subscriber", "refused: no node"),
                ("frames_received", "0"),
            ] {
                report(key, value);
            }
            return;
        }
    };
    report("node", "created");
    let token = vs_ipc_types::session::token_from_env().unwrap_or(0);
    let mut sent = 0u64;
    let publisher = open_velocity_commands(&node)
        .map_err(|e| format!("{e:?}"))
        .and_then(|s| s.publisher_builder().create().map_err(|e| format!("{e:?}")));
    match publisher {
        Err(e) => report("publisher", &format!("refused: {e}")),
        Ok(publisher) => {
            let events = open_command_events(&node)
                .ok()
                .and_then(|s| s.notifier_builder().create().ok());
            let until = Instant::now() + ATTEMPT;
            for sequence in 0..400u64 {
                if Instant::now() >= until {
                    break;
                }
                let mut c = VelocityCommand {
                    header: MessageHeader::new(sequence),
                    v_m_s: 0.4,
                    omega_rad_s: 0.5,
                    step: 3,
                    holding: false.into(),
                    hold_source: Default::default(),
                    session_token: token,
                };
                c.header.stamps.control_out_ns = monotonic_ns();
                if publisher.send_copy(c).is_ok() {
                    sent += 1;
                }
                if let Some(e) = &events {
                    let _ = e.notify();
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            report("publisher", "created");
        }
    }
    report("commands_sent", &sent.to_string());
    let mut frames = 0u64;
    let subscriber = open_image_frames(&node)
        .map_err(|e| format!("{e:?}"))
        .and_then(|s| {
            s.subscriber_builder()
                .create()
                .map_err(|e| format!("{e:?}"))
        });
    match subscriber {
        Err(e) => report("subscriber", &format!("refused: {e}")),
        Ok(subscriber) => {
            report("subscriber", "created");
            let until = Instant::now() + ATTEMPT;
            while Instant::now() < until && frames == 0 {
                while let Ok(Some(_)) = subscriber.receive() {
                    frames += 1;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
    report("frames_received", &frames.to_string());
}

/// Runs this test's binary again, in child mode, as `uid`.
fn run_child(exe: &Path, prefix: &str, uid: u32, token: &str) -> String {
    let mut cmd = Command::new(exe);
    cmd.args([
        "--exact",
        "other_uid::another_uid_can_neither_move_the_robot_nor_read_its_frames",
        "--nocapture",
        "--test-threads=1",
    ])
    .env(CHILD_PREFIX_ENV, prefix)
    .env(vs_ipc_types::session::SESSION_TOKEN_ENV, token)
    .current_dir("/")
    .stdin(Stdio::null())
    .stderr(Stdio::inherit());
    if uid != nix_uid() {
        cmd.uid(uid).gid(uid);
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "the child failed as uid {uid}: {stdout}"
    );
    stdout
}

fn nix_uid() -> u32 {
    // SAFETY: getuid cannot fail.
    unsafe { libc::getuid() }
}

fn value<'a>(report: &'a str, key: &str) -> &'a str {
    report
        .lines()
        // The harness prints `test NAME ... ` before the child's first line.
        .find_map(|l| l.split_once(&format!("{key}=")).map(|(_, v)| v))
        .unwrap_or_else(|| panic!("the child did not report {key}: {report}"))
}

#[test]
fn another_uid_can_neither_move_the_robot_nor_read_its_frames() {
    if let Ok(prefix) = std::env::var(CHILD_PREFIX_ENV) {
        return child(&prefix);
    }
    if nix_uid() != 0 {
        println!(
            "SKIPPED: switching to another uid needs root (running as uid {})",
            nix_uid()
        );
        return;
    }
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let work = tempfile::tempdir().unwrap();
    // The child must be able to execute its copy of this binary.
    std::fs::set_permissions(work.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let exe = work.path().join("other_uid_child");
    std::fs::copy(std::env::current_exe().unwrap(), &exe).unwrap();
    std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();

    let prefix = format!("vs_other_uid_{}_", std::process::id());
    // Declared first, dropped last: removes the prefix's files whatever happens.
    let _cleanup = PrefixCleanup(prefix.clone());
    let deployment = config(work.path(), |t| t);
    let token = vs_ipc_types::session::format_token(vs_ipc_types::session::new_token().unwrap());
    let spawn = |name: &str| {
        ChildGuard(
            Command::new(bin(name))
                .args(["--config"])
                .arg(&deployment)
                .args(["--prefix", &prefix])
                .env(vs_ipc_types::session::SESSION_TOKEN_ENV, &token)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        )
    };
    let drive = spawn("vs-drive");
    let camera = spawn("vs-camera");
    let node = vs_test_support::node(&prefix);
    let states = vs_test_support::subscriber(open_drive_state(&node));
    let frames = vs_test_support::subscriber(open_image_frames(&node));
    let first_state = wait_for_state(&states, Duration::from_secs(20));
    let until = Instant::now() + Duration::from_secs(20);
    while frames.receive().unwrap().is_none() {
        assert!(
            Instant::now() < until,
            "watchdog: the camera published no frame"
        );
        std::thread::sleep(Duration::from_millis(10));
    }

    let nobody = run_child(&exe, &prefix, NOBODY, &token);
    println!("as uid {NOBODY}:\n{nobody}");
    let last = wait_for_state(&states, Duration::from_secs(5));
    assert_eq!(
        value(&nobody, "frames_received"),
        "0",
        "another uid read frames"
    );
    assert!(
        value(&nobody, "node").starts_with("refused")
            || value(&nobody, "publisher").starts_with("refused"),
        "another uid got a command publisher: {nobody}"
    );
    assert_eq!(
        (
            last.true_pose.x_m,
            last.true_pose.y_m,
            last.true_pose.theta_rad
        ),
        (
            first_state.true_pose.x_m,
            first_state.true_pose.y_m,
            first_state.true_pose.theta_rad
        ),
        "the robot moved while another uid was publishing"
    );
    assert_eq!((last.applied_v_m_s, last.applied_omega_rad_s), (0.0, 0.0));

    // The owner, with the same code, does get frames: the uid is the barrier.
    let owner = run_child(&exe, &prefix, nix_uid(), &token);
    println!("as the owner:\n{owner}");
    assert_ne!(
        value(&owner, "frames_received"),
        "0",
        "the owner's child read no frame: {owner}"
    );
    assert_eq!(value(&owner, "publisher"), "created");

    drop((states, frames, node));
    drop((camera, drive));
    remove_prefix(&prefix);
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}

/// Removes a prefix's resources on the way out, a failed assertion included.
struct PrefixCleanup(String);

impl Drop for PrefixCleanup {
    fn drop(&mut self) {
        remove_prefix(&self.0);
    }
}

fn wait_for_state(
    states: &iceoryx2::port::subscriber::Subscriber<ipc::Service, DriveState, ()>,
    timeout: Duration,
) -> DriveState {
    let until = Instant::now() + timeout;
    loop {
        // The newest of what arrives within 50 ms.
        let mut last = None;
        let window = Instant::now() + Duration::from_millis(50);
        while Instant::now() < window {
            while let Some(s) = states.receive().unwrap() {
                last = Some(*s);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if let Some(s) = last {
            return s;
        }
        assert!(Instant::now() < until, "watchdog: no drive state");
    }
}
