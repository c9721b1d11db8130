//! The four real processes over real iceoryx2 shared memory, launched by `vservo run`,
//! each test under its own prefix: convergence on rendered images (and the replay of
//! its recording), the fail-safe behaviour when a process is killed, and a bad
//! configuration.

use std::process::Command;
use std::time::{Duration, Instant};
use vs_ipc_types::{monotonic_ns, MeasurementStatus};
use vs_test_support::*;

/// From the paper's Table 1 start `(2, 1, 0.3 pi)`, on images rendered by the camera
/// process, the pipeline converges, and its recording reads back with the `mcap`
/// crate: one channel per stage, each with its schema, and replays (control exactly,
/// vision on the JPEG frames within the stated tolerance). Measured over five runs on
/// the development machine (docs/RESULTS.md): 0.19-0.68 cm and 0.000-0.024 degrees, in
/// 15.7-15.8 s of wall time. The bounds here are 4 cm and 1 degree, and the
/// supervisor's 120 s limit: wall time is not asserted, the machine is shared.
#[test]
fn the_pipeline_converges_on_rendered_images() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start_with(
        "converge",
        true,
        |t| t,
        |dir| {
            vec![
                "--record".into(),
                dir.join("run.mcap").display().to_string(),
            ]
        },
    );
    let code = run.wait(Duration::from_secs(180));
    let s = run.summary();
    eprintln!("summary: {s:#}");
    assert_eq!(code, 0, "{s}");
    assert_eq!(s["outcome"], "converged");
    let (pos, heading) = (
        s["position_error_m"].as_f64().unwrap(),
        s["heading_error_deg"].as_f64().unwrap(),
    );
    assert!(
        pos <= 0.04 && heading <= 1.0,
        "position {pos} m, heading {heading} deg"
    );
    assert!(s["restarts"].as_object().unwrap().values().all(|v| v == 0));
    assert!(
        s["latency"][5]["count"].as_u64().unwrap() > 100,
        "end-to-end latency measured"
    );
    let bytes = std::fs::read(run.dir.path().join("run.mcap")).unwrap();
    let mut per_topic = std::collections::BTreeMap::<String, (u64, String)>::new();
    // Issue 16: no command that moves the robot acts on a measurement older than
    // control's staleness limit (0.2 s) plus one control period (5 ms).
    let (mut moving_commands, mut oldest_acted_on_ns) = (0u64, 0u64);
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/control/velocity" {
            let c: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
            if c["holding"] == false {
                let stamps = &c["header"]["stamps"];
                let age = stamps["control_out_ns"].as_u64().unwrap()
                    - stamps["capture_ns"].as_u64().unwrap();
                moving_commands += 1;
                oldest_acted_on_ns = oldest_acted_on_ns.max(age);
            }
        }
        let schema = message
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .expect("every channel has a schema");
        per_topic
            .entry(message.channel.topic.clone())
            .or_insert((0, schema))
            .0 += 1;
    }
    eprintln!(
        "{moving_commands} moving commands; the oldest measurement acted on was {:.1} ms old",
        oldest_acted_on_ns as f64 * 1e-6
    );
    assert!(moving_commands > 1000);
    assert!(
        oldest_acted_on_ns <= 205_000_000,
        "a moving command acted on a measurement {oldest_acted_on_ns} ns old"
    );
    let minutes = s["wall_time_s"].as_f64().unwrap() / 60.0;
    eprintln!(
        "recording: {} bytes, {:.1} MB per minute, {per_topic:?}",
        bytes.len(),
        bytes.len() as f64 / 1e6 / minutes
    );
    let expected = [
        ("/camera/image", "foxglove.CompressedImage"),
        ("/control/velocity", "vs.VelocityCommand"),
        ("/drive/state", "vs.DriveState"),
        ("/vision/epipoles", "vs.EpipoleMeasurement"),
    ];
    assert_eq!(per_topic.len(), 4, "{per_topic:?}");
    for (topic, schema) in expected {
        let (count, name) = &per_topic[topic];
        assert_eq!(name, schema);
        assert!(*count > 100, "{topic}: {count} messages");
    }
    // The run report, written from the recording.
    let report = run.dir.path().join("out/report");
    for png in [
        "trajectory",
        "epipoles",
        "velocity",
        "feature_error",
        "features",
        "latency",
    ] {
        let bytes = std::fs::read(report.join(format!("{png}.png")))
            .unwrap_or_else(|e| panic!("{png}.png: {e}"));
        assert_eq!(&bytes[1..4], b"PNG");
    }
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(
        md.contains("cm from the goal") && md.contains("| end_to_end |"),
        "{md}"
    );
    // The replay: control on the recorded measurements exactly, vision on the JPEG
    // frames within `vservo::replay::JPEG_TOLERANCE`.
    let replay = replay(
        &run.dir.path().join("run.mcap"),
        &run.dir.path().join("deployment.toml"),
    );
    let v = &replay["vision_on_recorded_frames"];
    eprintln!(
        "JPEG replay: median bearing change {:.3} jitters, median heading change {:.3} jitters, {} status mismatches, transitions {}",
        v["median_epipole_bearing_rad"].as_f64().unwrap_or(f64::NAN) / replay["bearing_jitter_rad"].as_f64().unwrap_or(f64::NAN),
        v["median_abs_heading_rad"].as_f64().unwrap_or(f64::NAN) / replay["heading_jitter_rad"].as_f64().unwrap_or(f64::NAN),
        v["status_mismatches"],
        replay["control_on_replayed_measurements"]["transitions"],
    );
    assert_eq!(replay["frames_lossless"], false);
    assert_eq!(replay["control_exact"], true, "{replay:#}");
    assert_eq!(replay["frames_agree"], true, "{replay:#}");
    let left = leftovers(&run.prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}

