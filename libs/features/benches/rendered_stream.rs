//! Per-frame latency on a smoothly moving camera: the frames the simulated camera
//! renders along a three-step run from `(2, 1, 0.3 pi)` at 30 Hz (the default scene),
//! with 1 gray level of noise, processed by the per-frame pipeline as the vision
//! process runs it (full resolution, tracking on), beside OpenCV's default
//! `findChessboardCorners` + `cornerSubPix` on the same frames. Single-threaded;
//! median, p99 and max in ms.
//!
//! `cargo bench -p vs-features --bench rendered_stream`

use opencv::core::{Mat, Point2f, Size, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use std::time::Instant;
use vs_deployment::SceneConfig;
use vs_features::board::chessboard::BoardSize;
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_geometry::DESIRED_POSE;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::Renderer;

fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (p(0.5), p(0.99), v[v.len() - 1])
}

fn main() {
    let _ = opencv::core::set_num_threads(1);
    let s = SceneConfig::default();
    let r = Renderer::new(s.camera, s.target);
    let (w, h) = r.size_px();
    // The poses of a simulated run, one per camera frame.
    let mut sc = vs_sim::Scenario::paper(vs_laws::Strategy::ThreeStep).expect("scenario");
    sc.scene = s.target.scene();
    sc.control.step3.g_t = 3000.0;
    let run = vs_sim::simulate(&sc, s.initial_pose.pose()).expect("run");
    let every = ((1.0 / 30.0) / (run.trajectory[1].t_s - run.trajectory[0].t_s))
        .round()
        .max(1.0) as usize;
    let poses: Vec<_> = run
        .trajectory
        .iter()
        .step_by(every)
        .map(|x| x.pose)
        .collect();
    let mut noise = PixelNoise::new(1.0, 7);
    let frames: Vec<Vec<u8>> = poses
        .iter()
        .map(|p| {
            let mut px = vec![0u8; 3 * w * h];
            r.render_rgb(p, &mut px);
            if let Some(n) = noise.as_mut() {
                n.apply(&mut px);
            }
            px
        })
        .collect();
    let c = s.camera;
    let cal = CameraCalibration::ideal(&c);
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    let mut desired = vec![0u8; w * h];
    r.render_gray(&DESIRED_POSE, &mut desired);
    let desired = Mat::from_slice(&desired)
        .expect("mat")
        .reshape(1, h as i32)
        .expect("reshape")
        .try_clone()
        .expect("clone");
    // Ours as configs/sim.toml runs it (the direct alignment on), and without the
    // alignment: the alignment's cost is the ratio of the two, in the same run.
    let run_ours = |direct_alignment: bool| {
        let mut ms = Vec::new();
        let mut tracked = 0;
        let mut fp = FrameProcessor::new(
            cal.clone(),
            board,
            &desired,
            FrameConfig {
                detection_downscale: 1,
                direct_alignment,
                ..FrameConfig::default()
            },
        )
        .expect("processor");
        for f in &frames {
            let t = Instant::now();
            let m = fp.process_buffer(f, w, h, 3);
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            tracked += usize::from(m.is_ok_and(|m| m.tracked));
        }
        (ms, tracked)
    };
    let (plain_ms, _) = run_ours(false);
    let (ours_ms, tracked) = run_ours(true);
    let mut cv_ms = Vec::new();
    let mut cv_found = 0;
    for f in frames.iter().step_by(4) {
        let t = Instant::now();
        let rgb = Mat::from_slice(f)
            .expect("mat")
            .reshape(3, h as i32)
            .expect("reshape")
            .try_clone()
            .expect("clone");
        let mut gray = Mat::default();
        imgproc::cvt_color(&rgb, &mut gray, imgproc::COLOR_RGB2GRAY, 0).expect("gray");
        let mut corners = Vector::<Point2f>::new();
        let found = calib3d::find_chessboard_corners(
            &gray,
            Size::new(board.columns as i32, board.rows as i32),
            &mut corners,
            calib3d::CALIB_CB_ADAPTIVE_THRESH | calib3d::CALIB_CB_NORMALIZE_IMAGE,
        )
        .expect("detect");
        if found {
            let crit = opencv::core::TermCriteria::new(3, 30, 0.01).expect("criteria");
            imgproc::corner_sub_pix(
                &gray,
                &mut corners,
                Size::new(11, 11),
                Size::new(-1, -1),
                crit,
            )
            .expect("refine");
            cv_found += 1;
        }
        cv_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (a, b) = (stats(ours_ms.clone()), stats(cv_ms.clone()));
    let p = stats(plain_ms.clone());
    println!(
        "{} rendered frames along a run, {tracked} tracked",
        frames.len()
    );
    println!("| pipeline | median | p99 | max |\n|---|---|---|---|");
    println!("| ours as configs/sim.toml (full-resolution detection, tracking, direct alignment, homography) | {:.2} ms | {:.2} ms | {:.2} ms |", a.0, a.1, a.2);
    println!(
        "| ours without the direct alignment | {:.2} ms | {:.2} ms | {:.2} ms |",
        p.0, p.1, p.2
    );
    println!(
        "| ratio, with / without the alignment | {:.2} | {:.2} | {:.2} |",
        a.0 / p.0,
        a.1 / p.1,
        a.2 / p.2
    );
    println!("| OpenCV default detection + cornerSubPix (every 4th frame, {cv_found} of {} found) | {:.2} ms | {:.2} ms | {:.2} ms |", cv_ms.len(), b.0, b.1, b.2);
}
