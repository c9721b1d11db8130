//! The real `vs-vision` process on the non-planar target (`configs/sim-3d.toml`,
//! `[vision] target = "markers"`): frames that the fundamental matrix can use, and the
//! three kinds it cannot, each reported with its method and reason:
//! - points on one plane: the homography's decomposition (Remark 1's planar case);
//! - no baseline (the goal position, turned): a pure rotation, no epipoles;
//! - too few markers in common: invalid, `TooFewFeatures`, method `none`; none at all:
//!   `NoTarget`.

use opencv::prelude::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vs_geometry::{MarkerScene, PinholeCamera, Pose2, DESIRED_POSE};
use vs_imaging::marker_render::MarkerTarget;
use vs_ipc_types::services::{open_epipole_measurements, open_frame_events, open_image_frames};
use vs_ipc_types::{
    monotonic_ns, EpipoleMeasurement, ImageFrame, MeasurementMethod, MeasurementStatus,
    MessageHeader, PixelFormat,
};
use vs_test_support::*;

fn gray(target: &MarkerTarget, cam: &PinholeCamera, pose: &Pose2) -> Vec<u8> {
    let m = target.render(cam, pose).unwrap();
    m.data_bytes().unwrap().to_vec()
}

fn write_png(path: &Path, px: &[u8], cam: &PinholeCamera) {
    let m = opencv::core::Mat::from_slice(px)
        .unwrap()
        .reshape(1, cam.height_px as i32)
        .unwrap()
        .try_clone()
        .unwrap();
    assert!(
        opencv::imgcodecs::imwrite(path.to_str().unwrap(), &m, &opencv::core::Vector::new())
            .unwrap()
    );
}

/// Starts vision with `desired`, publishes each frame of `frames` until a
/// measurement of it comes back (at most 5 s each), and returns those measurements.
fn measure(
    config: &Path,
    desired: &Path,
    cam: &PinholeCamera,
    frames: &[Vec<u8>],
    tag: &str,
) -> Vec<EpipoleMeasurement> {
    let prefix = format!("vs_epiv_{tag}_{}_", std::process::id());
    let node = vs_test_support::node(&prefix);
    let publisher = vs_test_support::publisher(open_image_frames(&node));
    let events = vs_test_support::notifier(open_frame_events(&node));
    let measurements = vs_test_support::subscriber(open_epipole_measurements(&node));
    let mut vision = Command::new(bin("vservo").as_path().with_file_name("vs-vision"))
        .arg("--config")
        .arg(config)
        .args(["--prefix", &prefix, "--desired"])
        .arg(desired)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = Vec::new();
    for (i, px) in frames.iter().enumerate() {
        let capture_ns = monotonic_ns();
        let start = Instant::now();
        let mut got = None;
        let mut next_send = Instant::now();
        while got.is_none() && start.elapsed() < Duration::from_secs(5) {
            if Instant::now() >= next_send {
                let mut slot = publisher.loan_uninit().unwrap();
                let frame = ImageFrame::init_in_place(slot.payload_mut());
                frame.header = MessageHeader::new(i as u64);
                frame.header.stamps.capture_ns = capture_ns;
                [frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px] =
                    [cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px];
                (frame.width_px, frame.height_px, frame.format) =
                    (cam.width_px, cam.height_px, PixelFormat::Gray8.into());
                frame.pixels[..px.len()].copy_from_slice(px);
                // SAFETY: init_in_place initialised the whole payload.
                unsafe { slot.assume_init() }.send().unwrap();
                events.notify().unwrap();
                next_send = Instant::now() + Duration::from_millis(100);
            }
            std::thread::sleep(Duration::from_millis(5));
            while let Some(m) = measurements.receive().unwrap() {
                if m.header.stamps.capture_ns == capture_ns {
                    got = Some(*m);
                }
            }
        }
        out.push(got.unwrap_or_else(|| panic!("{tag}: no measurement of frame {i} within 5 s")));
    }
    kill(vision.id(), "-TERM");
    assert!(vision.wait().unwrap().success());
    drop((publisher, events, measurements, node));
    remove_prefix(&prefix);
    out
}

fn method(m: &EpipoleMeasurement) -> Option<MeasurementMethod> {
    m.method.get()
}

