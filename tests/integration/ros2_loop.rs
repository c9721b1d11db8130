//! The whole loop through ROS 2 with no robot: `configs/ros2-sim.toml` runs the
//! project's simulator and renderer as a ROS 2 robot (`vs-ros2-robot`), the ROS 2
//! drive and the ROS 2 camera, under the supervisor, in a network namespace of the
//! test's own that has only `lo` (the shipped file binds loopback only).

use std::time::Duration;
use vs_geometry::DESIRED_POSE;
use vs_test_support::*;

/// The final pose the simulated robot reports of itself on the way out (its own
/// state, not the drive's view of it through odometry), from its JSON log.
fn robot_final_pose(log: &str) -> (f64, f64, f64) {
    let fields = log
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .map(|v| v["fields"].clone())
        .rfind(|f| {
            f["message"]
                .as_str()
                .is_some_and(|m| m.contains("simulated robot stopping"))
        })
        .unwrap_or_else(|| panic!("the robot's last words: {log}"));
    let value = |k: &str| {
        fields[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} in {fields}"))
    };
    (value("x_m"), value("y_m"), value("theta_rad"))
}

/// From (2, 1, 0.3 pi), the loop through the ROS 2 simulated robot converges within
/// 3 cm and 1 degree, by the drive's account and by the robot's own.
#[test]
fn the_whole_loop_through_the_ros2_simulated_robot_converges() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ns) = namespace_or_skip("ros2_loop::converges") else {
        return;
    };
    let mut run = Run::start_in(
        Some(&ns),
        "configs/ros2-sim.toml",
        "ros2_sim",
        true,
        |t| t,
        // JSON logs: the robot's last words are read by field.
        |_| vec!["--log-json".into()],
    );
    assert_eq!(run.wait(Duration::from_secs(180)), 0, "{}", run.summary());
    let s = run.summary();
    eprintln!("summary: {s}");
    assert_eq!(s["outcome"], "converged");
    let err_m = s["position_error_m"].as_f64().unwrap();
    let err_deg = s["heading_error_deg"].as_f64().unwrap();
    assert!(err_m <= 0.03 && err_deg <= 1.0, "{err_m} m, {err_deg} deg");
    for p in ["ros2-robot", "drive", "camera", "vision", "control"] {
        assert_eq!(s["restarts"][p], 0, "{p} restarted: {s}");
    }
    let log = std::fs::read_to_string(run.dir.path().join("out/logs/ros2-robot.log")).unwrap();
    let (x, y, th) = robot_final_pose(&log);
    let e = (x - DESIRED_POSE.x_m).hypot(y - DESIRED_POSE.y_m);
    let eth = vs_geometry::wrap_angle(th - DESIRED_POSE.theta_rad).to_degrees();
    eprintln!("the robot's own final pose: {e:.4} m, {eth:.3} deg from the goal");
    assert!(e <= 0.03 && eth.abs() <= 1.0);
}
