//! End to end through the `vservo` binary: the files and keys that the README and the
//! issue promise, and clear errors for bad input.

use std::process::Command;
use vs_test_support::{assert_failure, assert_success};
use vs_test_support::{bin, repo};

fn vservo() -> Command {
    Command::new(bin("vservo"))
}

/// `vservo run --config CONFIG --out OUT_DIR --until-converged`, which must fail before
/// any process starts (no `OUT_DIR/logs`); its stderr.
#[track_caller]
fn run_refused(config: &std::path::Path, out_dir: &std::path::Path) -> String {
    let out = vservo()
        .args(["run", "--config"])
        .arg(config)
        .arg("--out")
        .arg(out_dir)
        .arg("--until-converged")
        .output()
        .unwrap();
    let stderr = assert_failure(&out, "vservo run on a bad file");
    assert!(!out_dir.join("logs").exists(), "no process was started");
    stderr
}

#[test]
fn repro_writes_results_tables_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = vservo()
        .args(["repro", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_success(&out, "the command");
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("results.json")).unwrap()).unwrap();
    let table1 = results["table1"].as_array().unwrap();
    assert_eq!(table1.len(), 12);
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
        if row["strategy"] == "three-step" || row["strategy"] == "three-step-reverse" {
            assert_eq!(row["converged"], true);
            assert!(row["position_error_m"].as_f64().unwrap() <= 0.01);
            assert!(row["heading_error_rad"].as_f64().unwrap() <= 0.3f64.to_radians());
        }
    }
    assert_eq!(
        results["table2_initial_position_m"],
        serde_json::json!([1.0, 1.0])
    );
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
    assert_success(&out, "the command");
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
    assert_success(&out, "the command");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let strategies = report["strategies"].as_array().unwrap();
    assert_eq!(strategies.len(), 4);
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
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("pair.json");
    let v = two_view_json(
        (&data.join("left24.jpg"), &data.join("right24.jpg")),
        &data.join("intrinsics.yml"),
        &["--board", "9x6"],
        &json,
    );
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

/// An OpenCV FileStorage matrix entry.
fn yml_matrix(key: &str, rows: usize, cols: usize, data: &[f64]) -> String {
    let values: Vec<String> = data.iter().map(|v| format!("{v:e}")).collect();
    format!(
        "{key}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {} ]\n",
        values.join(", ")
    )
}

fn stereo_calibration_yml(
    left: &vs_imaging::calibration::CameraCalibration,
    right: &vs_imaging::calibration::CameraCalibration,
) -> String {
    let k = |c: &vs_imaging::calibration::CameraCalibration| -> Vec<f64> {
        (0..9).map(|i| c.k[(i / 3, i % 3)]).collect()
    };
    format!(
        "%YAML:1.0\n---\n{}{}{}{}",
        yml_matrix("M1", 3, 3, &k(left)),
        yml_matrix("D1", left.distortion.len(), 1, &left.distortion),
        yml_matrix("M2", 3, 3, &k(right)),
        yml_matrix("D2", right.distortion.len(), 1, &right.distortion)
    )
}

