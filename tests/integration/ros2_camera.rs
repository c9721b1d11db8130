//! The ROS 2 camera (`[camera] backend = "ros2"`) fed by a publisher that this
//! project did not write: Eclipse Cyclone DDS (`tests/peers/cyclonedds_peer.py`)
//! publishing the real images of `data/stereo-chessboard` as `CompressedImage` (the
//! JPEG files' own bytes) and as `Image` (their pixels, `mono8`), with a
//! `CameraInfo` of the rig's calibration. Vision measures each exactly as it
//! measures the same image from the `file` backend. Bad input is named once and
//! never stops the camera.

use opencv::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vs_imaging::calibration::{read_camera, CameraCalibration};
use vs_ipc_types::services::{open_epipole_measurements, open_image_frames};
use vs_ipc_types::{EpipoleMeasurement, MeasurementStatus};
use vs_test_support::*;

/// The real images the peer publishes (the first is the goal view).
const FILES: [&str; 3] = ["left02.jpg", "left05.jpg", "left09.jpg"];

/// A deployment of the rig's camera and board, with `camera` as `[camera]`. Vision
/// detects the board afresh in every frame (no tracking from the previous one), so
/// that a measurement depends on its frame alone and the two backends, which send
/// the images in different sequences, can be compared bit for bit.
fn deployment(dir: &Path, prefix: &str, camera: &str) -> PathBuf {
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    let cal = read_camera(&data.join("intrinsics.yml")).unwrap();
    let k = cal.k;
    let path = dir.join(format!("{prefix}.toml"));
    std::fs::write(
        &path,
        format!(
            "[iceoryx]\nprefix = {prefix:?}\n\n[scene]\ncamera = {{ fx_px = {}, fy_px = {}, cx_px = {}, cy_px = {}, width_px = 640, height_px = 512, focal_length_m = 0.004 }}\ncalibration_file = {:?}\ntarget = {{ inner_columns = 9, inner_rows = 6, square_m = 0.025, margin_squares = 0.5, centre_m = [0.0, 14.0, 0.0] }}\n\n{camera}\n\n[vision]\ndesired_image = {:?}\ntracking_rms_px = 0.0\n\n# Stills of a board moved by hand, not a sequence: no heading continuity to check.\n[vision.heading_continuity]\nenabled = false\n",
            k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)],
            data.join("intrinsics.yml").display().to_string(),
            data.join("left01.jpg").display().to_string(),
        ),
    )
    .unwrap();
    path
}

/// The peer's `CameraInfo` arguments for `cal`.
fn info_args(cal: &CameraCalibration) -> Vec<String> {
    let k = cal.k;
    // OpenCV's 14 coefficients, of which CameraInfo carries 5 (plumb_bob) or 8
    // (rational_polynomial); the rest must be zero.
    let used = cal
        .distortion
        .iter()
        .rposition(|v| *v != 0.0)
        .map_or(0, |i| i + 1);
    assert!(used <= 8, "CameraInfo cannot carry {:?}", cal.distortion);
    let (model, count) = if used <= 5 {
        ("plumb_bob", 5)
    } else {
        ("rational_polynomial", 8)
    };
    let d: Vec<String> = (0..count)
        .map(|i| cal.distortion.get(i).copied().unwrap_or(0.0).to_string())
        .collect();
    vec![
        "--width".into(),
        "640".into(),
        "--height".into(),
        "512".into(),
        "--fx".into(),
        k[(0, 0)].to_string(),
        "--fy".into(),
        k[(1, 1)].to_string(),
        "--cx".into(),
        k[(0, 2)].to_string(),
        "--cy".into(),
        k[(1, 2)].to_string(),
        // One argument: a list that starts with a minus sign is not an option.
        format!("--d={}", d.join(",")),
        "--distortion-model".into(),
        model.into(),
    ]
}

/// The fields of a measurement that must agree.
fn key(m: &EpipoleMeasurement) -> (MeasurementStatus, u32, [u64; 4]) {
    (
        m.status.get().unwrap(),
        m.feature_count,
        [
            m.e_au_m.to_bits(),
            m.e_du_m.to_bits(),
            m.heading_error_rad.to_bits(),
            m.d_m2.to_bits(),
        ],
    )
}