/// SIGKILL of vision mid-run: the robot is stopped within 250 ms, the supervisor has
/// vision running again within 1 s, and the run still converges.
#[test]
fn killing_vision_stops_the_robot_and_the_run_recovers() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("vision", true, |t| t);
    let probe = Probe::new(&run.prefix);
    // Step 2 is under way once the robot drives.
    probe.until_state("robot moving in step 2", Duration::from_secs(30), moving);
    let victims = pids_of("vs-vision", &run.prefix);
    assert_eq!(victims.len(), 1, "one vision process: {victims:?}");
    let killed_ns = monotonic_ns();
    kill(victims[0], "-KILL");
    let stopped_ns = probe.until_state(
        "robot stopped after vision died",
        Duration::from_secs(2),
        stopped,
    );
    let stop_ms = (stopped_ns - killed_ns) as f64 * 1e-6;
    let until = Instant::now() + Duration::from_secs(5);
    let back_ms = loop {
        let now = pids_of("vs-vision", &run.prefix);
        if now.iter().any(|p| *p != victims[0]) {
            break (monotonic_ns() - killed_ns) as f64 * 1e-6;
        }
        assert!(Instant::now() < until, "vision not restarted");
        std::thread::sleep(Duration::from_millis(5));
    };
    eprintln!(
        "robot stopped {stop_ms:.0} ms after the kill; vision running again after {back_ms:.0} ms"
    );
    assert!(stop_ms <= 250.0, "stopped after {stop_ms} ms");
    assert!(back_ms <= 1000.0, "vision back after {back_ms} ms");
    let code = run.wait(Duration::from_secs(180));
    let s = run.summary();
    eprintln!("summary: {s:#}");
    assert_eq!((code, s["outcome"].as_str()), (0, Some("converged")), "{s}");
    assert_eq!(s["restarts"]["vision"], 1);
    probe.finish(&run.prefix);
}

/// SIGKILL of control: the drive stops within its deadline (100 ms) plus one period
/// (1 ms); it publishes the stop at once, and the probe polls every millisecond.
#[test]
fn killing_control_stops_the_robot_within_the_drive_deadline() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("control", false, |t| {
        t.replace(
            "[supervisor]\n",
            "[supervisor]\nrestart_backoff_initial_ms = 3000\nrestart_backoff_max_ms = 3000\n",
        )
    });
    let probe = Probe::new(&run.prefix);
    probe.until_state("robot moving", Duration::from_secs(30), moving);
    let victims = pids_of("vs-control", &run.prefix);
    assert_eq!(victims.len(), 1, "{victims:?}");
    let killed_ns = monotonic_ns();
    kill(victims[0], "-KILL");
    let stopped_ns = probe.until_state(
        "drive stopped after control died",
        Duration::from_secs(2),
        |s| stopped(s) && s.fault == vs_ipc_types::DriveFault::CommandTimeout,
    );
    let stop_ms = (stopped_ns - killed_ns) as f64 * 1e-6;
    eprintln!("drive stopped {stop_ms:.1} ms after control was killed");
    assert!(stop_ms <= 101.0 + 5.0, "stopped after {stop_ms} ms");
    assert_eq!(run.terminate(), 0);
    let s = run.summary();
    assert_eq!(s["outcome"], "interrupted");
    probe.finish(&run.prefix);
}

