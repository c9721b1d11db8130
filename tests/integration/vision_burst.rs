//! The real `vs-vision` process when frames arrive faster than it measures them.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vs_ipc_types::services::{open_epipole_measurements, open_frame_events, open_image_frames};
use vs_ipc_types::{monotonic_ns, ImageFrame, MessageHeader, PixelFormat};
use vs_test_support::*;

/// Regression: vision's drain loop held the newest frame while receiving the next,
/// with a borrow limit of one frame, so whenever two frames waited (vision behind the
/// camera) the second receive failed with `ExceedsMaxBorrows` and vision exited. The
/// newest-frame policy exists for that moment. Bursts of frames, published back to
/// back faster than vision measures them, now leave vision running and counting the
/// frames it skipped.
#[test]
fn frames_in_bursts_faster_than_vision_are_superseded_not_fatal() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = repo().join("configs/sim.toml");
    let desired = dir.path().join("desired.png");
    assert!(Command::new(bin("vservo"))
        .arg("render-desired")
        .arg("--config")
        .arg(&config)
        .arg("--out")
        .arg(&desired)
        .status()
        .unwrap()
        .success());
    let file: vs_camera::CameraFile = vs_deployment::load(&config).unwrap();
    let renderer = vs_imaging::Renderer::new(file.scene.camera, file.scene.target);
    let (w, h) = renderer.size_px();
    let cam = file.scene.camera;
    let prefix = format!("vs_burst_{}_", std::process::id());
    let node = vs_test_support::node(&prefix);
    let frames = open_image_frames(&node)
        .unwrap()
        .publisher_builder()
        .max_loaned_samples(1)
        .create()
        .unwrap();
    let events = vs_test_support::notifier(open_frame_events(&node));
    let measurements = vs_test_support::subscriber(open_epipole_measurements(&node));
    let vision = Command::new(vs_test_support::bin("vs-vision"))
        .arg("--config")
        .arg(&config)
        .args(["--prefix", &prefix, "--log-json", "--desired"])
        .arg(&desired)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(1));
    // One rendered view, near the goal, so that every frame is a full measurement.
    let mut view = vec![0u8; 3 * w * h];
    renderer.render_rgb(&vs_geometry::Pose2::new(0.3, -1.0, 1.5), &mut view);
    let (mut sequence, mut measured) = (0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) {
        for _ in 0..4 {
            let mut slot = frames.loan_uninit().unwrap();
            let frame = ImageFrame::init_in_place(slot.payload_mut());
            frame.header = MessageHeader::new(sequence);
            frame.header.stamps.capture_ns = monotonic_ns();
            [frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px] =
                [cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px];
            (frame.width_px, frame.height_px, frame.format) =
                (w as u32, h as u32, PixelFormat::Rgb8.into());
            frame.pixels[..view.len()].copy_from_slice(&view);
            // SAFETY: init_in_place initialised the whole payload.
            unsafe { slot.assume_init() }.send().unwrap();
            events.notify().unwrap();
            sequence += 1;
        }
        std::thread::sleep(Duration::from_millis(3));
        while measurements.receive().unwrap().is_some() {
            measured += 1;
        }
    }
    let mut vision = vision;
    let alive = vision.try_wait().unwrap().is_none();
    kill(vision.id(), "-TERM");
    let out = vision.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    let counts = log
        .lines()
        .rev()
        .find(|l| l.contains("superseded"))
        .unwrap_or("")
        .to_string();
    eprintln!(
        "{sequence} frames published, {measured} measurements; vision's last counts: {counts}"
    );
    assert!(alive, "vision exited under the burst: {log}");
    assert!(out.status.success(), "{log}");
    assert!(measured > 50, "{measured} measurements");
    let superseded = serde_json::from_str::<serde_json::Value>(&counts)
        .ok()
        .and_then(|v| v["fields"]["superseded"].as_u64())
        .unwrap_or(0);
    assert!(superseded > 0, "no frame was superseded: {counts}");
    drop((frames, events, measurements, node));
    remove_prefix(&prefix);
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}
