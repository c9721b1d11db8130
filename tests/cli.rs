//! End to end through the `vservo` binary: the files and keys that the README and the
//! issue promise, and clear errors for bad input.

use std::process::Command;

fn vservo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vservo"))
}

#[test]
fn repro_writes_results_tables_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = vservo()
        .args(["repro", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("results.json")).unwrap()).unwrap();
    let table1 = results["table1"].as_array().unwrap();
    assert_eq!(table1.len(), 6);
    for row in table1 {
        for key in [
            "strategy",
            "initial",
            "final",
            "time_s",
            "converged",
            "position_error_m",
            "heading_error_rad",
            "path_length_m",
            "min_fov_margin_deg",
        ] {
            assert!(row.get(key).is_some(), "table1 row lacks {key}: {row}");
        }
        if row["strategy"] == "three-step" {
            assert_eq!(row["converged"], true);
            assert!(row["position_error_m"].as_f64().unwrap() <= 0.01);
            assert!(row["heading_error_rad"].as_f64().unwrap() <= 0.3f64.to_radians());
        }
    }
    let table2 = results["table2"].as_array().unwrap();
    let thetas: Vec<f64> = table2
        .iter()
        .filter(|r| r["strategy"] == "three-step")
        .map(|r| r["theta_deg"].as_f64().unwrap())
        .collect();
    assert_eq!(
        thetas,
        (0..14)
            .map(|i| 120.0 - 5.0 * f64::from(i))
            .collect::<Vec<_>>()
    );
    assert!(table2.iter().all(|r| r.get("sic_distance_m").is_some()));
    let md = std::fs::read_to_string(dir.path().join("tables.md")).unwrap();
    assert!(md.contains("## Table 1") && md.contains("## Table 2"));
    let pngs = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert!(pngs >= 8, "only {pngs} figures");
}

#[test]
fn simulate_writes_a_table1_row_with_step_durations() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("run.json");
    let out = vservo()
        .args([
            "simulate",
            "--initial",
            "2,1,0.3pi",
            "--strategy",
            "three-step",
            "--noise-px",
            "0.5",
            "--seed",
            "3",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(row["strategy"], "three-step");
    assert_eq!(row["step_durations_s"].as_array().unwrap().len(), 3);
    assert!(row["position_error_m"].as_f64().unwrap() < 0.02, "{row}");
}

#[test]
fn sweep_reports_a_rate_per_strategy() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("sweep.json");
    let out = vservo()
        .args(["sweep", "--runs", "6", "--seed", "2", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let strategies = report["strategies"].as_array().unwrap();
    assert_eq!(strategies.len(), 2);
    for s in strategies {
        assert_eq!(s["runs"], 6);
        assert!(s["success_rate"].as_f64().unwrap() >= 0.0);
    }
    assert!(String::from_utf8_lossy(&out.stdout).contains("| three-step | 6 |"));
}

#[test]
fn bad_input_is_rejected_with_a_message_that_names_it() {
    let out = vservo()
        .args(["simulate", "--initial", "2,1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("X,Y,THETA"));
    let out = vservo()
        .args(["simulate", "--initial", "2,1,0.3", "--noise-px", "-1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--noise-px"));
}

#[test]
fn two_view_writes_the_pose_of_a_real_stereo_pair() {
    let data =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/stereo-chessboard");
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("pair.json");
    let out = vservo()
        .args(["two-view", "--left"])
        .arg(data.join("left24.jpg"))
        .arg("--right")
        .arg(data.join("right24.jpg"))
        .arg("--calib")
        .arg(data.join("intrinsics.yml"))
        .args(["--board", "9x6", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(
        (v["detected"].as_bool(), v["method"].as_str()),
        (Some(true), Some("homography"))
    );
    let t: Vec<f64> = v["translation_dir"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // The rig's calibrated direction is (91.2, -2.6, 12.2) normalised.
    assert!(t[0] > 0.98 && t[2] > 0.0, "{t:?}");
    assert_eq!(v["rotation"].as_array().unwrap().len(), 3);
    for key in ["epipole_left_px", "epipole_right_px", "inliers"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let bad = vservo()
        .args([
            "two-view",
            "--left",
            "/nonexistent.png",
            "--right",
            "/nonexistent.png",
            "--calib",
        ])
        .arg(data.join("intrinsics.yml"))
        .args(["--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("cannot read image"));
}
