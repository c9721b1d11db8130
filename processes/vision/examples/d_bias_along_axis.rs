//! Where step 3's `D` puts the goal: renders the default scene with 1 gray level of
//! noise along a braking approach on the goal axis (from 0.6 m to `YEND`), then 30
//! frames at rest, and prints the distance `D` gives (`(1 - 1/sqrt(1 + D/S)) Z`)
//! against the true one, and the mean error at rest.
//!
//! `X`, `TH` (degrees): a lateral offset and a heading error of the whole approach;
//! `DIRECT=1`: [`vs_features::direct_alignment`]; `TRACK=0`: no corner tracking;
//! `BLUR`: blur both images by this sigma, px; `NOISE`: gray levels.
//!
//! `X=0.04 YEND=0 cargo run --release -p vs-vision --example d_bias_along_axis`
use opencv::prelude::*;
use vs_deployment::SceneConfig;
use vs_features::board::chessboard::BoardSize;
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::Renderer;

fn image(
    r: &Renderer,
    pose: &Pose2,
    noise: Option<&mut vs_imaging::sensor::PixelNoise>,
) -> opencv::core::Mat {
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(pose, &mut px);
    if let Some(n) = noise {
        n.apply(&mut px);
    }
    let blur: f64 = std::env::var("BLUR")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    if blur > 0.0 {
        vs_imaging::sensor::blur_gray(&mut px, w, h, blur).unwrap();
    }
    opencv::core::Mat::from_slice(&px)
        .unwrap()
        .reshape(1, h as i32)
        .unwrap()
        .try_clone()
        .unwrap()
}

fn main() {
    let s = SceneConfig::default();
    let r = Renderer::new(s.camera, s.target);
    let c = s.camera;
    let cal = CameraCalibration::ideal(&c);
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    let tracking: f64 = std::env::var("TRACK")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    let noise_std: f64 = std::env::var("NOISE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    let cfg = FrameConfig {
        detection_downscale: 1,
        tracking_rms_px: tracking,
        direct_alignment: std::env::var("DIRECT").is_ok_and(|v| v == "1"),
        ..FrameConfig::default()
    };
    let xo: f64 = std::env::var("X")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    let tho: f64 = std::env::var("TH")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(0.0)
        .to_radians();
    let mut fp = FrameProcessor::new(cal, board, &image(&r, &DESIRED_POSE, None), cfg).unwrap();
    let desired = fp.desired_corners_px();
    let mut noise = vs_imaging::sensor::PixelNoise::new(noise_std, 7);
    let z = s.target.centre_m[1];
    // approach: y from 0.6 down to y_end, braking (v = -sqrt(2 a y) capped 1 m/s), 30 fps
    let y_end: f64 = std::env::var("YEND")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    let mut y: f64 = 0.6;
    let mut poses = vec![];
    while y > y_end + 1e-4 {
        poses.push(y);
        let v = (2.0 * 1.6 * (y - y_end)).sqrt().clamp(0.01, 1.0);
        y -= v / 30.0;
    }
    for _ in 0..30 {
        poses.push(y_end);
    }
    let mut sum = 0.0;
    let mut n = 0;
    for (k, y) in poses.iter().enumerate() {
        let m = fp.process(&image(
            &r,
            &Pose2::new(xo, *y, std::f64::consts::FRAC_PI_2 + tho),
            noise.as_mut(),
        ));
        let Ok(m) = m else {
            println!("{k} no measurement");
            continue;
        };
        let w = vs_vision::measurement_message::to_wire(
            vs_ipc_types::MessageHeader::new(0),
            &m,
            &desired,
            &c,
            vs_geometry::FeatureNorm::Centred,
        );
        let ratio = 1.0 - 1.0 / (1.0 + w.d_m2 / w.desired_norm_sq_m2).sqrt();
        let est = ratio * z;
        if k + 30 >= poses.len() {
            sum += est - y;
            n += 1;
        }
        if k % 3 == 0 || k + 30 >= poses.len() && k % 5 == 0 {
            println!(
                "{k:3} y {:7.2} cm  est {:7.2} cm  err {:+6.2} cm",
                y * 100.0,
                est * 100.0,
                (est - y) * 100.0
            );
        }
    }
    println!("mean error at rest: {:+.2} cm", sum / n as f64 * 100.0);
}
