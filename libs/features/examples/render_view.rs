//! Renders the default scene's target from a pose to a PNG (for looking at what the
//! simulated camera sees).
//!
//! `cargo run --release -p vs-features --example render_view -- X Y THETA_OVER_PI OUT.png`

use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use vs_deployment::SceneConfig;
use vs_geometry::Pose2;
use vs_imaging::Renderer;

fn main() -> opencv::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let nums: Vec<f64> = args.iter().take(3).filter_map(|a| a.parse().ok()).collect();
    let (Some(out), [x, y, t]) = (args.get(3), nums.as_slice()) else {
        eprintln!("usage: render_view X Y THETA_OVER_PI OUT.png");
        std::process::exit(2);
    };
    let s = SceneConfig::default();
    let r = Renderer::new(s.camera, s.target);
    let (w, h) = r.size_px();
    let mut px = vec![0u8; w * h];
    r.render_gray(&Pose2::new(*x, *y, t * std::f64::consts::PI), &mut px);
    let m = Mat::from_slice(&px)?.reshape(1, h as i32)?.try_clone()?;
    opencv::imgcodecs::imwrite(out, &m, &Vector::new())?;
    Ok(())
}
