//! The real `vs-control` binary over real iceoryx2 shared memory, under its own
//! prefix. The test plays camera, vision and a simple plant with its drive: it
//! publishes measurements computed from the pose it integrates and drive states, and
//! applies the commands it receives.

use iceoryx2::prelude::*;
use std::process::Command;
use std::time::{Duration, Instant};
use vs_geometry::{epipoles, Pose2};
use vs_ipc_types::services::{open_drive_state, open_epipole_measurements, open_velocity_commands};
use vs_ipc_types::{
    monotonic_ns, DriveState, EpipoleMeasurement, MeasurementStatus, MessageHeader, VelocityCommand,
};
use vs_test_support::{bin, ChildGuard};

fn measurement(pose: &Pose2, seq: u64) -> EpipoleMeasurement {
    let mut m = EpipoleMeasurement {
        header: MessageHeader::new(seq),
        ..Default::default()
    };
    // Control judges a measurement's age by its capture stamp.
    m.header.stamps.capture_ns = monotonic_ns();
    if let Ok(e) = epipoles::by_projection(pose, 0.04) {
        m.epipoles_defined = true.into();
        m.e_au_m = e.e_au_m;
        m.e_du_m = e.e_du_m;
        m.desired_centre_behind = e.desired_centre_behind.into();
    }
    m.rotation_defined = true.into();
    m.heading_error_rad = pose.heading_error_rad();
    m
}

#[test]
fn the_control_process_servos_holds_on_silence_and_stops_on_sigterm() {
    let prefix = format!("vs_control_test_{}_", std::process::id());
    let cfg = vs_ipc_types::services::config_with_prefix(&prefix).unwrap();
    let node = NodeBuilder::new()
        .config(&cfg)
        .create::<ipc::Service>()
        .unwrap();
    let meas_tx = vs_test_support::publisher(open_epipole_measurements(&node));
    let cmd_rx = vs_test_support::subscriber(open_velocity_commands(&node));
    // The drive's heartbeat, as far as control is concerned: its state.
    let state_tx = vs_test_support::publisher(open_drive_state(&node));
    let drive_alive = || {
        state_tx
            .send_copy(DriveState {
                published_ns: monotonic_ns(),
                ..Default::default()
            })
            .unwrap();
    };
    let mut child = ChildGuard(
        Command::new(bin("vs-control"))
            .args(["--prefix", &prefix])
            .spawn()
            .unwrap(),
    );

    let mut pose = Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
    let mut seq = 0;
    let mut last = VelocityCommand::default();
    let mut saw_step_one_turning_left = false;
    let mut saw_step_two = false;
    let watchdog = Instant::now() + Duration::from_secs(20);
    let mut t_last = Instant::now();
    // Servo: measurements at ~30 Hz from the integrated pose, commands applied as received.
    while !(saw_step_one_turning_left && saw_step_two) {
        assert!(
            Instant::now() < watchdog,
            "watchdog: step 1 -> 2 not seen (last {last:?})"
        );
        meas_tx
            .loan_uninit()
            .unwrap()
            .write_payload(measurement(&pose, seq))
            .send()
            .unwrap();
        seq += 1;
        for _ in 0..3 {
            drive_alive();
            std::thread::sleep(Duration::from_millis(11));
        }
        while let Some(c) = cmd_rx.receive().unwrap() {
            last = *c;
            saw_step_one_turning_left |= c.step == 1 && c.omega_rad_s > 0.0 && c.holding == false;
            saw_step_two |= c.step == 2;
        }
        let dt = t_last.elapsed().as_secs_f64();
        t_last = Instant::now();
        pose = Pose2::new(
            pose.x_m + last.v_m_s * dt * pose.theta_rad.cos(),
            pose.y_m + last.v_m_s * dt * pose.theta_rad.sin(),
            pose.theta_rad + last.omega_rad_s * dt,
        );
    }
    assert!(
        (pose.heading_error_rad()).abs() < 0.05,
        "step 1 ended with heading error {}",
        pose.heading_error_rad()
    );
    // The drive falls silent (frozen, gone) while measurements keep coming: hold, so
    // the laws do not integrate commands that move nothing.
    let watchdog = Instant::now() + Duration::from_secs(5);
    loop {
        assert!(
            Instant::now() < watchdog,
            "watchdog: no hold on a silent drive"
        );
        meas_tx
            .loan_uninit()
            .unwrap()
            .write_payload(measurement(&pose, seq))
            .send()
            .unwrap();
        seq += 1;
        std::thread::sleep(Duration::from_millis(33));
        if let Some(c) = std::iter::from_fn(|| cmd_rx.receive().unwrap().map(|s| *s)).last() {
            if c.holding.is_true() && c.v_m_s == 0.0 && c.omega_rad_s == 0.0 {
                break;
            }
        }
    }
    // Silence: after the 0.2 s timeout the controller holds.
    let watchdog = Instant::now() + Duration::from_secs(5);
    loop {
        assert!(Instant::now() < watchdog, "watchdog: no hold after silence");
        drive_alive();
        std::thread::sleep(Duration::from_millis(20));
        if let Some(c) = std::iter::from_fn(|| cmd_rx.receive().unwrap().map(|s| *s)).last() {
            if c.holding.is_true() && c.v_m_s == 0.0 && c.omega_rad_s == 0.0 {
                break;
            }
        }
    }
    // An invalid measurement: held as well.
    let invalid = EpipoleMeasurement::invalid(MessageHeader::new(seq), MeasurementStatus::NoTarget);
    meas_tx
        .loan_uninit()
        .unwrap()
        .write_payload(invalid)
        .send()
        .unwrap();
    drive_alive();
    std::thread::sleep(Duration::from_millis(50));
    let c = std::iter::from_fn(|| cmd_rx.receive().unwrap().map(|s| *s))
        .last()
        .expect("commands keep coming");
    assert!(c.holding.is_true() && c.v_m_s == 0.0);
    // SIGTERM: a last zero command, then a clean exit.
    assert!(Command::new("kill")
        .args(["-TERM", &child.0.id().to_string()])
        .status()
        .unwrap()
        .success());
    let watchdog = Instant::now() + Duration::from_secs(5);
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < watchdog,
            "watchdog: control did not exit on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "control exited with {status}");
    let final_cmd = std::iter::from_fn(|| cmd_rx.receive().unwrap().map(|s| *s))
        .last()
        .expect("a final command");
    assert!(
        final_cmd.holding.is_true() && final_cmd.v_m_s == 0.0 && final_cmd.omega_rad_s == 0.0,
        "{final_cmd:?}"
    );
    drop((meas_tx, cmd_rx, state_tx, node));
    // SAFETY: this prefix is the test's own and all its nodes are gone.
    unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&cfg) }.unwrap();
    let left = vs_ipc_types::event_loop::resources_with_prefix(&prefix);
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
}
