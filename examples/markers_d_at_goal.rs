//! `D / sum |p_d|^2` of the marker scene (`configs/sim-3d.toml`) on the desired axis
//! near the goal, with and without the camera's noise: where the step-3 error's zero
//! lies for the markers path. `BLUR=SIGMA_PX` overrides the camera's blur.
//!
//! `cargo run --release --example markers_d_at_goal [-- CONFIG]`

use opencv::prelude::*;
use vs_camera::CameraFile;
use vs_estimators::epipolar_measurement::EpipolarConfig;
use vs_features::epipolar_frame::EpipolarFrames;
use vs_geometry::{FeatureError, FeatureNorm};
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::SimView;

fn image(
    v: &SimView,
    pose: &Pose2,
    blur: f64,
    noise: Option<&mut PixelNoise>,
) -> opencv::core::Mat {
    let (w, h) = v.size_px();
    let mut px = vec![0u8; w * h];
    v.render_gray(pose, &mut px).expect("render");
    if blur > 0.0 {
        vs_imaging::sensor::blur_gray(&mut px, w, h, blur).expect("blur");
    }
    if let Some(n) = noise {
        n.apply(&mut px);
    }
    opencv::core::Mat::from_slice(&px)
        .and_then(|m| m.reshape(1, h as i32).and_then(|r| r.try_clone()))
        .expect("image")
}

fn main() {
    let config = std::env::args()
        .nth(1)
        .unwrap_or("configs/sim-3d.toml".into());
    let file: CameraFile = vs_deployment::load(std::path::Path::new(&config)).expect("config");
    let blur = std::env::var("BLUR")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(file.section.blur_sigma_px);
    let s = &file.scene;
    let view = SimView::new(s.camera, s.target, s.markers.as_ref(), s.photos.as_ref()).unwrap();
    let cfg = EpipolarConfig {
        focal_length_m: s.camera.focal_length_m,
        ..EpipolarConfig::default()
    };
    let mut frames = EpipolarFrames::markers(
        CameraCalibration::ideal(&s.camera),
        &image(&view, &DESIRED_POSE, blur, None),
        cfg,
    )
    .expect("desired markers");
    let mut noise = PixelNoise::new(file.section.noise_std_gray.max(1.0), 3);
    println!("| y (cm) | D/sum, no noise | D/sum, noise: mean of 20 | points |\n|---|---|---|---|");
    for y_cm in [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0] {
        let pose = Pose2::new(0.0, y_cm / 100.0, std::f64::consts::FRAC_PI_2);
        let ratio = |m: &vs_features::epipolar_frame::EpipolarFrame| {
            let metric = |p: &[nalgebra::Point2<f64>]| -> Vec<[f64; 2]> {
                p.iter()
                    .map(|q| s.camera.px_to_metric(q))
                    .map(|q| [q.x, q.y])
                    .collect()
            };
            let f = FeatureError::from_points(
                &metric(&m.current_px),
                &metric(&m.desired_px),
                FeatureNorm::Centred,
            )
            .expect("points");
            (f.d_m2 / f.desired_norm_sq_m2, m.current_px.len())
        };
        let clean = frames
            .process(&image(&view, &pose, blur, None))
            .map(|m| ratio(&m));
        let mut sum = 0.0;
        let mut n = 0;
        let mut pts = 0;
        for _ in 0..20 {
            if let Ok(m) = frames.process(&image(&view, &pose, blur, noise.as_mut())) {
                let (r, k) = ratio(&m);
                sum += r;
                n += 1;
                pts = k;
            }
        }
        println!(
            "| {y_cm:+.1} | {} | {:+.2e} ({n} frames) | {pts} |",
            clean.map_or("-".into(), |(r, _)| format!("{r:+.2e}")),
            sum / f64::from(n.max(1))
        );
    }
}