/// SIGKILL of the camera: vision reports no frame, control commands zero and the
/// robot stops.
#[test]
fn killing_the_camera_makes_vision_report_and_control_hold() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("camera", false, |t| {
        t.replace(
            "[supervisor]\n",
            "[supervisor]\nrestart_backoff_initial_ms = 3000\nrestart_backoff_max_ms = 3000\n",
        )
    });
    let probe = Probe::new(&run.prefix);
    probe.until_state("robot moving", Duration::from_secs(30), moving);
    let victims = pids_of("vs-camera", &run.prefix);
    assert_eq!(victims.len(), 1, "{victims:?}");
    probe.saw_measurement(MeasurementStatus::NoFrame);
    probe.saw_hold();
    kill(victims[0], "-KILL");
    probe.until_state(
        "robot stopped after the camera died",
        Duration::from_secs(2),
        stopped,
    );
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        probe.saw_measurement(MeasurementStatus::NoFrame),
        "vision reported no frame"
    );
    assert!(probe.saw_hold(), "control commanded a zero hold");
    assert!(probe.until_state("still stopped", Duration::from_secs(1), |_| true) > 0);
    assert!(probe.states.receive().unwrap().is_none_or(|s| stopped(&s)));
    assert_eq!(run.terminate(), 0);
    probe.finish(&run.prefix);
}

/// A bad configuration names the key and starts nothing.
#[test]
fn a_bad_config_names_the_key_and_starts_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), |t| {
        t.replace("rate_hz = 30.0", "rate_hz = 30.0\nexposure_ms = 5")
    });
    let prefix = format!("vs_pipe_badcfg_{}_", std::process::id());
    let out = Command::new(bin("vservo"))
        .args(["run", "--config"])
        .arg(&cfg)
        .args(["--prefix", &prefix, "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("unknown field `exposure_ms`"), "{stderr}");
    assert!(!dir.path().join("out").exists(), "nothing written");
    assert!(
        pids_of("vs-camera", &prefix).is_empty() && leftovers(&prefix).is_empty(),
        "nothing started"
    );
    let range = config(dir.path(), |t| {
        t.replace("deadline_ms = 100", "deadline_ms = 0")
    });
    let out = Command::new(bin("vservo"))
        .args(["run", "--config"])
        .arg(&range)
        .args(["--prefix", &prefix])
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("`drive.deadline_ms` must be in"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(leftovers(&prefix).is_empty());
}

/// A second `vservo run` on the prefix of one that is running is refused at once: it
/// names the running one (its pid) and the flag for another prefix, with no
/// backtrace, starts no process, and the first run converges undisturbed.
#[test]
fn a_second_run_on_the_prefix_of_a_running_one_is_refused_naming_it_and_the_first_converges() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut first = Run::start("twice", true, |t| t);
    std::thread::sleep(Duration::from_secs(3));
    let started = Instant::now();
    let second = Command::new(bin("vservo"))
        .args(["run", "--until-converged", "--config"])
        .arg(first.dir.path().join("deployment.toml"))
        .args(["--prefix", &first.prefix, "--out"])
        .arg(first.dir.path().join("second"))
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let took = started.elapsed();
    let why = assert_failure(&second, "a second run on the same prefix");
    eprintln!("second run, after {took:?}: {why}");
    assert_eq!(second.status.code(), Some(2), "{why}");
    assert!(why.contains("another vservo run is active"), "{why}");
    assert!(why.contains(&format!("pid {}", first.child.id())), "{why}");
    assert!(
        why.contains(&first.prefix) && why.contains("--prefix"),
        "{why}"
    );
    assert!(
        !why.contains("backtrace") && !why.contains("panicked"),
        "{why}"
    );
    let logs: Vec<_> = std::fs::read_dir(first.dir.path().join("second/logs"))
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(
        logs.is_empty(),
        "the second run started no process: {logs:?}"
    );
    let code = first.wait(Duration::from_secs(120));
    let s = first.summary();
    assert_eq!(code, 0, "{s:#}");
    assert_eq!(s["outcome"], "converged", "{s:#}");
    assert!(
        s["restarts"].as_object().unwrap().values().all(|v| v == 0),
        "the first run's processes were not disturbed: {s:#}"
    );
}
