//! Renders the non-planar marker target from a pose to a PNG, for inspection.
//!
//! `cargo run --release -p vs-features --example render_markers -- X Y THETA_OVER_PI OUT.png`

use vs_features::markers::detection::detect;
use vs_geometry::{PinholeCamera, Pose2};
use vs_imaging::marker_render::MarkerTarget;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: f64| a.get(i).and_then(|v| v.parse().ok()).unwrap_or(d);
    let pose = Pose2::new(num(0, 0.0), num(1, 0.0), num(2, 0.5) * std::f64::consts::PI);
    let out = a.get(3).cloned().unwrap_or_else(|| "markers.png".into());
    let cam = PinholeCamera::paper_kinect();
    let img = MarkerTarget::three_walls(4.0).render(&cam, &pose)?;
    let found = detect(&img)?;
    let mut ids: Vec<_> = found.keys().copied().collect();
    ids.sort_unstable();
    println!("detected markers {ids:?}");
    opencv::imgcodecs::imwrite(&out, &img, &opencv::core::Vector::new())?;
    Ok(())
}