/// The command a user runs, on a real pair whose right image is turned upside down
/// (a camera rolled by a half turn), with the calibration of the rolled camera: the
/// pose comes out as the roll predicts, not 180 degrees off, from the board's corners
/// and from ORB's matches (`--target natural`, the right view turned upright first).
#[test]
fn two_view_of_a_real_pair_with_one_image_rolled_upside_down_gives_the_rolled_pose() {
    use vs_imaging::calibration::{read_extrinsics, read_intrinsics};
    let file = |n: &str| {
        vs_imaging::repo_data::stereo_chessboard_file(n).unwrap_or_else(|e| panic!("{e}"))
    };
    let cal_l = read_intrinsics(&file("intrinsics.yml"), 1).unwrap();
    let cal_r = read_intrinsics(&file("intrinsics.yml"), 2).unwrap();
    let (r_true, t_true) = read_extrinsics(&file("extrinsics.yml")).unwrap();
    let right = vs_imaging::repo_data::read_image(&file("right05.jpg"), 1).unwrap();
    let rolled =
        vs_features::two_view::rolled_view::roll_view(&right, &cal_r, std::f64::consts::PI)
            .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (image, calib, json) = (
        dir.path().join("right05-rolled.png"),
        dir.path().join("rolled.yml"),
        dir.path().join("pair.json"),
    );
    assert!(opencv::imgcodecs::imwrite(
        image.display().to_string().as_str(),
        &rolled.image,
        &opencv::core::Vector::new()
    )
    .unwrap());
    std::fs::write(&calib, stereo_calibration_yml(&cal_l, &rolled.calibration)).unwrap();
    let run = |target: &[&str]| {
        let v = two_view_json((&file("left05.jpg"), &image), &calib, target, &json);
        let errors = pose_errors_deg(&v, &(rolled.roll * r_true), &(rolled.roll * t_true));
        eprintln!(
            "{target:?}: rotation {:.3} deg, translation {:.3} deg, {v}",
            errors.0, errors.1
        );
        (v, errors)
    };
    let (_, (rot_err, dir_err)) = run(&["--board", "9x6"]);
    assert!(
        rot_err <= 1.0 && dir_err <= 5.0,
        "rotation {rot_err:.2} deg, translation {dir_err:.2} deg"
    );
    let (v, (rot_err, dir_err)) = run(&["--target", "natural"]);
    assert!(
        rot_err <= 0.5 && dir_err <= 2.0,
        "natural: rotation {rot_err:.2} deg, translation {dir_err:.2} deg"
    );
    assert!(
        v["reason"]
            .as_str()
            .is_some_and(|r| r.contains("turned by")),
        "{v}"
    );
}

/// A calibration file with a NaN is refused by `vservo run` before any process starts,
/// with the file and the key in the message.
#[test]
fn run_refuses_a_calibration_with_a_nan_before_starting_anything() {
    let dir = tempfile::tempdir().unwrap();
    let calib = dir.path().join("nan.yml");
    std::fs::write(
        &calib,
        format!(
            "%YAML:1.0\n---\n{}{}",
            yml_matrix("camera_matrix", 3, 3, &[500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]),
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0.1, .NaN, 0., 0., 0. ]\n"
        ),
    )
    .unwrap();
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    let config = dir.path().join("file.toml");
    std::fs::write(
        &config,
        format!(
            "[iceoryx]\nprefix = \"vs_cli_nan_{}_\"\n\n[scene]\ncamera = {{ fx_px = 500.0, fy_px = 500.0, cx_px = 320.0, cy_px = 240.0, width_px = 640, height_px = 512, focal_length_m = 0.04 }}\ncalibration_file = {:?}\n\n[camera]\nbackend = \"file\"\n\n[camera.file]\npath = {:?}\n\n[vision]\ndesired_image = {:?}\n",
            std::process::id(),
            calib.display().to_string(),
            data.join("left*.jpg").display().to_string(),
            data.join("left01.jpg").display().to_string(),
        ),
    )
    .unwrap();
    let stderr = run_refused(&config, &dir.path().join("out"));
    assert!(
        stderr.contains("nan.yml")
            && stderr.contains("distortion_coefficients")
            && stderr.contains("coefficient 1"),
        "{stderr}"
    );
}

/// A photo scene whose photograph is missing, or is not an image, is refused by
/// `vservo run` before any process starts, with the wall and the file in the message.
#[test]
fn run_refuses_a_missing_or_undecodable_photograph_before_starting_anything() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("configs/sim-natural.toml").unwrap();
    let not_an_image = dir.path().join("notes.png");
    std::fs::write(&not_an_image, "not an image").unwrap();
    for (photo, reason) in [
        (dir.path().join("absent.jpg"), "not found"),
        (not_an_image, "decode"),
    ] {
        let config = dir.path().join("natural.toml");
        std::fs::write(
            &config,
            text.replace(
                "data/opencv-facades/leuvenA.jpg",
                &photo.display().to_string(),
            )
            .replace(
                "vservo_simnat_",
                &format!("vs_cli_photo_{}_", std::process::id()),
            ),
        )
        .unwrap();
        let stderr = run_refused(&config, &dir.path().join("out"));
        let name = photo.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            stderr.contains("wall 2") && stderr.contains(&name) && stderr.contains(reason),
            "{stderr}"
        );
    }
}

