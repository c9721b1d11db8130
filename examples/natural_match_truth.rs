//! How far the natural path's matches are from the scene's geometry: renders a
//! deployment's photo scene (`[scene] photos`) from the goal and from one pose, matches
//! them as the vision process does (ORB, ratio and mutual-best tests, neighbourhood
//! filter, sub-pixel refinement), and for every match casts the desired pixel's ray
//! into the walls and projects the point it hits into the current view. Prints the
//! error of the match against that point, pixels, per wall (median, p90, share over
//! 2 px), before and after the refinement.
//!
//! `cargo run --release --example natural_match_truth -- CONFIG X Y THETA_OVER_PI`

use nalgebra::{Matrix3, Point2, Vector3};
use vs_camera::CameraFile;
use vs_features::natural::orb_matcher::OrbMatcher;
use vs_geometry::{Point3, Pose2, DESIRED_POSE};
use vs_imaging::sensor::PixelNoise;
use vs_imaging::SimView;

fn image(v: &SimView, pose: &Pose2, noise: Option<&mut PixelNoise>) -> opencv::core::Mat {
    v.render_gray_mat(pose, noise).unwrap()
}

/// The rotation `R` of `camera_from_world(p) = R (p - c)`.
fn rotation(pose: &Pose2) -> Matrix3<f64> {
    let c = pose.camera_centre();
    let col = |e: Vector3<f64>| pose.camera_from_world(&(c + e));
    Matrix3::from_columns(&[col(Vector3::x()), col(Vector3::y()), col(Vector3::z())])
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = args.first().expect("CONFIG X Y THETA_OVER_PI");
    let n: Vec<f64> = args[1..]
        .iter()
        .map(|a| a.parse().expect("a number"))
        .collect();
    let pose = Pose2::new(n[0], n[1], n[2] * std::f64::consts::PI);
    let file: CameraFile = vs_deployment::load(std::path::Path::new(config)).unwrap();
    let s = &file.scene;
    let photos = s.photos.as_ref().expect("a photo scene");
    let view = SimView::new(s.camera, s.target, s.markers.as_ref(), Some(photos)).unwrap();
    let desired = image(&view, &DESIRED_POSE, None);
    let mut noise = PixelNoise::new(file.section.noise_std_gray, 1);
    let current = image(&view, &pose, noise.as_mut());
    let mut m = OrbMatcher::new(&desired, vs_features::epipolar_frame::ORB_FEATURES).unwrap();
    let cam = s.camera;
    let k_inv = Matrix3::new(
        1.0 / cam.fx_px,
        0.0,
        -cam.cx_px / cam.fx_px,
        0.0,
        1.0 / cam.fy_px,
        -cam.cy_px / cam.fy_px,
        0.0,
        0.0,
        1.0,
    );
    let (r_d, c_d) = (rotation(&DESIRED_POSE), DESIRED_POSE.camera_centre());
    // The wall a desired pixel sees and the point there: the nearest hit.
    let hit = |p: &Point2<f64>| -> Option<(usize, Point3)> {
        let dir = r_d.transpose() * (k_inv * Vector3::new(p.x, p.y, 1.0));
        let mut best: Option<(f64, usize, Point3)> = None;
        for (i, w) in photos.walls.iter().enumerate() {
            let [tl, tr, _, bl] = w.corners();
            let normal = (tr - tl).cross(&(bl - tl));
            let denom = normal.dot(&dir);
            if denom.abs() < 1e-12 {
                continue;
            }
            let t = normal.dot(&(tl - c_d)) / denom;
            let x = c_d + dir * t;
            let (a, b) = (
                (x - tl).dot(&(tr - tl)) / (tr - tl).norm_squared(),
                (x - tl).dot(&(bl - tl)) / (bl - tl).norm_squared(),
            );
            if t > 0.0
                && (0.0..=1.0).contains(&a)
                && (0.0..=1.0).contains(&b)
                && best.is_none_or(|b| t < b.0)
            {
                best = Some((t, i, x));
            }
        }
        best.map(|(_, i, x)| (i, x))
    };
    let putative = m.putative(&current).unwrap();
    let unrefined = {
        let saved = m.subpixel.take();
        let out = m.refined(&current, &putative);
        m.subpixel = saved;
        out
    };
    let refined = m.refined(&current, &putative);
    for (name, (d, c)) in [("ORB keypoints", unrefined), ("refined", refined)] {
        let mut per_wall: Vec<Vec<f64>> = vec![vec![]; photos.walls.len()];
        let mut missed = 0;
        for (pd, pc) in d.iter().zip(&c) {
            let Some((i, x)) = hit(pd) else {
                missed += 1;
                continue;
            };
            let Some(truth) = cam.project_px(&pose.camera_from_world(&x)) else {
                missed += 1;
                continue;
            };
            per_wall[i].push((pc - truth).norm());
        }
        println!(
            "{name} at {pose:?}: {} matches, {missed} on no wall",
            d.len()
        );
        println!("| wall | matches | median (px) | p90 (px) | over 2 px |");
        println!("|---|---|---|---|---|");
        for (i, mut e) in per_wall.into_iter().enumerate() {
            if e.is_empty() {
                continue;
            }
            e.sort_by(f64::total_cmp);
            let q = |f: f64| e[((e.len() - 1) as f64 * f).round() as usize];
            let over = e.iter().filter(|v| **v > 2.0).count();
            println!(
                "| {i} | {} | {:.2} | {:.2} | {:.0}% |",
                e.len(),
                q(0.5),
                q(0.9),
                100.0 * over as f64 / e.len() as f64
            );
        }
    }
}