#[test]
fn vision_reports_the_method_and_reason_of_every_non_planar_frame() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = repo().join("configs/sim-3d.toml");
    let file: vs_camera::CameraFile = vs_deployment::load(&config).unwrap();
    let cam = file.scene.camera;
    let scene = file.scene.markers.clone().expect("sim-3d has markers");
    let walls = MarkerTarget::from_scene(&scene);
    let desired = dir.path().join("desired.png");
    write_png(&desired, &gray(&walls, &cam, &DESIRED_POSE), &cam);

    let general = Pose2::new(1.2, 2.5, 2.0);
    // Only one marker left, the one nearest the image centre from `general`: fewer
    // than the two the estimators need.
    let centre_offset = |m: &vs_geometry::Marker| {
        cam.project_px(&general.camera_from_world(&m.corners[0]))
            .map_or(f64::INFINITY, |p| (p.x - cam.cx_px).hypot(p.y - cam.cy_px))
    };
    let nearest = walls
        .markers
        .iter()
        .min_by(|a, b| centre_offset(a).total_cmp(&centre_offset(b)))
        .copied()
        .unwrap();
    let one = MarkerTarget {
        markers: vec![nearest],
    };
    let blank = vec![200u8; (cam.width_px * cam.height_px) as usize];
    let turned = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2 + 0.15);
    let frames = [
        gray(&walls, &cam, &general),
        gray(&walls, &cam, &turned),
        gray(&one, &cam, &general),
        blank,
    ];
    // Unrelated views, not a sequence: vision's heading-continuity check would flag
    // the turned view's jump from the general one, so it is off here.
    let unrelated = dir.path().join("sim-3d-stills.toml");
    std::fs::write(
        &unrelated,
        format!(
            "extends = {:?}\n\n[vision.heading_continuity]\nenabled = false\n",
            config.display().to_string()
        ),
    )
    .unwrap();
    let config = unrelated;
    let m = measure(&config, &desired, &cam, &frames, "walls");
    // A baseline and two depths: F.
    assert_eq!(m[0].status, MeasurementStatus::Valid);
    assert_eq!(method(&m[0]), Some(MeasurementMethod::Fundamental));
    assert!(m[0].epipoles_defined.is_true());
    let truth = vs_geometry::epipoles::by_projection(&general, cam.focal_length_m).unwrap();
    let bearing = |e: f64| (e / cam.focal_length_m).atan().to_degrees();
    let (da, dd) = (
        bearing(m[0].e_au_m) - bearing(truth.e_au_m),
        bearing(m[0].e_du_m) - bearing(truth.e_du_m),
    );
    eprintln!(
        "general view: {} inliers, rms {:.3} px, epipole bearings off by {da:.3} and {dd:.3} deg",
        m[0].inliers, m[0].residual_px
    );
    assert!(da.abs() < 2.0 && dd.abs() < 2.0, "{da} {dd}");
    // No baseline: a rotation, no epipoles, the heading still measured.
    assert_eq!(m[1].status, MeasurementStatus::Valid);
    assert_eq!(method(&m[1]), Some(MeasurementMethod::PureRotation));
    assert!(m[1].epipoles_defined == false);
    assert!((m[1].heading_error_rad - turned.heading_error_rad()).abs() < 0.01);
    // Too few, and none.
    assert_eq!(m[2].status, MeasurementStatus::TooFewFeatures);
    assert_eq!(method(&m[2]), Some(MeasurementMethod::None));
    assert_eq!(m[3].status, MeasurementStatus::NoTarget);
    assert_eq!(method(&m[3]), Some(MeasurementMethod::None));

    // One wall: every point on one plane, so F is undetermined and the homography
    // measures (its decomposition gives the epipoles).
    let plane = MarkerTarget::from_scene(&MarkerScene {
        walls: scene.walls[..1].to_vec(),
    });
    let desired_plane = dir.path().join("desired_plane.png");
    write_png(&desired_plane, &gray(&plane, &cam, &DESIRED_POSE), &cam);
    let m = measure(
        &config,
        &desired_plane,
        &cam,
        &[gray(&plane, &cam, &general)],
        "plane",
    );
    assert_eq!(m[0].status, MeasurementStatus::Valid);
    assert_eq!(method(&m[0]), Some(MeasurementMethod::Homography));
    assert!(m[0].epipoles_defined.is_true());
}
