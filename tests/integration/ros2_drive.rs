//! The ROS 2 drive (`[drive] backend = "ros2"`) against a base that this project did
//! not write: Eclipse Cyclone DDS (`tests/peers/cyclonedds_peer.py`), ROS 2's own
//! middleware, playing a differential-drive base that integrates `cmd_vel` and
//! publishes `nav_msgs/Odometry`. The simulated camera renders from the pose that
//! odometry reports, so the loop closes through the peer. Everything runs in a
//! network namespace of the test's own (DDS multicasts).

use std::time::{Duration, Instant};
use vs_geometry::DESIRED_POSE;
use vs_ipc_types::{monotonic_ns, DriveFault};
use vs_test_support::*;

/// `configs/ros2-base.toml` with `stamped` set.
fn stamped(text: String, stamped: bool) -> String {
    text.replace("stamped = true", &format!("stamped = {stamped}"))
}

/// The peer's base at the run's start pose (`configs/sim.toml`'s (2, 1, 0.3 pi)).
fn base(ns: &NetNamespace, extra: &[&str]) -> Peer {
    let theta = (0.3 * std::f64::consts::PI).to_string();
    let mut args = vec![
        "base",
        "--seconds",
        "900",
        "--x",
        "2",
        "--y",
        "1",
        "--theta",
        &theta,
    ];
    args.extend_from_slice(extra);
    Peer::start(ns, &args)
}

fn f(e: &serde_json::Value, k: &str) -> f64 {
    e[k].as_f64().unwrap_or_else(|| panic!("{k} in {e}"))
}

/// `TwistStamped` from the drive reaches Cyclone DDS at the configured 50 Hz, with
/// the values control sent (through the drive's acceleration limits); the base's own
/// integration of them ends at the goal; and after the run's SIGTERM the last
/// command is a zero.
#[test]
fn the_ros2_drive_closes_the_loop_through_a_cyclone_dds_base_and_ends_with_a_zero() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_drive::closes_the_loop";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    let peer = base(&ns, &["--stamped"]);
    let wall_minus_mono_ns = vs_ros2::stamps::wall_ns() as i64 - monotonic_ns() as i64;
    // A drive state every step (1 kHz), to hold each published command against.
    let edit = |t: String| {
        stamped(t, true).replace(
            "backend = \"ros2\"",
            "backend = \"ros2\"\npublish_every = 1",
        )
    };
    let mut run = Run::start_in(
        Some(&ns),
        "configs/ros2-base.toml",
        "ros2_base",
        true,
        edit,
        |_| vec![],
    );
    let probe = Probe::new(&run.prefix);
    let (mut control, mut applied) = (vec![], vec![]);
    let until = Instant::now() + Duration::from_secs(150);
    while run.child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < until, "watchdog: the run did not end");
        while let Some(c) = probe.commands.receive().unwrap() {
            control.push((c.header.stamps.control_out_ns, c.v_m_s, c.omega_rad_s));
        }
        while let Some(d) = probe.states.receive().unwrap() {
            applied.push((d.published_ns, d.applied_v_m_s, d.applied_omega_rad_s));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let s = run.summary();
    std::thread::sleep(Duration::from_millis(300));
    let events = peer.finish();
    eprintln!("summary: {s}");
    assert_eq!(s["outcome"], "converged", "{s}");
    assert!(
        f(&s, "position_error_m") <= 0.03 && f(&s, "heading_error_deg") <= 1.0,
        "{s}"
    );
    // The base's own integration of what it received.
    let end = events
        .iter()
        .find(|e| e["event"] == "end")
        .expect("the peer's end");
    let (dx, dy) = (
        f(end, "x") - DESIRED_POSE.x_m,
        f(end, "y") - DESIRED_POSE.y_m,
    );
    let dth = vs_geometry::wrap_angle(f(end, "theta") - DESIRED_POSE.theta_rad);
    eprintln!(
        "the Cyclone DDS base ends {:.4} m, {:.3} deg from the goal",
        dx.hypot(dy),
        dth.to_degrees()
    );
    assert!(
        dx.hypot(dy) <= 0.03 && dth.abs().to_degrees() <= 1.0,
        "{end}"
    );

    let cmds: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["event"] == "cmd" && e["stamp_ns"].is_u64())
        .collect();
    assert!(cmds.len() > 200, "{} commands", cmds.len());
    let last = cmds.last().unwrap();
    assert_eq!(
        (f(last, "v"), f(last, "w")),
        (0.0, 0.0),
        "the last command is a zero: {last}"
    );
    assert!(cmds.iter().all(|c| c["frame_id"] == "base_link"));
    // The rate: the stamps' spacing.
    let stamps: Vec<u64> = cmds
        .iter()
        .map(|c| c["stamp_ns"].as_u64().unwrap())
        .collect();
    let mut gaps_ms: Vec<f64> = stamps
        .windows(2)
        .map(|w| (w[1] as f64 - w[0] as f64) * 1e-6)
        .collect();
    gaps_ms.sort_by(f64::total_cmp);
    let median_gap_ms = gaps_ms[gaps_ms.len() / 2];
    eprintln!(
        "{} commands, median spacing {median_gap_ms:.2} ms, p99 {:.2} ms",
        cmds.len(),
        gaps_ms[gaps_ms.len() * 99 / 100]
    );
    assert!(
        (19.0..=21.0).contains(&median_gap_ms),
        "50 Hz: {median_gap_ms} ms"
    );
    // The ROS 2 hop of a command: the drive's stamp to the peer's receipt, on this
    // machine's one wall clock (the peer polls every 2 ms, which it includes).
    let mut hop_ms: Vec<f64> = cmds
        .iter()
        .map(|c| {
            (c["received_ns"].as_u64().unwrap() as f64 - c["stamp_ns"].as_u64().unwrap() as f64)
                * 1e-6
        })
        .collect();
    hop_ms.sort_by(f64::total_cmp);
    eprintln!(
        "cmd_vel hop, drive to Cyclone DDS: p50 {:.2} ms, p99 {:.2} ms",
        hop_ms[hop_ms.len() / 2],
        hop_ms[hop_ms.len() * 99 / 100]
    );
    // The values: each command is the velocity the drive applied when it published
    // it (control's command through the drive's acceleration limits), so it lies
    // within what the ramp allows of the nearest drive state.
    let limits = vs_geometry::LimitsConfig::default();
    let (mut exact, mut compared, mut worst) = (0, 0, 0.0f64);
    for c in &cmds {
        let at = (c["stamp_ns"].as_u64().unwrap() as i64 - wall_minus_mono_ns) as u64;
        let Some(&(t, v, w)) = applied.iter().min_by_key(|(t, _, _)| t.abs_diff(at)) else {
            continue;
        };
        let dt_s = t.abs_diff(at) as f64 * 1e-9 + 0.002;
        let (dv, dw) = ((f(c, "v") - v).abs(), (f(c, "w") - w).abs());
        worst = worst
            .max(dv / (limits.accel_max_m_s2 * dt_s))
            .max(dw / (limits.angular_accel_max_rad_s2 * dt_s));
        compared += 1;
        exact += usize::from(dv == 0.0 && dw == 0.0);
    }
    let following = control
        .iter()
        .filter(|(_, v, w)| *v != 0.0 || *w != 0.0)
        .count();
    eprintln!("{compared} commands held against {} drive states: {exact} equal to the nearest, the worst at {worst:.2} of the ramp's bound; {following} moving commands from control", applied.len());
    assert!(
        compared > 200 && worst <= 1.0,
        "cmd_vel is the applied velocity: worst {worst} of the bound"
    );
    probe.finish(&run.prefix);
}

