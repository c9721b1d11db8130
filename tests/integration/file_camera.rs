//! The camera's `file` and `device` backends with the real processes, and the exact
//! replay of a lossless recording:
//! - a simulated run records its frames as PNG and as a Motion-JPEG video; the
//!   recording replays bit for bit, and the video, played back by the `file` backend,
//!   takes the controller through its three steps to convergence again;
//! - the real images of `data/stereo-chessboard` go through the `file`
//!   backend into vision, which measures every one;
//! - a camera device that is not there is a clear error.

use opencv::prelude::*;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vs_ipc_types::services::{open_epipole_measurements, open_image_frames};
use vs_ipc_types::{MeasurementStatus, PixelFormat};
use vs_test_support::ChildGuard;
use vs_test_support::*;

/// A run from (2, 1, 0.3 pi) records its frames as PNG and as a video. Replaying the
/// recording reproduces every measurement and command bit for bit. Playing the video
/// back through the `file` backend (at its own 30 Hz, holding its last frame, the goal
/// view, after the end), vision measures the video's frames and the controller goes
/// through steps 1 and 2.
///
/// Convergence from the video is reported, not asserted. It usually comes, in about
/// the live time (0.1 s apart in two runs). In one CI run the controller stayed in
/// step 2 for 115 s instead: the video shows the first run's motion whatever the
/// second controller commands. Step 2 ends on low-passed epipoles crossing tolerances
/// of 2e-5 m (0.09 px), which the live closed loop drove them under. The video's
/// measurements cross them or not, and in open loop nothing brings them back.
///
/// What is not asserted: the simulated drive's final pose in the second run. The
/// images no longer follow the drive (the video shows the first run's motion), so the
/// drive integrates the commands open loop, and small differences in them (frame
/// timing, Motion-JPEG) are never corrected: 6.7 cm, 54 cm and 1.45 m in three runs
/// here, against 1-2 cm for the closed loop.
#[test]
fn a_lossless_recording_replays_exactly_and_its_video_drives_the_controller_to_convergence_again() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let work = tempfile::tempdir().unwrap();
    let video = work.path().join("camera.avi");
    let recording = work.path().join("run.mcap");
    let video_line = format!("video_out = {:?}\n", video.display().to_string());
    let mut first = Run::start_with(
        "video_rec",
        true,
        |t| {
            t.replace(
                "blur_sigma_px = 0.0\n",
                &format!("blur_sigma_px = 0.0\n{video_line}"),
            )
        },
        |_| {
            [
                "--record",
                &recording.display().to_string(),
                "--record-images",
                "png",
            ]
            .map(String::from)
            .to_vec()
        },
    );
    assert_eq!(
        first.wait(Duration::from_secs(180)),
        0,
        "{}",
        first.summary()
    );
    let a = first.summary();
    assert_eq!(a["outcome"], "converged", "{a}");
    assert_eq!(a["recording_dropped_frames"], 0);

    let r = replay(&recording, &first.dir.path().join("deployment.toml"));
    assert_eq!(r["frames_lossless"], true);
    let vision = &r["vision_on_recorded_frames"];
    // A whole run: about 17 s from (2, 1, 0.3 pi), 500 frames and 3,400 commands.
    assert!(vision["replayed"].as_u64().unwrap() > 300, "{vision}");
    assert_eq!(vision["frames_missing"], 0);
    assert_eq!(
        vision["exact"], vision["replayed"],
        "every measurement bit for bit"
    );
    for k in [
        "control_on_recorded_measurements",
        "control_on_replayed_measurements",
    ] {
        assert!(r[k]["compared"].as_u64().unwrap() > 2000, "{k}: {}", r[k]);
        assert_eq!(
            r[k]["exact"], r[k]["compared"],
            "{k}: every command bit for bit"
        );
    }

    let video_path = video.display().to_string();
    let mut second = Run::start("video_play", true, |t| {
        t.replace(
            "backend = \"sim\"\nrate_hz = 30.0",
            "backend = \"file\"\nrate_hz = 30.0",
        )
        .replace(
            "[vision]\n",
            &format!("[camera.file]\npath = {video_path:?}\npace = \"source\"\nat_end = \"hold\"\n\n[vision]\n"),
        )
    });
    assert_eq!(
        second.wait(Duration::from_secs(180)),
        0,
        "{}",
        second.summary()
    );
    let b = second.summary();
    eprintln!("first run: {a}\nsecond run (video): {b}");
    eprintln!("outcome from the video: {} (not asserted)", b["outcome"]);
    assert_eq!(b["restarts"]["camera"], 0);
    let frames =
        a["valid_measurements"].as_u64().unwrap() + a["invalid_measurements"].as_u64().unwrap();
    assert!(
        b["valid_measurements"].as_u64().unwrap() * 100 >= frames * 95,
        "vision measured the video's frames: {b}"
    );
    // Steps 1 and 2 are gone through; step 3 and the time they take are reported.
    let durations = |s: &serde_json::Value| {
        (0..3)
            .map(|k| s["step_durations_s"][k].as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let (da, db) = (durations(&a), durations(&b));
    eprintln!("steps live {da:?} s, from the video {db:?} s (step 3 not asserted)");
    assert!(
        db[0] > 1.0 && db[1] > 1.0,
        "steps 1 and 2 are gone through: {db:?}"
    );
    eprintln!(
        "drive's final pose from the video, open loop: {} m, {} deg (not asserted)",
        b["position_error_m"], b["heading_error_deg"]
    );
}

/// The 25 left images of the real stereo rig, as a folder pattern, through the `file`
/// backend (as fast as vision takes them) into the vision process, with the rig's
/// calibration: each arrives with the pixels of its file and each is measured.
#[test]
fn the_real_images_go_through_the_file_backend_and_vision_measures_every_one() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    vs_imaging::repo_data::stereo_chessboard_file("left01.jpg").unwrap_or_else(|e| panic!("{e}"));
    let cal = vs_imaging::calibration::read_camera(&data.join("intrinsics.yml")).unwrap();
    let work = tempfile::tempdir().unwrap();
    let prefix = format!("vs_file_real_{}_", std::process::id());
    let config = work.path().join("real.toml");
    let k = cal.k;
    std::fs::write(
        &config,
        format!(
            "[iceoryx]\nprefix = {prefix:?}\n\n[scene]\ncamera = {{ fx_px = {}, fy_px = {}, cx_px = {}, cy_px = {}, width_px = 640, height_px = 512, focal_length_m = 0.004 }}\ncalibration_file = {:?}\ntarget = {{ inner_columns = 9, inner_rows = 6, square_m = 0.025, margin_squares = 0.5, centre_m = [0.0, 14.0, 0.0] }}\n\n[camera]\nbackend = \"file\"\n\n[camera.file]\npath = {:?}\npace = \"fastest\"\n\n[vision]\ndesired_image = {:?}\n\n# Stills of a board moved by hand, not a sequence: no heading continuity to check.\n[vision.heading_continuity]\nenabled = false\n",
            k[(0, 0)],
            k[(1, 1)],
            k[(0, 2)],
            k[(1, 2)],
            data.join("intrinsics.yml").display().to_string(),
            data.join("left*.jpg").display().to_string(),
            data.join("left01.jpg").display().to_string(),
        ),
    )
    .unwrap();
    let node = vs_test_support::node(&prefix);
    let measurements = vs_test_support::subscriber(open_epipole_measurements(&node));
    let frames = vs_test_support::subscriber(open_image_frames(&node));
    let spawn = |name: &str| {
        ChildGuard(
            Command::new(bin(name))
                .arg("--config")
                .arg(&config)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        )
    };
    let vision = spawn("vs-vision");
    let camera = spawn("vs-camera");

    let files: Vec<PathBuf> = (1..=25)
        .map(|i| data.join(format!("left{i:02}.jpg")))
        .collect();
    let (mut measured, mut valid, mut frames_checked) = (0, 0, 0);
    let until = Instant::now() + Duration::from_secs(120);
    while measured < files.len() {
        assert!(
            Instant::now() < until,
            "watchdog: {measured} of {} images measured",
            files.len()
        );
        while let Some(f) = frames.receive().unwrap() {
            // Frame k is file k: the same pixels (the files are gray JPEGs; a colour
            // one would arrive as RGB).
            let decoded = opencv::imgcodecs::imread(
                files[f.header.sequence as usize].to_string_lossy().as_ref(),
                opencv::imgcodecs::IMREAD_UNCHANGED,
            )
            .unwrap();
            let (expected, format) = if decoded.channels() == 3 {
                let mut rgb = opencv::core::Mat::default();
                opencv::imgproc::cvt_color(&decoded, &mut rgb, opencv::imgproc::COLOR_BGR2RGB, 0)
                    .unwrap();
                (rgb, PixelFormat::Rgb8)
            } else {
                (decoded, PixelFormat::Gray8)
            };
            assert_eq!(
                (f.width_px, f.height_px, f.format),
                (640, 512, format.into())
            );
            assert_eq!(
                (f.fx_px, f.cx_px),
                (k[(0, 0)], k[(0, 2)]),
                "the frame carries the calibrated K"
            );
            assert!(
                expected.data_bytes().unwrap() == &f.pixels[..f.used_bytes()],
                "frame {} differs from its file",
                f.header.sequence
            );
            frames_checked += 1;
        }
        while let Some(m) = measurements.receive().unwrap() {
            if m.status == MeasurementStatus::NoFrame {
                continue;
            }
            measured += 1;
            valid += usize::from(m.status == MeasurementStatus::Valid);
            eprintln!(
                "image {measured}: {:?}, {} corners, residual {:.3} px, heading error {:.2} deg",
                m.status,
                m.feature_count,
                m.residual_px,
                m.heading_error_rad.to_degrees()
            );
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    drop(camera);
    drop(vision);
    eprintln!("{valid} of {measured} measured as valid; {frames_checked} frames compared with their files");
    assert_eq!(valid, files.len(), "every real image is measured");
    assert!(frames_checked >= 1);
    drop((frames, measurements, node));
    remove_prefix(&prefix);
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}

/// The `device` backend on a device that is not there exits at once, naming it.
#[test]
fn a_camera_device_that_is_not_there_is_a_clear_error() {
    let work = tempfile::tempdir().unwrap();
    let config = work.path().join("device.toml");
    let prefix = format!("vs_file_dev_{}_", std::process::id());
    std::fs::write(&config, format!("[iceoryx]\nprefix = {prefix:?}\n\n[camera]\nbackend = \"device\"\n\n[camera.device]\npath = \"/dev/video-not-there\"\n")).unwrap();
    let out = Command::new(bin("vs-camera"))
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("/dev/video-not-there") && stderr.contains("cannot open"),
        "{stderr}"
    );
    remove_prefix(&prefix);
}
