//! The whole pipeline on the non-planar scene (`configs/sim-3d.toml`): the simulated
//! camera renders ArUco walls at two depths, vision measures them through the
//! planar-motion fundamental matrix, and the run converges from a Table 1 start;
//! the summary counts the methods, the report plots them, and the lossless (PNG)
//! replay reproduces vision and control exactly. (A JPEG replay of this scene is
//! not held to its tolerances here: on 16 December 2026 control on the replayed
//! measurements missed step 1's handover in 6 of 12 runs (with this stop's camera
//! and the previous one's), after one frame's heading
//! came out 0.07 rad off its recorded value; `tests/integration/pipeline.rs` holds the JPEG
//! replay of the chessboard.)

use std::time::Duration;
use vs_test_support::*;

/// From `(1, 1, 0.3 pi)`. Measured on the development machine (docs/RESULTS.md):
/// 1.38-1.47 cm and 0.044-0.046 degrees over three runs, every step-2 measurement
/// through `F`. The bounds here: 3 cm and 1 degree, 90% of step 2 through `F`.
#[test]
fn the_pipeline_converges_through_the_fundamental_matrix() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start_from(
        "configs/sim-3d.toml",
        "f3d",
        true,
        |t| t.replace("x_m = 2.0, y_m = 1.0", "x_m = 1.0, y_m = 1.0"),
        |dir| {
            vec![
                "--record".into(),
                dir.join("run.mcap").display().to_string(),
                "--record-images".into(),
                "png".into(),
            ]
        },
    );
    let code = run.wait(Duration::from_secs(180));
    let s = run.summary();
    eprintln!("summary: {s:#}");
    assert_eq!(code, 0, "{s}");
    assert_eq!(s["outcome"], "converged");
    assert_eq!(s["initial_pose"][0], 1.0, "the start was edited in");
    let (pos, heading) = (
        s["position_error_m"].as_f64().unwrap(),
        s["heading_error_deg"].as_f64().unwrap(),
    );
    assert!(
        pos <= 0.03 && heading <= 1.0,
        "position {pos} m, heading {heading} deg"
    );
    let count = |key: &str, method: &str| s[key][method].as_u64().unwrap();
    let step2: u64 = ["fundamental", "homography", "pure_rotation", "none"]
        .iter()
        .map(|m| count("step2_measurement_methods", m))
        .sum();
    assert!(step2 > 50, "{step2} step-2 measurements");
    assert!(
        10 * count("step2_measurement_methods", "fundamental") >= 9 * step2,
        "{}",
        s["step2_measurement_methods"]
    );
    let all: u64 = ["fundamental", "homography", "pure_rotation", "none"]
        .iter()
        .map(|m| count("measurement_methods", m))
        .sum();
    assert_eq!(
        all,
        s["valid_measurements"].as_u64().unwrap() + s["invalid_measurements"].as_u64().unwrap()
    );
    let png = std::fs::read(run.dir.path().join("out/report/method.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let replay = replay(
        &run.dir.path().join("run.mcap"),
        &run.dir.path().join("deployment.toml"),
    );
    eprintln!("replay: {:#}", replay["vision_on_recorded_frames"]);
    assert_eq!(replay["control_exact"], true, "{replay:#}");
    assert_eq!(replay["frames_agree"], true, "{replay:#}");
    let left = leftovers(&run.prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}