/// The plain `Twist` form, and the supervisor killed with SIGKILL in the middle of
/// the motion, 20 times: each time, the last command the base received is a zero.
#[test]
fn a_sigkill_of_the_supervisor_leaves_the_ros2_base_commanded_to_zero_in_20_of_20_runs() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_drive::sigkill";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    let peer = base(&ns, &[]);
    let runs = 20;
    let mut zero = 0;
    for run in 0..runs {
        let seen = peer.commands().len();
        let r = Run::start_in(
            Some(&ns),
            "configs/ros2-base.toml",
            &format!("ros2_kill{run}"),
            false,
            |t| stamped(t, false),
            |_| vec![],
        );
        let moving = peer.wait_for_command(
            seen,
            |e| e["event"] == "cmd" && f(e, "v").abs().max(f(e, "w").abs()) > 0.05,
            Duration::from_secs(60),
        );
        kill(r.child.id(), "-KILL");
        let until = Instant::now() + Duration::from_secs(10);
        while ["vs-drive", "vs-camera", "vs-vision", "vs-control"]
            .iter()
            .any(|p| !pids_of(p, &r.prefix).is_empty())
        {
            assert!(
                Instant::now() < until,
                "watchdog: children outlive the supervisor"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(300)); // the last samples in flight
        let cmds = peer.commands();
        let last = cmds.last().unwrap();
        eprintln!("run {run}: moving at {moving}, last {last}");
        zero += usize::from(f(last, "v") == 0.0 && f(last, "w") == 0.0);
        drop(r);
    }
    drop(peer);
    assert_eq!(
        zero, runs,
        "{zero} of {runs} runs ended with a zero command"
    );
}