/// A recording written the way `vservo run --record` writes it (zstd chunks, JSON
/// messages), with drive states and commands, then cut short as by a power loss and
/// corrupted: `vservo report` and `vservo replay` refuse it with the file named, exit
/// code 1, and no panic.
#[test]
fn report_and_replay_refuse_a_truncated_or_corrupted_recording_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(std::io::BufWriter::new(
                std::fs::File::create(&good).unwrap(),
            ))
            .unwrap();
        let schema = w.add_schema("vs.DriveState", "jsonschema", b"{}").unwrap();
        let states = w
            .add_channel(schema, "/drive/state", "json", &Default::default())
            .unwrap();
        let measurements = w
            .add_channel(schema, "/vision/epipoles", "json", &Default::default())
            .unwrap();
        let commands = w
            .add_channel(schema, "/control/velocity", "json", &Default::default())
            .unwrap();
        for i in 0..2000u64 {
            let s = i as f64 * 1e-3;
            let mut state = vs_ipc_types::DriveState::default();
            state.true_pose.x_m = 2.0 - s;
            state.odometry.x_m = 2.0 - s;
            let mut m = vs_ipc_types::EpipoleMeasurement {
                epipoles_defined: true.into(),
                e_au_m: 0.01 * (1.0 - s),
                e_du_m: -0.01 * (1.0 - s),
                feature_error_defined: true.into(),
                d_m2: 1e-4 * (1.0 - s),
                desired_norm_sq_m2: 1e-3,
                feature_count: 4,
                ..Default::default()
            };
            for (k, p) in m.features_px.iter_mut().take(4).enumerate() {
                *p = [100.0 + 10.0 * k as f32, 200.0 - s as f32];
            }
            let c = vs_ipc_types::VelocityCommand {
                v_m_s: 0.1,
                step: 1 + (i / 700) as u32,
                ..Default::default()
            };
            for (channel, data) in [
                (states, serde_json::to_vec(&state).unwrap()),
                (measurements, serde_json::to_vec(&m).unwrap()),
                (commands, serde_json::to_vec(&c).unwrap()),
            ] {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: i as u32,
                    log_time: 1_000_000_000 + i * 1_000_000,
                    publish_time: 1_000_000_000 + i * 1_000_000,
                };
                w.write_to_known_channel(&header, &data).unwrap();
            }
        }
        w.finish().unwrap();
    }
    let bytes = std::fs::read(&good).unwrap();
    let report = |mcap: &std::path::Path| {
        vservo()
            .arg("report")
            .arg(mcap)
            .arg("--out")
            .arg(dir.path().join("report"))
            .output()
            .unwrap()
    };
    let intact = report(&good);
    assert_success(&intact, "the intact recording reports");
    // Inside the first chunk's zstd frame (its magic is 28 b5 2f fd).
    let mut flipped = bytes.clone();
    let frame = bytes
        .windows(4)
        .position(|w| w == [0x28, 0xb5, 0x2f, 0xfd])
        .expect("a zstd chunk");
    for b in &mut flipped[frame + 32..frame + 48] {
        *b ^= 0x5a;
    }
    for (name, content) in [
        ("truncated.mcap", &bytes[..bytes.len() * 2 / 3]),
        ("header-only.mcap", &bytes[..8]),
        ("corrupted.mcap", &flipped[..]),
        ("not-mcap.mcap", &b"this is not a recording"[..]),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, content).unwrap();
        let replay = vservo()
            .arg("replay")
            .arg(&path)
            .args([
                "--config",
                repo().join("configs/sim.toml").to_str().unwrap(),
            ])
            .arg("--out")
            .arg(dir.path().join("replay"))
            .output()
            .unwrap();
        for (command, out) in [("report", report(&path)), ("replay", replay)] {
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{command} {name}: {stderr}");
            assert!(
                stderr.contains(name) && !stderr.contains("panicked"),
                "{command} {name}: {stderr}"
            );
        }
    }
}