/// Runs vision and the camera of `config` (in `ns` if given) until each of `images`
/// (their decoded pixels) has been measured `at_least` times; the measurements of
/// each.
fn measure(
    ns: Option<&NetNamespace>,
    config: &Path,
    prefix: &str,
    images: &[Vec<u8>],
    at_least: usize,
) -> Vec<Vec<(MeasurementStatus, u32, [u64; 4])>> {
    let node = vs_test_support::node(prefix);
    let measurements = vs_test_support::subscriber(open_epipole_measurements(&node));
    let frames = vs_test_support::subscriber(open_image_frames(&node));
    let spawn = |name: &str| {
        let mut c = match ns {
            Some(ns) => ns.command(bin(name)),
            None => Command::new(bin(name)),
        };
        ChildGuard(
            c.arg("--config")
                .arg(config)
                .stdout(Stdio::null())
                .stderr(Stdio::inherit())
                .spawn()
                .unwrap(),
        )
    };
    let vision = spawn("vs-vision");
    let camera = spawn("vs-camera");
    let mut frame_image: HashMap<u64, usize> = HashMap::new();
    let mut pending: Vec<EpipoleMeasurement> = vec![];
    let mut out = vec![vec![]; images.len()];
    let until = Instant::now() + Duration::from_secs(120);
    while out.iter().any(|m| m.len() < at_least) {
        assert!(
            Instant::now() < until,
            "watchdog: measured {:?}",
            out.iter().map(Vec::len).collect::<Vec<_>>()
        );
        while let Some(f) = frames.receive().unwrap() {
            let pixels = &f.pixels[..f.used_bytes()];
            let i = images
                .iter()
                .position(|im| im[..] == *pixels)
                .unwrap_or_else(|| panic!("frame {} is none of the images", f.header.sequence));
            frame_image.insert(f.header.stamps.capture_ns, i);
        }
        while let Some(m) = measurements.receive().unwrap() {
            if m.status != MeasurementStatus::NoFrame {
                pending.push(*m);
            }
        }
        pending.retain(|m| match frame_image.get(&m.header.stamps.capture_ns) {
            Some(&i) => {
                out[i].push(key(m));
                false
            }
            None => true,
        });
        std::thread::sleep(Duration::from_millis(1));
    }
    drop((camera, vision, frames, measurements, node));
    remove_prefix(prefix);
    out
}

/// The same real frames through Cyclone DDS, compressed and raw, give vision's
/// measurement of them from the `file` backend, bit for bit.
#[test]
fn real_frames_from_a_cyclone_dds_camera_measure_as_from_the_file_backend() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_camera::real_frames";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    let cal = read_camera(&data.join("intrinsics.yml")).unwrap();
    let work = tempfile::tempdir().unwrap();
    // The images as the file backend decodes them (gray JPEGs stay gray).
    let mut images = vec![];
    let folder = work.path().join("frames");
    std::fs::create_dir(&folder).unwrap();
    for (i, name) in FILES.iter().enumerate() {
        let path = data.join(name);
        std::fs::copy(&path, folder.join(format!("{i}-{name}"))).unwrap();
        let m = opencv::imgcodecs::imread(&path, opencv::imgcodecs::IMREAD_UNCHANGED).unwrap();
        assert_eq!(m.channels(), 1, "the rig's images are gray");
        let raw = work.path().join(format!("{name}.mono8"));
        std::fs::write(&raw, m.data_bytes().unwrap()).unwrap();
        images.push(m.data_bytes().unwrap().to_vec());
    }
    let pid = std::process::id();
    let file_prefix = format!("vs_r2cam_file_{pid}_");
    let file_cfg = deployment(work.path(), &file_prefix, &format!("[camera]\nbackend = \"file\"\n\n[camera.file]\npath = {:?}\npace = \"fastest\"\nat_end = \"loop\"\n", folder.join("*.jpg").display().to_string()));
    let reference = measure(None, &file_cfg, &file_prefix, &images, 1);
    for (i, m) in reference.iter().enumerate() {
        eprintln!("file backend, {}: {:?}", FILES[i], m[0]);
        assert_eq!(m[0].0, MeasurementStatus::Valid, "{}", FILES[i]);
    }
    for transport in ["compressed", "raw"] {
        let prefix = format!("vs_r2cam_{transport}_{pid}_");
        let cfg = deployment(
            work.path(),
            &prefix,
            &format!("[camera]\nbackend = \"ros2\"\n\n[camera.ros2]\ntransport = {transport:?}\n"),
        );
        let mut args: Vec<String> = vec![
            "camera".into(),
            "--seconds".into(),
            "120".into(),
            "--rate-hz".into(),
            "10".into(),
            "--seconds-per-file".into(),
            "1.0".into(),
        ];
        args.extend(info_args(&cal));
        if transport == "compressed" {
            args.extend(["--compressed".into(), "--format".into(), "jpeg".into()]);
            args.push("--data".into());
            args.extend(FILES.iter().map(|f| data.join(f).display().to_string()));
        } else {
            args.extend(["--encoding".into(), "mono8".into()]);
            args.push("--data".into());
            args.extend(
                FILES
                    .iter()
                    .map(|f| work.path().join(format!("{f}.mono8")).display().to_string()),
            );
        }
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let peer = Peer::start(&ns, &argv);
        let got = measure(Some(&ns), &cfg, &prefix, &images, 3);
        drop(peer);
        for (i, ms) in got.iter().enumerate() {
            let same = ms.iter().filter(|m| **m == reference[i][0]).count();
            eprintln!(
                "{transport}, {}: {} of {} measurements equal the file backend's",
                FILES[i],
                same,
                ms.len()
            );
            assert_eq!(
                same,
                ms.len(),
                "{transport}, {}: {ms:?} against {:?}",
                FILES[i],
                reference[i][0]
            );
        }
    }
}

