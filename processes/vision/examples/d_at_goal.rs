//! Step 3's measured `D` at the goal position for headings a little off: how the
//! corners' sub-pixel errors, which cancel when the current image equals the desired
//! one, show in `D` once they do not.
//!
//! `cargo run --release -p vs-vision --example d_at_goal`

use opencv::prelude::*;
use vs_deployment::SceneConfig;
use vs_features::board::chessboard::BoardSize;
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::Renderer;

fn image(r: &Renderer, pose: &Pose2) -> opencv::core::Mat {
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(pose, &mut px);
    opencv::core::Mat::from_slice(&px)
        .expect("mat")
        .reshape(1, h as i32)
        .expect("reshape")
        .try_clone()
        .expect("clone")
}

fn main() {
    let s = SceneConfig::default();
    let r = Renderer::new(s.camera, s.target);
    let c = s.camera;
    let cal = CameraCalibration::ideal(&c);
    let cfg = FrameConfig {
        detection_downscale: 1,
        tracking_rms_px: 0.0,
        ..FrameConfig::default()
    };
    let board = BoardSize {
        columns: s.target.inner_columns,
        rows: s.target.inner_rows,
    };
    let mut fp =
        FrameProcessor::new(cal, board, &image(&r, &DESIRED_POSE), cfg).expect("desired view");
    let desired = fp.desired_corners_px();
    println!("| x (m) | y (m) | heading (deg) | D / sum |p_d|^2 |\n|---|---|---|---|");
    for (x, y, heading_deg) in [
        (0.0, 0.0, 90.0),
        (0.002, 0.0, 89.92),
        (0.002, 0.017, 89.92),
        (0.0, 0.017, 90.0),
    ] {
        match fp.process(&image(&r, &Pose2::new(x, y, f64::to_radians(heading_deg)))) {
            Ok(m) => {
                let w = vs_vision::measurement_message::to_wire(
                    vs_ipc_types::MessageHeader::new(0),
                    &m,
                    &desired,
                    &c,
                    vs_geometry::FeatureNorm::Centred,
                );
                println!(
                    "| {x} | {y} | {heading_deg} | {:+.2e} |",
                    w.d_m2 / w.desired_norm_sq_m2
                );
            }
            Err(e) => println!("| {x} | {y} | {heading_deg} | no measurement: {e} |"),
        }
    }
}