/// `--target natural` on the real Middlebury Motorcycle pair (rectified: `R = I`, `t`
/// along `-x`): ORB matches and the essential matrix give the pose within 0.5 and 2
/// degrees (measured 0.048 and 0.450, docs/RESULTS.md); `--target markers` on the
/// same pair, which shows no marker, is reported with its reason.
#[test]
fn two_view_of_a_natural_scene_goes_through_the_fundamental_matrix() {
    let data = vs_imaging::repo_data::data_dir().join("middlebury-motorcycle");
    let dir = tempfile::tempdir().unwrap();
    let run = |target: &str| {
        two_view_json(
            (&data.join("left.png"), &data.join("right.png")),
            &data.join("intrinsics.yml"),
            &["--target", target],
            &dir.path().join(format!("{target}.json")),
        )
    };
    let v = run("natural");
    assert_eq!(
        (v["detected"].as_bool(), v["method"].as_str()),
        (Some(true), Some("fundamental")),
        "{v}"
    );
    let (r_true, t_true) =
        vs_imaging::calibration::read_extrinsics(&data.join("extrinsics.yml")).unwrap();
    let (rot_err, dir_err) = pose_errors_deg(&v, &r_true, &t_true);
    eprintln!(
        "natural: rotation {rot_err:.3} deg, translation {dir_err:.3} deg, {} inliers",
        v["inliers"]
    );
    assert!(rot_err <= 0.5 && dir_err <= 2.0, "{rot_err} {dir_err}");
    let m = run("markers");
    assert_eq!(m["detected"], false);
    assert_eq!(m["reason"], "target not found", "{m}");
}

/// `vservo two-view --left L --right R --calib C ARGS --json J`, which must succeed,
/// and the JSON it wrote.
fn two_view_json(
    (left, right): (&std::path::Path, &std::path::Path),
    calib: &std::path::Path,
    args: &[&str],
    json: &std::path::Path,
) -> serde_json::Value {
    let out = vservo()
        .arg("two-view")
        .args(args)
        .arg("--left")
        .arg(left)
        .arg("--right")
        .arg(right)
        .arg("--calib")
        .arg(calib)
        .arg("--json")
        .arg(json)
        .output()
        .unwrap();
    assert_success(&out, "the command");
    serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap()
}

/// Rotation and translation-direction errors of a `two-view` JSON result, degrees.
fn pose_errors_deg(
    v: &serde_json::Value,
    r_true: &nalgebra::Matrix3<f64>,
    t_true: &nalgebra::Vector3<f64>,
) -> (f64, f64) {
    let numbers = |x: &serde_json::Value| -> Vec<f64> {
        x.as_array()
            .unwrap()
            .iter()
            .flat_map(|e| match e.as_array() {
                Some(row) => row.iter().map(|y| y.as_f64().unwrap()).collect(),
                None => vec![e.as_f64().unwrap()],
            })
            .collect()
    };
    let (rows, t) = (numbers(&v["rotation"]), numbers(&v["translation_dir"]));
    (
        vs_estimators::pose_error::rotation_error_deg(
            &nalgebra::Matrix3::from_row_slice(&rows),
            r_true,
        ),
        vs_estimators::pose_error::direction_error_deg(
            &nalgebra::Vector3::new(t[0], t[1], t[2]),
            t_true,
        ),
    )
}

#[test]
fn host_processes_lists_each_hosts_half_in_start_order_and_refuses_a_link_without_its_section() {
    let list = |config: &str| {
        let out = vservo()
            .args(["host-processes", "--config", config])
            .current_dir(repo())
            .output()
            .unwrap();
        assert_success(&out, "the command");
        String::from_utf8(out.stdout).unwrap()
    };
    assert_eq!(list("configs/sim.toml"), "drive\ncamera\nvision\ncontrol\n");
    assert_eq!(
        list("configs/two-host-robot.toml"),
        "drive\nlink\ncontrol\n"
    );
    assert_eq!(
        list("configs/two-host-vision.toml"),
        "link\ncamera\nvision\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[supervisor]\nprocesses = [\"drive\", \"link\", \"control\"]\n",
    )
    .unwrap();
    let out = vservo()
        .args(["host-processes", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("supervisor.processes"),
        "{err}"
    );
}
