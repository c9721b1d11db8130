//! The real `vs-drive` binary over real iceoryx2 shared memory, under its own prefix:
//! commands move the robot, silence or a NaN stops it, SIGTERM ends it cleanly.
//! Waits are bounded by watchdogs; the deadline's timing is unit-tested in the library
//! with deterministic time.

use iceoryx2::prelude::*;
use std::process::Command;
use std::time::{Duration, Instant};
use vs_ipc_types::services::{open_command_events, open_drive_state, open_velocity_commands};
use vs_ipc_types::{monotonic_ns, DriveFault, DriveState, MessageHeader, VelocityCommand};
use vs_test_support::{bin, ChildGuard};

fn config(prefix: &str) -> Config {
    vs_ipc_types::services::config_with_prefix(prefix).unwrap()
}

fn leftovers(prefix: &str) -> Vec<String> {
    vs_ipc_types::event_loop::resources_with_prefix(prefix)
}

/// Receives states until `pred` holds or the watchdog fires.
fn wait_for(
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Service, DriveState, ()>,
    send: &mut dyn FnMut(),
    pred: impl Fn(&DriveState) -> bool,
    what: &str,
) -> DriveState {
    let watchdog = Instant::now() + Duration::from_secs(10);
    loop {
        send();
        while let Some(s) = sub.receive().unwrap() {
            if pred(&s) {
                return *s;
            }
        }
        assert!(Instant::now() < watchdog, "watchdog: {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn the_drive_process_moves_stops_and_shuts_down() {
    let prefix = format!("vs_drive_test_{}_", std::process::id());
    let child = Command::new(bin("vs-drive"))
        .args(["--prefix", &prefix, "--initial", "0,0,0"])
        .spawn()
        .unwrap();
    let mut child = ChildGuard(child);
    let cfg = config(&prefix);
    let n = NodeBuilder::new()
        .config(&cfg)
        .create::<ipc::Service>()
        .unwrap();
    let publisher = vs_test_support::publisher(open_velocity_commands(&n));
    let states = vs_test_support::subscriber(open_drive_state(&n));
    let notifier = vs_test_support::notifier(open_command_events(&n));
    let mut seq = 0;
    let mut send = |v: f64| {
        let mut cmd = VelocityCommand {
            header: MessageHeader::new(seq),
            v_m_s: v,
            omega_rad_s: 0.0,
            step: 3,
            holding: false.into(),
            hold_source: Default::default(),
            session_token: 0,
        };
        // The drive judges a command by its issue stamp.
        cmd.header.stamps.control_out_ns = monotonic_ns();
        seq += 1;
        publisher
            .loan_uninit()
            .unwrap()
            .write_payload(cmd)
            .send()
            .unwrap();
        notifier.notify().unwrap();
    };
    // Commands move the robot forward.
    let moving = wait_for(
        &states,
        &mut || send(0.5),
        |s| s.applied_v_m_s > 0.4 && s.true_pose.x_m > 0.05,
        "robot moving",
    );
    assert_eq!(moving.fault, DriveFault::None);
    // Silence: the deadline stops it.
    let stopped = wait_for(
        &states,
        &mut || {},
        |s| s.applied_v_m_s == 0.0,
        "robot stopped after the deadline",
    );
    assert_eq!(stopped.fault, DriveFault::CommandTimeout);
    // A NaN command stops it at once, with its own fault.
    wait_for(
        &states,
        &mut || send(0.5),
        |s| s.applied_v_m_s > 0.0,
        "moving again",
    );
    let nan = wait_for(
        &states,
        &mut || send(f64::NAN),
        |s| s.fault == DriveFault::NonFiniteCommand,
        "NaN rejected",
    );
    assert_eq!(nan.applied_v_m_s, 0.0);
    // SIGTERM: a clean exit.
    let pid = child.0.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let watchdog = Instant::now() + Duration::from_secs(5);
    loop {
        if let Some(status) = child.0.try_wait().unwrap() {
            assert!(status.success(), "drive exited with {status}");
            break;
        }
        assert!(
            Instant::now() < watchdog,
            "watchdog: drive did not exit on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    drop((publisher, notifier, states, n));
    // iceoryx2 keeps a small per-prefix global segment on purpose; this prefix is ours
    // alone and every node of it is gone, which is the condition its (hidden, testing)
    // removal function states.
    // SAFETY: no other process uses this test's prefix any more.
    unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&cfg) }.unwrap();
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}
