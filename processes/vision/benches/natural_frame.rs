//! Per-frame latency of the natural path on the photo scenes of
//! `configs/sim-natural.toml` and `configs/sim-natural-facades.toml`: the vision
//! process's whole `natural` path (ORB matching against the desired image with the
//! ratio and mutual-best tests, the neighbourhood filter and the sub-pixel
//! refinement, the planar-motion `F` with its degeneracy tests) beside OpenCV's own
//! ORB (the same 1500 features) + brute-force
//! Hamming matching with cross-check + `findFundamentalMat` (RANSAC, 1.5 px, 0.999) on
//! the same frames, single-threaded. Frames: a simulated run from each of the Table 1
//! starts at the camera's 30 Hz, with 1 gray level of noise, then 20 frames with
//! almost nothing to match (the robot at the goal turned away from the walls, one
//! wall's edge in view). Median and p99 in ms, and their ratio to OpenCV's; then our
//! path stage by stage on the same frames.
//!
//! `cargo bench -p vs-vision --bench natural_frame`

use opencv::core::{DMatch, KeyPoint, Mat, Point2f, Vector, NORM_HAMMING};
use opencv::features2d::{BFMatcher, ORB};
use opencv::prelude::*;
use std::time::Instant;
use vs_estimators::epipolar_measurement::EpipolarMeasurer;
use vs_features::epipolar_frame::{EpipolarFrames, MIN_NATURAL_MATCHES, ORB_FEATURES};
use vs_features::natural::orb_matcher::OrbMatcher;
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::SimView;
use vs_vision::config::VisionFile;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (p(0.5), p(0.99))
}

fn gray(view: &SimView, pose: &Pose2, noise: &mut Option<PixelNoise>) -> Mat {
    view.render_gray_mat(pose, noise.as_mut()).expect("render")
}

fn orb() -> opencv::core::Ptr<ORB> {
    ORB::create(
        ORB_FEATURES,
        1.2,
        8,
        31,
        0,
        2,
        opencv::features2d::ORB_ScoreType::HARRIS_SCORE,
        31,
        20,
    )
    .expect("ORB")
}

/// OpenCV's own path: ORB, brute-force Hamming with cross-check, RANSAC `F`. The
/// number of inliers (0 when there is nothing to fit).
fn opencv_path(
    img: &Mat,
    orb: &mut opencv::core::Ptr<ORB>,
    desired_kp: &Vector<KeyPoint>,
    desired_desc: &Mat,
) -> usize {
    let mut kp = Vector::<KeyPoint>::new();
    let mut desc = Mat::default();
    orb.detect_and_compute(img, &Mat::default(), &mut kp, &mut desc, false)
        .expect("ORB");
    if kp.is_empty() {
        return 0;
    }
    let matcher = BFMatcher::new(NORM_HAMMING, true).expect("matcher");
    let mut matches = Vector::<DMatch>::new();
    matcher
        .train_match(&desc, desired_desc, &mut matches, &Mat::default())
        .expect("match");
    if matches.len() < 8 {
        return 0;
    }
    let (mut a, mut b) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
    for m in matches.iter() {
        a.push(desired_kp.get(m.train_idx as usize).expect("kp").pt());
        b.push(kp.get(m.query_idx as usize).expect("kp").pt());
    }
    let mut mask = Mat::default();
    let f = opencv::calib3d::find_fundamental_mat(
        &a,
        &b,
        opencv::calib3d::FM_RANSAC,
        1.5,
        0.999,
        1000,
        &mut mask,
    )
    .expect("findFundamentalMat");
    if f.empty() {
        0
    } else {
        opencv::core::count_non_zero(&mask).unwrap_or(0) as usize
    }
}

/// Where a frame's time goes, stage by stage, on the same frames: ORB's detection
/// alone, the putative matches (detection and the one-sweep Hamming match), their
/// refinement (neighbourhood filter and sub-pixel) and the measurement (the
/// planar-motion `F`, GRIC, the homography and pure-rotation tests). The calibration
/// is ideal, so undistortion is left out.
fn stage_breakdown(
    name: &str,
    frames: &[Mat],
    desired: &Mat,
    camera: &vs_geometry::PinholeCamera,
    cfg: vs_estimators::epipolar_measurement::EpipolarConfig,
) {
    let mut matcher = OrbMatcher::new(desired, ORB_FEATURES).expect("ORB");
    let mut measurer = EpipolarMeasurer::new(CameraCalibration::ideal(camera).k, cfg);
    let mut orb = orb();
    let mut stages: [Vec<f64>; 4] = Default::default();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    for f in frames {
        let t = Instant::now();
        let (mut kp, mut desc) = (Vector::<KeyPoint>::new(), Mat::default());
        orb.detect_and_compute(f, &Mat::default(), &mut kp, &mut desc, false)
            .expect("ORB");
        stages[0].push(ms(t));
        let t = Instant::now();
        let putative = matcher.putative(f).expect("matches");
        stages[1].push(ms(t));
        let t = Instant::now();
        let (d, c) = matcher.refined(f, &putative);
        stages[2].push(ms(t));
        let t = Instant::now();
        if d.len() >= MIN_NATURAL_MATCHES {
            let _ = std::hint::black_box(measurer.measure(&d, &c));
        }
        stages[3].push(ms(t));
    }
    println!("{name}, stage by stage:");
    println!("| stage | median (ms) | p99 (ms) |");
    println!("|---|---|---|");
    for (label, v) in [
        "ORB detection alone",
        "putative matches (detection + Hamming match)",
        "refinement (neighbourhood + sub-pixel)",
        "measurement (F, GRIC, H, rotation)",
    ]
    .iter()
    .zip(stages)
    {
        let (m, p) = stats(v);
        println!("| {label} | {m:.2} | {p:.2} |");
    }
}

