//! Renders a deployment's marker scene (`[scene] markers`) or photo scene
//! (`[scene] photos`) from the poses of a simulated three-step run at the camera's
//! 30 Hz, with the camera's noise, and measures each frame as the vision process does
//! (`[vision] target = "markers"`, or `"natural"` on photographs, its tracks carried
//! from frame to frame): which model each frame gets, and how far its epipoles and
//! heading are from the truth (a row per 10 frames), and which frames the vision
//! process's heading-continuity check (`[vision.heading_continuity]`, on by default)
//! flags. This is how the scene of `configs/sim-3d.toml` was chosen.
//!
//! `cargo run --release --example markers_along_path -- [CONFIG [X Y THETA_OVER_PI]]`

use std::time::Instant;
use vs_camera::CameraFile;
use vs_estimators::epipolar_measurement::{EpipolarConfig, EpipolarModel};
use vs_features::epipolar_frame::EpipolarFrames;
use vs_geometry::{epipoles, Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::SimView;
use vs_vision::heading_continuity::HeadingContinuity;

fn image(v: &SimView, pose: &Pose2, noise: Option<&mut PixelNoise>) -> opencv::core::Mat {
    v.render_gray_mat(pose, noise).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = args.first().map_or("configs/sim-3d.toml", String::as_str);
    let file: CameraFile =
        vs_deployment::load(std::path::Path::new(config)).expect("a valid deployment file");
    let s = &file.scene;
    assert!(
        s.markers.is_some() || s.photos.is_some(),
        "{config} has no [scene] markers or photos"
    );
    let nums: Vec<f64> = args.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let start = match nums.as_slice() {
        [x, y, t] => Pose2::new(*x, *y, t * std::f64::consts::PI),
        _ => s.initial_pose.pose(),
    };
    let mut sc = vs_sim::Scenario::paper(vs_laws::Strategy::ThreeStep).unwrap();
    // The trajectory only (the law's path does not depend on the scene): which
    // markers the camera keeps in view is the renderer's and the detector's business.
    sc.sim.enforce_fov = false;
    let run = vs_sim::simulate(&sc, start).unwrap();
    println!(
        "simulated run from {start:?}: {:?} after {:.1} s",
        run.summary.outcome, run.summary.time_s
    );
    let view = SimView::new(s.camera, s.target, s.markers.as_ref(), s.photos.as_ref()).unwrap();
    let cfg = EpipolarConfig {
        focal_length_m: s.camera.focal_length_m,
        ..EpipolarConfig::default()
    };
    let desired = image(&view, &DESIRED_POSE, None);
    let cal = CameraCalibration::ideal(&s.camera);
    let mut frames = if s.photos.is_some() {
        EpipolarFrames::natural(cal, &desired, cfg)
    } else {
        EpipolarFrames::markers(cal, &desired, cfg)
    }
    .expect("the desired image shows the target");
    let mut noise = PixelNoise::new(file.section.noise_std_gray, 1);
    let vision: vs_vision::config::VisionFile =
        vs_deployment::load(std::path::Path::new(config)).expect("a valid deployment file");
    let mut gate = HeadingContinuity::new(vision.section.heading_continuity);
    let (mut flagged_step2, mut worst_believed) = (0usize, [0f64; 3]);
    let bearing = |e: f64| (e / s.camera.focal_length_m).atan().to_degrees();
    println!("| t (s) | phase | pose | points | model | e_au err (deg) | e_du err (deg) | heading err (deg) |");
    println!("|---|---|---|---|---|---|---|---|");
    let (mut step2, mut step2_f) = (0, 0);
    let mut worst = [0f64; 3];
    let mut ms = Vec::new();
    let mut next_t = 0.0;
    let mut shown = 0usize;
    for sample in &run.trajectory {
        if sample.t_s + 1e-9 < next_t {
            continue;
        }
        next_t += 1.0 / 30.0;
        shown += 1;
        let print = shown % 10 == 1;
        let p = sample.pose;
        let img = image(&view, &p, noise.as_mut());
        let t0 = Instant::now();
        let out = frames.process(&img);
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        let in_step2 = format!("{:?}", sample.phase) == "ZeroEpipoles";
        let truth = epipoles::by_projection(&p, s.camera.focal_length_m).ok();
        match out {
            Ok(m) => {
                let e = &m.epipolar;
                if in_step2 {
                    step2 += 1;
                    step2_f += usize::from(e.model == EpipolarModel::Fundamental);
                }
                let err = |est: Option<f64>, t: Option<f64>| match (est, t) {
                    (Some(a), Some(b)) => Some(bearing(a) - bearing(b)),
                    _ => None,
                };
                let ea = err(e.e_au_m, truth.map(|t| t.e_au_m));
                let ed = err(e.e_du_m, truth.map(|t| t.e_du_m));
                let eh = (e.heading_error_rad - p.heading_error_rad()).to_degrees();
                let believed = gate.admit((sample.t_s * 1e9) as u64, e.heading_error_rad);
                if !believed {
                    flagged_step2 += usize::from(in_step2);
                    eprintln!(
                        "flagged: t {:.2} s, {:?}, {:?}, heading {:+.3} deg, truth {:+.3} deg",
                        sample.t_s,
                        sample.phase,
                        e.model,
                        e.heading_error_rad.to_degrees(),
                        p.heading_error_rad().to_degrees()
                    );
                }
                if in_step2 && e.model == EpipolarModel::Fundamental {
                    for (w, v) in worst.iter_mut().zip([ea, ed, Some(eh)]) {
                        *w = w.max(v.unwrap_or(0.0).abs());
                    }
                    if believed {
                        for (w, v) in worst_believed.iter_mut().zip([ea, ed, Some(eh)]) {
                            *w = w.max(v.unwrap_or(0.0).abs());
                        }
                    }
                }
                let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:+.3}"));
                if !print {
                    continue;
                }
                println!(
                    "| {:.1} | {:?} | ({:.2}, {:.2}, {:.1}) | {} | {:?} | {} | {} | {eh:+.3} |",
                    sample.t_s,
                    sample.phase,
                    p.x_m,
                    p.y_m,
                    p.theta_rad.to_degrees(),
                    m.current_px.len(),
                    e.model,
                    f(ea),
                    f(ed)
                );
            }
            Err(reason) => {
                step2 += usize::from(in_step2);
                if !print {
                    continue;
                }
                println!(
                    "| {:.1} | {:?} | ({:.2}, {:.2}, {:.1}) | - | {reason} | | | |",
                    sample.t_s,
                    sample.phase,
                    p.x_m,
                    p.y_m,
                    p.theta_rad.to_degrees()
                );
            }
        }
    }
    ms.sort_by(f64::total_cmp);
    println!(
        "step 2: {step2_f} of {step2} frames through F; worst there (e_au, e_du, heading) {worst:.3?} deg; per frame median {:.2} ms, max {:.2} ms",
        ms[ms.len() / 2],
        ms[ms.len() - 1]
    );
    println!(
        "heading continuity: {} frames flagged in all, {flagged_step2} in step 2; worst over step 2's believed F frames {worst_believed:.3?} deg",
        gate.flagged_total()
    );
}
