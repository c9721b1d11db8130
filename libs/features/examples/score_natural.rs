//! Scores the natural-scene two-view path (ORB matches, the robust 8-point `F`, the
//! essential matrix's pose with cheirality, the Sampson refinement) on real image pairs
//! with known geometry, beside OpenCV's `findEssentialMat` (5-point RANSAC) +
//! `recoverPose` on the same undistorted matches, in the same run.
//!
//! `cargo run --release -p vs-features --example score_natural`
//!
//! Environment: `SUBPIXEL_HALF_WINDOW=R` sets the matches' sub-pixel refinement
//! window ([`vs_features::natural::subpixel_match`]; default 4, 0 keeps ORB's keypoints).
//!
//! Pairs: the repository's `data/middlebury-motorcycle` (a rectified pair of a deep,
//! textured scene: `R = I`, `t` along `-x`); the same pair with the right view turned
//! by known rotations (below); and the 25 pairs of `data/stereo-chessboard` (a board
//! held before a room: most ORB features lie on the board, near one plane).
//!
//! The turned views: the right image warped by `K_2 R_w K_2^-1` (a rotation `R_w` of
//! the camera about its centre is exactly that homography), so the pair's truth is
//! `R' = R_w R`, `t' = R_w t`. The rectified pair is a special case for a minimal
//! solver: ORB's finest-level keypoints lie on whole pixels and most matches share
//! their row exactly, so any five of them fit `R = I` exactly. A turned view moves
//! every match off the pixel grid, as in a pair that was never rectified.

use nalgebra::{Matrix3, Vector3};
use opencv::core::Mat;
use std::path::Path;
use vs_estimators::essential_pose::general_pose_with;
use vs_estimators::pose_error::{direction_error_deg, rotation_error_deg};
use vs_features::epipolar_frame::{gray_of, ORB_FEATURES};
use vs_features::natural::orb_matcher::OrbMatcher;
use vs_features::natural::subpixel_match::SubpixelConfig;
use vs_features::two_view::opencv_reference::opencv_pose;
use vs_features::two_view::point_pairs::{
    natural_pose_of_pair, pose_of_pair, raw_correspondences, PointSource, REAL_IMAGE_THRESHOLD_PX,
};
use vs_features::two_view::turned_view::{camera_rotation, turned_view, zoomed_view};
use vs_imaging::calibration::{read_extrinsics, read_intrinsics, CameraCalibration};

struct Score {
    ours: Option<(f64, f64)>,
    unrefined: Option<(f64, f64)>,
    opencv: Option<(f64, f64)>,
}

fn read(p: &Path) -> Result<Mat, vs_imaging::repo_data::DataError> {
    vs_imaging::repo_data::read_image(p, opencv::imgcodecs::IMREAD_COLOR)
}

/// `raw_correspondences(.., PointSource::Natural)` with the refinement window of
/// `SUBPIXEL_HALF_WINDOW` (without it, pairs go through `natural_pose_of_pair`, as
/// `vservo two-view` does).
fn natural_correspondences(
    l: &Mat,
    r: &Mat,
) -> Result<vs_estimators::robust::Correspondences, Box<dyn std::error::Error>> {
    let Some(half_window) = std::env::var("SUBPIXEL_HALF_WINDOW")
        .ok()
        .and_then(|v| v.parse::<i32>().ok())
    else {
        return Ok(raw_correspondences(l, r, PointSource::Natural)?);
    };
    let (l, r) = (gray_of(l)?, gray_of(r)?);
    let mut m = OrbMatcher::new(&l, ORB_FEATURES)?;
    m.subpixel = (half_window > 0).then(|| SubpixelConfig {
        half_window_px: half_window,
        ..SubpixelConfig::default()
    });
    Ok(m.matches(&r)?)
}

