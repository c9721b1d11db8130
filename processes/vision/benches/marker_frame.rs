//! Per-frame latency on the non-planar marker target of `configs/sim-3d.toml`: the
//! vision process's whole `markers` path (detection, id matching, the planar-motion
//! `F` with its degeneracy tests, or the pure rotation) beside OpenCV's own ArUco
//! detection (`detectMarkers`, default parameters) of the same frames,
//! single-threaded. Frames: views along a path from the Table 1 start (2, 1, 0.3 pi)
//! through step 2's end to the goal, and turned at the goal, with the camera's 1 gray
//! level of noise, plus
//! frames with nothing to match (an empty wall) and with one marker. Median and p99
//! in ms, and their ratio to OpenCV's detection.
//!
//! `cargo bench -p vs-vision --bench marker_frame`

use opencv::core::{Mat, Ptr, Vector};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use std::time::Instant;
use vs_features::epipolar_frame::EpipolarFrames;
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::marker_render::MarkerTarget;
use vs_vision::config::VisionFile;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (p(0.5), p(0.99))
}

fn noisy(m: &Mat, rng: &mut rand_chacha::ChaCha8Rng) -> Mat {
    let mut bytes = m.data_bytes().expect("8-bit").to_vec();
    for b in &mut bytes {
        // Uniform on [-1.7, 1.7]: a standard deviation of 1 gray level.
        *b = (f64::from(*b) + rng.random_range(-1.7..1.7))
            .round()
            .clamp(0.0, 255.0) as u8;
    }
    Mat::from_slice(&bytes)
        .and_then(|f| f.reshape(1, m.rows()).and_then(|r| r.try_clone()))
        .expect("frame")
}

fn opencv_detect(img: &Mat, dict: &Ptr<opencv::aruco::Dictionary>) -> usize {
    let params = opencv::aruco::DetectorParameters::create().expect("parameters");
    let mut corners = Vector::<Vector<opencv::core::Point2f>>::new();
    let mut ids = Vector::<i32>::new();
    let mut rejected = Vector::<Vector<opencv::core::Point2f>>::new();
    opencv::aruco::detect_markers(img, dict, &mut corners, &mut ids, &params, &mut rejected)
        .expect("detect");
    ids.len()
}

fn main() {
    let _ = opencv::core::set_num_threads(1);
    let config = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sim-3d.toml");
    let file: VisionFile = vs_deployment::load(&config).unwrap_or_else(|e| panic!("{e}"));
    let cam = file.scene.camera;
    let target = MarkerTarget::from_scene(file.scene.markers.as_ref().expect("markers"));
    let desired = target.render(&cam, &DESIRED_POSE).expect("render");
    let mut frames_of = EpipolarFrames::markers(
        CameraCalibration::ideal(&cam),
        &desired,
        file.section.epipolar_config(&file.scene),
    )
    .expect("desired markers");
    // Poses along the run: start, step 2's end, the goal (linear in between).
    let way = [
        Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI),
        Pose2::new(2.0, 1.0, 0.5 * std::f64::consts::PI),
        Pose2::new(0.2, 4.6, 2.3),
        Pose2::new(0.0, 4.8, 0.5 * std::f64::consts::PI),
        DESIRED_POSE,
    ];
    let mut poses = Vec::new();
    for w in way.windows(2) {
        for k in 0..30 {
            let s = f64::from(k) / 30.0;
            poses.push(Pose2::new(
                w[0].x_m + s * (w[1].x_m - w[0].x_m),
                w[0].y_m + s * (w[1].y_m - w[0].y_m),
                w[0].theta_rad + s * (w[1].theta_rad - w[0].theta_rad),
            ));
        }
    }
    // At the goal, turned: no baseline.
    for k in 0..10 {
        poses.push(Pose2::new(
            0.0,
            0.0,
            0.5 * std::f64::consts::PI + 0.01 * f64::from(k),
        ));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut frames: Vec<Mat> = poses
        .iter()
        .map(|p| noisy(&target.render(&cam, p).expect("render"), &mut rng))
        .collect();
    let empty = MarkerTarget { markers: vec![] };
    // The marker nearest the desired image's centre (seen there, not occluded).
    let offset = |m: &vs_geometry::Marker| {
        cam.project_px(&DESIRED_POSE.camera_from_world(&m.corners[0]))
            .map_or(f64::INFINITY, |p| (p.x - cam.cx_px).hypot(p.y - cam.cy_px))
    };
    let nearest = target
        .markers
        .iter()
        .min_by(|a, b| offset(a).total_cmp(&offset(b)))
        .copied()
        .expect("markers");
    let one = MarkerTarget {
        markers: vec![nearest],
    };
    for _ in 0..20 {
        frames.push(noisy(
            &empty.render(&cam, &DESIRED_POSE).expect("render"),
            &mut rng,
        ));
        frames.push(noisy(
            &one.render(&cam, &DESIRED_POSE).expect("render"),
            &mut rng,
        ));
    }
    let dict = opencv::aruco::get_predefined_dictionary(
        opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50,
    )
    .expect("dictionary");
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    let mut outcomes = std::collections::BTreeMap::<String, usize>::new();
    for _round in 0..5 {
        for f in &frames {
            let t0 = Instant::now();
            let out = frames_of.process(f);
            ours.push(t0.elapsed().as_secs_f64() * 1e3);
            let t0 = Instant::now();
            std::hint::black_box(opencv_detect(f, &dict));
            theirs.push(t0.elapsed().as_secs_f64() * 1e3);
            let key = match out {
                Ok(m) => format!("{:?}", m.epipolar.model),
                Err(e) => e.to_string().split(':').next().unwrap_or("").to_string(),
            };
            *outcomes.entry(key).or_default() += 1;
        }
    }
    let (o50, o99) = stats(ours);
    let (c50, c99) = stats(theirs);
    println!("{} frames x 5 rounds ({} along the path, 20 empty, 20 with one marker); outcomes {outcomes:?}", frames.len(), poses.len());
    println!("| per frame | median (ms) | p99 (ms) |\n|---|---|---|");
    println!("| ours: the whole markers path | {o50:.2} | {o99:.2} |");
    println!("| OpenCV detectMarkers alone | {c50:.2} | {c99:.2} |");
    println!(
        "ratio ours / OpenCV detection: median {:.2}, p99 {:.2}",
        o50 / c50,
        o99 / c99
    );
}