/// Odometry that stops, or that turns to NaN: the drive faults (`LinkDown`), says so
/// once naming the topic, control holds, and every command the base receives from
/// the timeout on is a zero.
#[test]
fn odometry_that_stops_or_turns_to_nan_faults_the_drive_and_control_holds() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_drive::odometry_stops";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    for (flag, said) in [
        ("--odom-silent-after", "no valid nav_msgs/Odometry"),
        ("--odom-nan-after", "non-finite pose"),
    ] {
        let peer = base(&ns, &["--stamped", flag, "5"]);
        let run = Run::start_in(
            Some(&ns),
            "configs/ros2-base.toml",
            "ros2_odom",
            false,
            |t| stamped(t, true),
            |_| vec![],
        );
        let probe = Probe::new(&run.prefix);
        probe.until_state("moving", Duration::from_secs(60), moving);
        probe.until_state(
            "the drive faults on odometry",
            Duration::from_secs(30),
            |s| s.fault == DriveFault::LinkDown && stopped(s),
        );
        let until = Instant::now() + Duration::from_secs(5);
        while !probe.saw_hold() {
            assert!(Instant::now() < until, "watchdog: control does not hold");
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(500));
        drop(probe);
        let mut run = run;
        run.terminate();
        let log = std::fs::read_to_string(run.dir.path().join("out/logs/drive.log")).unwrap();
        drop(run);
        let events = peer.finish();
        assert_eq!(log.matches(said).count(), 1, "{flag}: said once: {log}");
        assert!(log.contains("/odom"), "the topic is named");
        // From the fault on (5 s + the 250 ms timeout + one 20 ms period, on the
        // peer's clock, which started before the drive), only zeros.
        let late: Vec<_> = events
            .iter()
            .filter(|e| e["event"] == "cmd" && f(e, "t") > 5.0 + 0.25 + 0.05)
            .collect();
        assert!(!late.is_empty(), "{flag}: the drive keeps publishing");
        assert!(
            late.iter().all(|e| f(e, "v") == 0.0 && f(e, "w") == 0.0),
            "{flag}: only zeros after the fault: {late:?}"
        );
        eprintln!(
            "{flag}: {} zero commands after the fault, said once",
            late.len()
        );
    }
}

/// Control frozen (SIGSTOP) mid-motion: from one deadline after its last command
/// on, the drive publishes zeros only; no moving command older than the deadline
/// ever reaches the base.
#[test]
fn a_frozen_controller_never_has_an_old_command_published() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_drive::frozen_control";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    let peer = base(&ns, &["--stamped"]);
    let wall_minus_mono_ns = vs_ros2::stamps::wall_ns() as i64 - monotonic_ns() as i64;
    // The supervisor would kill the frozen controller as hung after 500 ms.
    let run = Run::start_in(
        Some(&ns),
        "configs/ros2-base.toml",
        "ros2_freeze",
        false,
        |t| stamped(t, true) + "\n[supervisor]\nhang_timeout_ms = 5000\n",
        |_| vec![],
    );
    let probe = Probe::new(&run.prefix);
    probe.until_state("moving", Duration::from_secs(60), moving);
    std::thread::sleep(Duration::from_millis(500));
    let control = pids_of("vs-control", &run.prefix);
    assert_eq!(control.len(), 1);
    let mut last_command_ns = 0;
    while let Some(c) = probe.commands.receive().unwrap() {
        last_command_ns = c.header.stamps.control_out_ns;
    }
    kill(control[0], "-STOP");
    std::thread::sleep(Duration::from_millis(1000));
    while let Some(c) = probe.commands.receive().unwrap() {
        last_command_ns = last_command_ns.max(c.header.stamps.control_out_ns);
    }
    kill(control[0], "-CONT");
    drop(probe);
    drop(run);
    let events = peer.finish();
    let deadline_ns = 100_000_000;
    let old: Vec<_> = events
        .iter()
        .filter(|e| e["event"] == "cmd" && e["stamp_ns"].is_u64())
        .filter(|e| {
            let at = (e["stamp_ns"].as_u64().unwrap() as i64 - wall_minus_mono_ns) as u64;
            at > last_command_ns + deadline_ns && at < last_command_ns + 900_000_000
        })
        .collect();
    eprintln!(
        "{} commands published between one deadline and 0.9 s after control's last",
        old.len()
    );
    assert!(
        old.len() >= 30,
        "the drive kept publishing at 50 Hz: {}",
        old.len()
    );
    assert!(
        old.iter().all(|e| f(e, "v") == 0.0 && f(e, "w") == 0.0),
        "only zeros: {old:?}"
    );
}
