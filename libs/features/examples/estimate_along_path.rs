//! Renders the default scene from poses of a simulated three-step run and compares the
//! per-frame pipeline's epipoles and heading with the true ones: how good the
//! measurements fed to the pipeline's controller are, pose by pose.
//!
//! `cargo run --release -p vs-features --example estimate_along_path -- [X Y THETA_OVER_PI]`

use opencv::prelude::*;
use vs_deployment::SceneConfig;
use vs_features::board::chessboard::BoardSize;
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_geometry::{epipoles, Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::Renderer;

fn image(r: &Renderer, pose: &Pose2) -> opencv::core::Mat {
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(pose, &mut px);
    opencv::core::Mat::from_slice(&px)
        .unwrap()
        .reshape(1, h as i32)
        .unwrap()
        .try_clone()
        .unwrap()
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let s = SceneConfig::default();
    let start = match args.as_slice() {
        [x, y, t] => Pose2::new(*x, *y, t * std::f64::consts::PI),
        _ => s.initial_pose.pose(),
    };
    let mut sc = vs_sim::Scenario::paper(vs_laws::Strategy::ThreeStep).unwrap();
    sc.scene = s.target.scene();
    sc.control.step3.g_t = 3000.0;
    let run = vs_sim::simulate(&sc, start).unwrap();
    let r = Renderer::new(s.camera, s.target);
    let c = s.camera;
    let cal = CameraCalibration::ideal(&c);
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    let planar = std::env::var("PLANAR").map_or(true, |v| v != "0");
    let cfg = FrameConfig {
        detection_downscale: 1,
        tracking_rms_px: 0.0,
        planar_motion: planar,
        direct_alignment: std::env::var("DIRECT").is_ok_and(|v| v == "1"),
        known_normal: std::env::var("KNOWN_NORMAL").is_ok_and(|v| v == "1"),
        ..FrameConfig::default()
    };
    let mut fp = FrameProcessor::new(cal, board, &image(&r, &DESIRED_POSE), cfg).unwrap();
    println!("planar-motion fit: {planar} (PLANAR=0 for the general decomposition); direct alignment: DIRECT=1; known-normal decomposition: KNOWN_NORMAL=1");
    println!(
        "| t (s) | phase | pose | e_au true / est | e_du true / est | heading true / est (deg) |"
    );
    println!("|---|---|---|---|---|---|");
    let (mut worst_heading, mut worst_e_du) = (0f64, 0f64);
    let every = (run.trajectory.len() / 40).max(1);
    for sample in run.trajectory.iter().step_by(every) {
        let p = sample.pose;
        let truth = epipoles::closed_form(&p, c.focal_length_m).ok();
        let est = fp.process(&image(&r, &p));
        let fmt = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:+.5}"));
        match est {
            Ok(m) => {
                worst_heading = worst_heading.max(
                    (m.heading_error_rad - p.heading_error_rad())
                        .abs()
                        .to_degrees(),
                );
                if let (Some(t), Some(e)) = (truth, m.e_du_m) {
                    if p.y_m > 1.0 {
                        worst_e_du = worst_e_du.max((e - t.e_du_m).abs());
                    }
                }
                println!(
                "| {:.1} | {:?} | ({:.2}, {:.2}, {:.1}) | {} / {} | {} / {} | {:+.2} / {:+.2} |",
                sample.t_s,
                sample.phase,
                p.x_m,
                p.y_m,
                p.theta_rad.to_degrees(),
                fmt(truth.map(|t| t.e_au_m)),
                fmt(m.e_au_m),
                fmt(truth.map(|t| t.e_du_m)),
                fmt(m.e_du_m),
                p.heading_error_rad().to_degrees(),
                m.heading_error_rad.to_degrees()
            )
            }
            Err(e) => println!(
                "| {:.1} | {:?} | ({:.2}, {:.2}, {:.1}) | {e} | | |",
                sample.t_s,
                sample.phase,
                p.x_m,
                p.y_m,
                p.theta_rad.to_degrees()
            ),
        }
    }
    println!("worst heading error {worst_heading:.2} deg; worst e_du error {worst_e_du:.2e} m (where y > 1 m)");
}