fn score_pair(
    l: &Mat,
    r: &Mat,
    cals: &(CameraCalibration, CameraCalibration),
    truth: &(Matrix3<f64>, Vector3<f64>),
    label: &str,
) -> Result<Score, Box<dyn std::error::Error>> {
    let (ours_view, (x1, x2)) = if std::env::var_os("SUBPIXEL_HALF_WINDOW").is_some() {
        let (r1, r2) = natural_correspondences(l, r)?;
        pose_of_pair(
            &gray_of(l)?,
            &gray_of(r)?,
            (&cals.0, &cals.1),
            (&r1, &r2),
            PointSource::Natural,
        )?
    } else {
        natural_pose_of_pair(l, r, (&cals.0, &cals.1))?
    };
    let (k1, k2) = (cals.0.k, cals.1.k);
    let err = |rm: &Matrix3<f64>, t: &Vector3<f64>| {
        (
            rotation_error_deg(rm, &truth.0),
            direction_error_deg(t, &truth.1),
        )
    };
    let ours = match (ours_view.rotation, ours_view.translation_dir) {
        (Some(rm), Some(t)) => Some(err(
            &Matrix3::from_row_slice(&rm.concat()),
            &Vector3::from(t),
        )),
        _ => None,
    };
    let unrefined = general_pose_with(&x1, &x2, &k1, &k2, REAL_IMAGE_THRESHOLD_PX, false)
        .ok()
        .map(|p| err(&p.r, &p.t));
    let cv = opencv_pose(&x1, &x2, &k1, &k2)?;
    let opencv = cv.as_ref().map(|(rm, t, _)| err(rm, t));
    let f =
        |v: Option<(f64, f64)>| v.map_or("- | -".to_string(), |(a, b)| format!("{a:.3} | {b:.3}"));
    println!(
        "| {label} | {} | {} | {} | {} | {} | {} |",
        x1.len(),
        ours_view.method.as_deref().unwrap_or("none"),
        ours_view.inliers,
        if ours.is_some() {
            f(ours)
        } else {
            format!("{} | -", ours_view.reason.unwrap_or_default())
        },
        f(unrefined),
        f(opencv)
    );
    Ok(Score {
        ours,
        unrefined,
        opencv,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = vs_imaging::repo_data::data_dir();
    println!("| pair | matches | our method | our inliers | ours: rotation err (deg) | translation err (deg) | unrefined F: rotation | translation | OpenCV: rotation | translation |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let moto = data.join("middlebury-motorcycle");
    let cals = (
        read_intrinsics(&moto.join("intrinsics.yml"), 1)?,
        read_intrinsics(&moto.join("intrinsics.yml"), 2)?,
    );
    let truth = read_extrinsics(&moto.join("extrinsics.yml"))?;
    let (moto_left, moto_right) = (
        read(&moto.join("left.png"))?,
        read(&moto.join("right.png"))?,
    );
    let m = score_pair(&moto_left, &moto_right, &cals, &truth, "motorcycle")?;
    // (yaw, pitch, roll), degrees: small turns of each axis, and two mixed ones.
    let turns = [
        (3.0, 0.0, 0.0),
        (-4.0, 0.0, 0.0),
        (0.0, 3.0, 0.0),
        (0.0, 0.0, 10.0),
        (2.0, -2.0, 6.0),
        (-3.0, 1.5, -8.0),
    ];
    let mut turned = Vec::new();
    for (yaw, pitch, roll) in turns {
        let r_w = camera_rotation(yaw, pitch, roll);
        let view = turned_view(&moto_right, &cals.1.k, &r_w)?;
        let turned_truth = (r_w * truth.0, r_w * truth.1);
        turned.push(score_pair(
            &moto_left,
            &view,
            &cals,
            &turned_truth,
            &format!("motorcycle, right view turned ({yaw}, {pitch}, {roll}) deg"),
        )?);
    }
    // Zoomed: the right camera's focal length scaled; the pose does not change.
    for scale in [0.6, 0.8, 1.3, 1.5] {
        let (view, zoomed) = zoomed_view(&moto_right, &cals.1, scale)?;
        score_pair(
            &moto_left,
            &view,
            &(cals.0.clone(), zoomed),
            &truth,
            &format!("motorcycle, right view zoomed by {scale}"),
        )?;
    }
    // The Middlebury 2006 Aloe pair (`data/middlebury-aloe`), as it is, turned and
    // zoomed.
    let aloe = data.join("middlebury-aloe");
    let aloe_cals = (
        read_intrinsics(&aloe.join("intrinsics.yml"), 1)?,
        read_intrinsics(&aloe.join("intrinsics.yml"), 2)?,
    );
    let aloe_truth = read_extrinsics(&aloe.join("extrinsics.yml"))?;
    let (aloe_left, aloe_right) = (
        read(&aloe.join("left.jpg"))?,
        read(&aloe.join("right.jpg"))?,
    );
    score_pair(&aloe_left, &aloe_right, &aloe_cals, &aloe_truth, "aloe")?;
    for (yaw, pitch, roll) in [(-3.0, 1.5, -8.0), (0.0, 0.0, 90.0)] {
        let r_w = camera_rotation(yaw, pitch, roll);
        let view = turned_view(&aloe_right, &aloe_cals.1.k, &r_w)?;
        score_pair(
            &aloe_left,
            &view,
            &aloe_cals,
            &(r_w * aloe_truth.0, r_w * aloe_truth.1),
            &format!("aloe, right view turned ({yaw}, {pitch}, {roll}) deg"),
        )?;
    }
    let (view, zoomed) = zoomed_view(&aloe_right, &aloe_cals.1, 0.7)?;
    score_pair(
        &aloe_left,
        &view,
        &(aloe_cals.0.clone(), zoomed),
        &aloe_truth,
        "aloe, right view zoomed by 0.7",
    )?;
    let board = data.join("stereo-chessboard");
    let cals = (
        read_intrinsics(&board.join("intrinsics.yml"), 1)?,
        read_intrinsics(&board.join("intrinsics.yml"), 2)?,
    );
    let truth = read_extrinsics(&board.join("extrinsics.yml"))?;
    let mut boards = Vec::new();
    for i in 1..=25 {
        let s = score_pair(
            &read(&board.join(format!("left{i:02}.jpg")))?,
            &read(&board.join(format!("right{i:02}.jpg")))?,
            &cals,
            &truth,
            &format!("chessboard {i:02}"),
        )?;
        boards.push(s);
    }
    let show = |v: Option<(f64, f64)>| {
        v.map_or("no pose".into(), |(a, b)| {
            format!("rotation {a:.3} deg, translation {b:.3} deg")
        })
    };
    println!(
        "\nmotorcycle: ours {}; unrefined F {}; OpenCV {}",
        show(m.ours),
        show(m.unrefined),
        show(m.opencv)
    );
    let worst = |f: &dyn Fn(&Score) -> Option<(f64, f64)>| {
        turned.iter().try_fold((0.0f64, 0.0f64), |(r, t), s| {
            f(s).map(|(a, b)| (r.max(a), t.max(b)))
        })
    };
    let better = turned
        .iter()
        .filter(|s| match (s.ours, s.opencv) {
            (Some(o), Some(c)) => o.0 <= c.0 && o.1 <= c.1,
            (Some(_), None) => true,
            _ => false,
        })
        .count();
    println!(
        "turned motorcycle views: worst ours {}; worst unrefined F {}; worst OpenCV {}; ours <= OpenCV in both errors in {better} of {}",
        show(worst(&|s: &Score| s.ours)),
        show(worst(&|s: &Score| s.unrefined)),
        show(worst(&|s: &Score| s.opencv)),
        turned.len()
    );
    let median = |f: &dyn Fn(&Score) -> Option<(f64, f64)>| {
        let mut r: Vec<f64> = boards.iter().filter_map(|s| f(s).map(|v| v.0)).collect();
        let mut t: Vec<f64> = boards.iter().filter_map(|s| f(s).map(|v| v.1)).collect();
        r.sort_by(f64::total_cmp);
        t.sort_by(f64::total_cmp);
        let mid = |v: &[f64]| v.get(v.len() / 2).copied().unwrap_or(f64::NAN);
        (r.len(), mid(&r), mid(&t))
    };
    for (name, f) in [
        (
            "ours",
            &(|s: &Score| s.ours) as &dyn Fn(&Score) -> Option<(f64, f64)>,
        ),
        ("unrefined F", &|s: &Score| s.unrefined),
        ("OpenCV", &|s: &Score| s.opencv),
    ] {
        let (n, r, t) = median(f);
        println!("chessboard pairs, {name}: a pose for {n} of 25; median rotation error {r:.3} deg, translation {t:.3} deg");
    }
    Ok(())
}
