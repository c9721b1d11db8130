//! `--record-format ros2`: a simulated run recorded as ROS 2 MCAP (CDR with `ros2msg`
//! schemas) is read by two readers this project did not write (rosbags, and
//! Foxglove's `mcap-ros2-support`), and by `vservo report` and `vservo replay`,
//! which reproduce the run bit for bit from its PNG frames.

use std::process::Command;
use std::time::Duration;
use vs_test_support::*;

/// The channels and their types, as docs/ROS2.md ("Recordings") lists them.
const CHANNELS: [(&str, &str); 8] = [
    (
        "/camera/image/compressed",
        "sensor_msgs/msg/CompressedImage",
    ),
    ("/vservo/epipoles", "vservo_msgs/msg/EpipoleMeasurement"),
    ("/vservo/command", "vservo_msgs/msg/VelocityCommand"),
    ("/vservo/drive_state", "vservo_msgs/msg/DriveState"),
    ("/cmd_vel", "geometry_msgs/msg/TwistStamped"),
    ("/odom", "nav_msgs/msg/Odometry"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/path", "nav_msgs/msg/Path"),
];

fn close(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    let (a, b) = (a.as_array().unwrap(), b.as_array().unwrap());
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        assert!((x - y).abs() < 1e-9, "{what}: {a:?} against {b:?}");
    }
}

/// From (1.5, 2, 0.4 pi), a start no other test uses.
#[test]
fn a_ros2_recording_reads_in_rosbags_and_mcap_ros2_and_reports_and_replays_exactly() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start_with(
        "r2rec",
        true,
        |t| {
            t.replace("x_m = 2.0, y_m = 1.0", "x_m = 1.5, y_m = 2.0")
                .replace("theta_over_pi = 0.3", "theta_over_pi = 0.4")
        },
        |dir| {
            [
                "--record",
                &dir.join("run.mcap").display().to_string(),
                "--record-images",
                "png",
                "--record-format",
                "ros2",
            ]
            .map(String::from)
            .to_vec()
        },
    );
    let code = run.wait(Duration::from_secs(180));
    let s = run.summary();
    assert_eq!(code, 0, "{s:#}");
    assert_eq!(s["outcome"], "converged", "{s:#}");
    assert_eq!(s["initial_pose"][0], 1.5, "the start was edited in");
    assert_eq!(s["recording_dropped_frames"], 0);
    let mcap = run.dir.path().join("run.mcap");

    let replay = replay(&mcap, &run.dir.path().join("deployment.toml"));
    assert_eq!(replay["control_exact"], true, "{replay:#}");
    assert_eq!(replay["frames_agree"], true, "{replay:#}");

    let report = run.dir.path().join("report");
    let out = output_ok(
        Command::new(bin("vservo"))
            .arg("report")
            .arg(&mcap)
            .arg("--out")
            .arg(&report),
    );
    assert_success(&out, "vservo report on the ROS 2 recording");
    for plot in ["trajectory.png", "method.png", "velocity.png"] {
        let png = std::fs::read(report.join(plot)).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{plot}");
    }

    let python = match peer_python() {
        Ok(p) => p,
        Err(why) => {
            eprintln!("SKIPPED the foreign readers: {why}");
            return;
        }
    };
    let out = output_ok(
        Command::new(python)
            .arg(repo().join("tests/peers/read_ros2_mcap.py"))
            .arg(&mcap),
    );
    assert_success(&out, "read_ros2_mcap.py");
    let read: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("read: {read:#}");
    let (a, b) = (&read["rosbags"], &read["mcap_ros2"]);
    for (topic, ty) in CHANNELS {
        let n = a["counts"][topic].as_u64().unwrap_or(0);
        assert!(n > 0, "rosbags read no {topic}");
        assert_eq!(
            b["counts"][topic].as_u64(),
            Some(n),
            "{topic}: the readers agree"
        );
        assert_eq!(a["types"][topic], ty, "{topic}");
        assert_eq!(b["types"][topic], ty, "{topic}");
    }
    let counts = &a["counts"];
    assert_eq!(counts["/cmd_vel"], counts["/vservo/command"]);
    assert_eq!(counts["/odom"], counts["/vservo/drive_state"]);
    assert_eq!(counts["/tf"], counts["/vservo/drive_state"]);
    for r in [a, b] {
        assert_eq!(r["commands_unlike_cmd_vel"], 0, "{r:#}");
        assert_eq!(r["image_formats"], serde_json::json!(["png"]));
        assert_eq!(r["odom_frames"], serde_json::json!(["odom", "base_link"]));
        assert_eq!(r["tf_frames"], serde_json::json!(["odom", "base_link"]));
        close(
            &r["last_true_pose"],
            &s["final_pose"],
            "the last state is the summary's pose",
        );
        close(
            &r["last_odom"],
            &s["final_pose"],
            "the last odometry (exact in simulation)",
        );
        close(
            &r["path_end"],
            &s["final_pose"],
            "the path ends where the robot did",
        );
        assert!(r["path_poses"].as_u64().unwrap() >= 50, "{r:#}");
    }
    let summarised: u64 = s["measurement_methods"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(
        counts["/vservo/epipoles"].as_u64(),
        Some(summarised),
        "every measurement the run counted is in the recording"
    );
    let left = leftovers(&run.prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}