fn main() {
    let _ = opencv::core::set_num_threads(1);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // The scene's photographs are named from the repository's root.
    std::env::set_current_dir(&root).expect("repository root");
    let mut summary = Vec::new();
    for name in ["sim-natural", "sim-natural-facades"] {
        let config = root.join(format!("configs/{name}.toml"));
        let file: VisionFile = vs_deployment::load(&config).unwrap_or_else(|e| panic!("{e}"));
        let s = &file.scene;
        let view = SimView::new(s.camera, s.target, s.markers.as_ref(), s.photos.as_ref())
            .expect("the photographs");
        let mut noise = PixelNoise::new(1.0, 5);
        let desired = gray(&view, &DESIRED_POSE, &mut None);
        let mut cv_orb = orb();
        let (mut desired_kp, mut desired_desc) = (Vector::<KeyPoint>::new(), Mat::default());
        cv_orb
            .detect_and_compute(
                &desired,
                &Mat::default(),
                &mut desired_kp,
                &mut desired_desc,
                false,
            )
            .expect("ORB");
        let mut frames = Vec::new();
        for start in [
            Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI),
            Pose2::new(1.0, 1.0, 0.3 * std::f64::consts::PI),
            Pose2::new(2.0, 4.0, 0.7 * std::f64::consts::PI),
        ] {
            let mut sc = vs_sim::Scenario::paper(vs_laws::Strategy::ThreeStep).expect("scenario");
            sc.sim.enforce_fov = false;
            let run = vs_sim::simulate(&sc, start).expect("simulated run");
            let mut next_t = 0.0;
            for sample in &run.trajectory {
                if sample.t_s + 1e-9 >= next_t {
                    frames.push(gray(&view, &sample.pose, &mut noise));
                    next_t += 1.0 / 30.0;
                }
            }
        }
        let along = frames.len();
        // Almost nothing to match: turned away at the goal, one wall's edge in view.
        for k in 0..20 {
            let turned = Pose2::new(0.0, 0.0, -0.5 * std::f64::consts::PI + 0.12 * f64::from(k));
            frames.push(gray(&view, &turned, &mut noise));
        }
        let mut measurer = EpipolarFrames::natural(
            CameraCalibration::ideal(&s.camera),
            &desired,
            file.section.epipolar_config(s),
        )
        .expect("the desired image has features");
        let (mut ours, mut theirs) = (Vec::new(), Vec::new());
        let mut outcomes = std::collections::BTreeMap::<String, usize>::new();
        for f in &frames {
            let t0 = Instant::now();
            let out = measurer.process(f);
            ours.push(t0.elapsed().as_secs_f64() * 1e3);
            let t0 = Instant::now();
            std::hint::black_box(opencv_path(f, &mut cv_orb, &desired_kp, &desired_desc));
            theirs.push(t0.elapsed().as_secs_f64() * 1e3);
            let key = match out {
                Ok(m) => format!("{:?}", m.epipolar.model),
                Err(e) => e.to_string().split(':').next().unwrap_or("").to_string(),
            };
            *outcomes.entry(key).or_default() += 1;
        }
        stage_breakdown(
            name,
            &frames,
            &desired,
            &s.camera,
            file.section.epipolar_config(s),
        );
        let (o50, o99) = stats(ours);
        let (c50, c99) = stats(theirs);
        println!(
            "{name}: {} frames ({along} along three runs at 30 Hz, 20 with almost nothing to match); outcomes {outcomes:?}",
            frames.len()
        );
        summary.push((name, o50, o99, c50, c99));
    }
    println!("| scene | ours median (ms) | ours p99 (ms) | OpenCV ORB+BF+findFundamentalMat median (ms) | p99 (ms) | ratio median | ratio p99 |");
    println!("|---|---|---|---|---|---|---|");
    for (name, o50, o99, c50, c99) in summary {
        println!(
            "| {name} | {o50:.2} | {o99:.2} | {c50:.2} | {c99:.2} | {:.2} | {:.2} |",
            o50 / c50,
            o99 / c99
        );
    }
}