/// `vs-camera` alone on what the peer publishes; its stderr once `expected` shows in
/// it (the camera is still running then), within 15 s.
fn camera_says(
    ns: &NetNamespace,
    work: &Path,
    name: &str,
    transport: &str,
    peer_args: &[String],
    expected: &str,
) -> String {
    let prefix = format!("vs_r2bad_{name}_{}_", std::process::id());
    let cfg = deployment(
        work,
        &prefix,
        &format!("[camera]\nbackend = \"ros2\"\n\n[camera.ros2]\ntransport = {transport:?}\n"),
    );
    let argv: Vec<&str> = peer_args.iter().map(String::as_str).collect();
    let peer = Peer::start(ns, &argv);
    let log = work.join(format!("{name}.log"));
    let mut camera = ChildGuard(
        ns.command(bin("vs-camera"))
            .arg("--config")
            .arg(&cfg)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let until = Instant::now() + Duration::from_secs(15);
    let text = loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        if text.contains(expected) {
            // Long enough for a second report, were there one.
            std::thread::sleep(Duration::from_millis(1500));
            break std::fs::read_to_string(&log).unwrap();
        }
        assert!(
            Instant::now() < until,
            "{name}: no {expected:?} from the camera: {text}"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(
        camera.child().try_wait().unwrap().is_none(),
        "{name}: the camera keeps running: {text}"
    );
    drop(camera);
    drop(peer);
    remove_prefix(&prefix);
    text
}

/// A wrong encoding, truncated image data, a `CameraInfo` with a singular `K` and
/// images of the wrong type on the topic: each is a clear error naming the topic,
/// logged once, and the camera keeps running (no crash loop).
#[test]
fn bad_input_from_ros2_is_named_once_and_never_stops_the_camera() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_camera::bad_input";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    let cal = read_camera(&data.join("intrinsics.yml")).unwrap();
    let work = tempfile::tempdir().unwrap();
    let short = work.path().join("short.raw");
    std::fs::write(&short, vec![128u8; 640 * 100]).unwrap();
    let full = work.path().join("full.raw");
    std::fs::write(&full, vec![128u8; 640 * 512]).unwrap();
    let jpeg = data.join("left02.jpg").display().to_string();
    let base = |extra: &[&str]| {
        let mut a: Vec<String> = ["camera", "--seconds", "60", "--rate-hz", "20"]
            .map(String::from)
            .to_vec();
        a.extend(info_args(&cal));
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let mut singular = base(&["--encoding", "mono8", "--data", &full.display().to_string()]);
    for k in ["--fx", "--fy"] {
        let i = singular.iter().position(|a| a == k).unwrap();
        singular[i + 1] = "0".into();
    }
    let cases: [(&str, &str, Vec<String>, &str); 4] = [
        (
            "encoding",
            "raw",
            base(&[
                "--encoding",
                "yuv422",
                "--data",
                &full.display().to_string(),
            ]),
            "encoding \"yuv422\" is not supported",
        ),
        (
            "truncated",
            "raw",
            base(&[
                "--encoding",
                "mono8",
                "--data",
                &short.display().to_string(),
            ]),
            "truncated: 64000 bytes",
        ),
        ("singular_k", "raw", singular, "K is singular"),
        (
            "wrong_type",
            "raw",
            base(&[
                "--compressed",
                "--format",
                "jpeg",
                "--topic-override",
                "/camera/image_raw",
                "--data",
                &jpeg,
            ]),
            "no sensor_msgs/Image for 3 s",
        ),
    ];
    for (name, transport, args, expected) in cases {
        let text = camera_says(&ns, work.path(), name, transport, &args, expected);
        let topic = if name == "singular_k" {
            "/camera/camera_info"
        } else {
            "/camera/image_raw"
        };
        let line = text.lines().find(|l| l.contains(expected)).unwrap();
        eprintln!("{name}: {line}");
        assert!(line.contains(topic), "{name}: the topic is named: {line}");
        assert_eq!(
            text.matches(expected).count(),
            1,
            "{name}: said once: {text}"
        );
    }
}

/// `vservo camera-info` in `ns` on `cfg`, writing `out`, waiting up to `wait_s`.
fn camera_info(ns: &NetNamespace, cfg: &Path, out: &Path, wait_s: &str) -> std::process::Output {
    ns.command(bin("vservo"))
        .args(["camera-info", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--wait-s", wait_s])
        .output()
        .unwrap()
}

/// A camera's calibration, from the `CameraInfo` that Cyclone DDS publishes, into the
/// file `[scene] calibration_file` names: it reads back as the rig's own calibration,
/// exactly. Without a publisher, with a singular `K` or a size other than the
/// deployment's, the command fails, saying why and naming the topic.
#[test]
fn a_cameras_calibration_is_taken_from_its_camera_info_into_the_file_vision_reads() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "ros2_camera::camera_info";
    let Some(ns) = peer_namespace_or_skip(test) else {
        return;
    };
    let data = vs_imaging::repo_data::stereo_chessboard_dir();
    let cal = read_camera(&data.join("intrinsics.yml")).unwrap();
    let work = tempfile::tempdir().unwrap();
    let prefix = format!("vs_r2info_{}_", std::process::id());
    // A whole deployment, which `vservo` validates: control's focal distance the scene's.
    let cfg = deployment(
        work.path(),
        &prefix,
        "[camera]\nbackend = \"ros2\"\n\n[control.law]\nfocal_length_m = 0.004\n",
    );
    let jpeg = data.join("left02.jpg").display().to_string();
    let peer_args = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut a: Vec<String> = [
            "camera",
            "--seconds",
            "60",
            "--rate-hz",
            "10",
            "--compressed",
            "--format",
            "jpeg",
        ]
        .map(String::from)
        .to_vec();
        a.extend(info_args(&cal));
        a.extend(["--data".to_string(), jpeg.clone()]);
        edit(&mut a);
        a
    };
    let set = |a: &mut Vec<String>, key: &str, value: &str| {
        let i = a.iter().position(|x| x == key).unwrap();
        a[i + 1] = value.into();
    };

    let out = work.path().join("from-camera-info.yml");
    let silent = camera_info(&ns, &cfg, &out, "2");
    let why = assert_failure(&silent, "camera-info with no camera");
    assert!(
        why.contains("no sensor_msgs/CameraInfo on /camera/camera_info within 2 s"),
        "{why}"
    );

    let args = peer_args(&|_| {});
    let peer = Peer::start(&ns, &args.iter().map(String::as_str).collect::<Vec<_>>());
    let done = camera_info(&ns, &cfg, &out, "30");
    drop(peer);
    assert_success(&done, "camera-info");
    eprintln!("{}", String::from_utf8_lossy(&done.stdout));
    let back = read_camera(&out).unwrap();
    assert_eq!(back.k, cal.k, "K, bit for bit");
    let padded = |d: &[f64], n: usize| {
        let mut d = d.to_vec();
        d.resize(n.max(d.len()), 0.0);
        d
    };
    let n = cal.distortion.len().max(back.distortion.len());
    assert_eq!(
        padded(&back.distortion, n),
        padded(&cal.distortion, n),
        "D, bit for bit"
    );
    assert!(String::from_utf8_lossy(&done.stdout).contains("calibration_file"));

    for (name, edit, expected) in [
        (
            "singular",
            Box::new(|a: &mut Vec<String>| {
                set(a, "--fx", "0");
                set(a, "--fy", "0");
            }) as Box<dyn Fn(&mut Vec<String>)>,
            "/camera/camera_info: K is singular",
        ),
        (
            "size",
            Box::new(|a: &mut Vec<String>| a.extend(["--info-width".into(), "1280".into()])),
            "/camera/camera_info calibrates 1280x512 images, the deployment's [scene] camera is 640x512",
        ),
    ] {
        let args = peer_args(&*edit);
        let peer = Peer::start(&ns, &args.iter().map(String::as_str).collect::<Vec<_>>());
        let bad = work.path().join(format!("{name}.yml"));
        let refused = camera_info(&ns, &cfg, &bad, "30");
        drop(peer);
        let why = assert_failure(&refused, name);
        eprintln!("{name}: {}", why.lines().find(|l| l.starts_with("Error")).unwrap_or_default());
        assert!(why.contains(expected), "{name}: {why}");
        assert!(!bad.exists(), "{name}: no file is written");
    }
}
