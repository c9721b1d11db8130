//! The photo scene's renderer: walls covered by real photographs
//! ([`vs_geometry::PhotoScene`]), drawn as the simulated camera sees them.
//!
//! Sampling is perspective-correct and filtered: each wall is one exact plane-to-image
//! homography (`H = K [v_a v_b p_0]` from the wall's texel axes in the camera frame,
//! valid even while part of the wall is behind the camera), sampled bilinearly from
//! the level of the photograph's Gaussian pyramid at which one texel covers at most
//! one image pixel on average over the wall. Without the pyramid a 1300-px photograph
//! seen 150 px wide would be point-sampled at one texel in nine, and ORB would find
//! the aliasing rather than the photograph's detail.

use anyhow::{ensure, Context, Result};
use nalgebra::Vector3;
use opencv::core::{Mat, Point, Rect, Scalar, Vector, CV_8UC1};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc};
use vs_geometry::{PhotoScene, PhotoWall, PinholeCamera, Point3, Pose2};

/// Gray level where no wall is seen.
pub const BACKGROUND_GRAY: f64 = 128.0;

/// Nearest depth a wall is drawn at, metres: the part of a wall closer to (or behind)
/// the camera is clipped away.
pub const NEAR_M: f64 = 0.05;

/// Coarsest pyramid level kept: 2^8 texels per pixel is far beyond any useful view.
const MAX_LEVELS: usize = 9;

/// One wall: its corners and its photograph's pyramid (level 0 the file itself).
struct TexturedWall {
    corners: [Point3; 4],
    pyramid: Vec<Mat>,
}

/// Photographs on several planes, as the renderer and the tests use them.
pub struct PhotoTarget {
    walls: Vec<TexturedWall>,
}

impl PhotoTarget {
    /// Reads every wall's photograph (as 8-bit gray) and builds its pyramid. Errors
    /// name the wall and the file.
    pub fn from_scene(scene: &PhotoScene) -> Result<Self> {
        let walls = scene
            .walls
            .iter()
            .enumerate()
            .map(|(i, w)| {
                textured(w).with_context(|| {
                    format!("[scene.photos] wall {i}: image {}", w.image.display())
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self { walls })
    }

    /// Renders the scene as seen by `camera` at `pose`, 8-bit gray: the walls over a
    /// background of [`BACKGROUND_GRAY`], the farthest drawn first so that nearer
    /// walls hide them (walls must not cross each other).
    pub fn render(&self, camera: &PinholeCamera, pose: &Pose2) -> Result<Mat> {
        let (w, h) = (camera.width_px as i32, camera.height_px as i32);
        let mut canvas =
            Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(BACKGROUND_GRAY))?;
        let mut order: Vec<(f64, &TexturedWall)> = self
            .walls
            .iter()
            .map(|t| {
                let centre = t.corners.iter().fold(Vector3::zeros(), |s, c| s + c.coords) / 4.0;
                (pose.camera_from_world(&Point3::from(centre)).norm(), t)
            })
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, t) in order {
            draw_wall(&mut canvas, camera, pose, t)?;
        }
        Ok(canvas)
    }
}

fn textured(w: &PhotoWall) -> Result<TexturedWall> {
    ensure!(w.image.is_file(), "not found");
    let image = imgcodecs::imread(&w.image, imgcodecs::IMREAD_GRAYSCALE)?;
    ensure!(!image.empty(), "not an image OpenCV can decode");
    ensure!(
        image.cols() >= 16 && image.rows() >= 16,
        "{}x{} px: at least 16x16",
        image.cols(),
        image.rows()
    );
    let mut pyramid = vec![image];
    while pyramid.len() < MAX_LEVELS {
        let last = &pyramid[pyramid.len() - 1];
        if last.cols() < 32 || last.rows() < 32 {
            break;
        }
        let mut next = Mat::default();
        imgproc::pyr_down_def(last, &mut next)?;
        pyramid.push(next);
    }
    Ok(TexturedWall {
        corners: w.corners(),
        pyramid,
    })
}

/// The wall's polygon in the camera frame, clipped to `z >= NEAR_M`
/// (Sutherland-Hodgman against one plane).
fn clipped(cam: &[Vector3<f64>; 4]) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(5);
    for i in 0..4 {
        let (a, b) = (cam[i], cam[(i + 1) % 4]);
        let (ina, inb) = (a.z >= NEAR_M, b.z >= NEAR_M);
        if ina {
            out.push(a);
        }
        if ina != inb {
            let t = (NEAR_M - a.z) / (b.z - a.z);
            out.push(a + (b - a) * t);
        }
    }
    out
}

fn draw_wall(
    canvas: &mut Mat,
    camera: &PinholeCamera,
    pose: &Pose2,
    wall: &TexturedWall,
) -> Result<()> {
    let cam = wall.corners.map(|c| pose.camera_from_world(&c));
    // Seen from behind, a photograph is not drawn (walls are opaque from the front).
    let normal = (cam[1] - cam[0]).cross(&(cam[3] - cam[0]));
    if normal.dot(&cam[0]) <= 0.0 {
        return Ok(());
    }
    let polygon = clipped(&cam);
    if polygon.len() < 3 {
        return Ok(());
    }
    let px: Vec<(f64, f64)> = polygon
        .iter()
        .map(|p| {
            (
                camera.cx_px + camera.fx_px * p.x / p.z,
                camera.cy_px + camera.fy_px * p.y / p.z,
            )
        })
        .collect();
    let (cw, ch) = (canvas.cols(), canvas.rows());
    let fold = |f: fn(f64, f64) -> f64, init: f64, pick: fn(&(f64, f64)) -> f64| {
        px.iter().map(pick).fold(init, f)
    };
    let x0 = (fold(f64::min, f64::MAX, |p| p.0).floor() as i64 - 1).clamp(0, cw as i64) as i32;
    let y0 = (fold(f64::min, f64::MAX, |p| p.1).floor() as i64 - 1).clamp(0, ch as i64) as i32;
    let x1 = (fold(f64::max, f64::MIN, |p| p.0).ceil() as i64 + 2).clamp(0, cw as i64) as i32;
    let y1 = (fold(f64::max, f64::MIN, |p| p.1).ceil() as i64 + 2).clamp(0, ch as i64) as i32;
    if x1 <= x0 || y1 <= y0 {
        return Ok(());
    }
    // Level: texels per pixel over the wall's visible area, so at most one on average.
    let area = shoelace(&px).max(1.0);
    let visible = shoelace_cam(&polygon) / shoelace_cam(&cam).max(1e-12);
    let base = &wall.pyramid[0];
    let texels = f64::from(base.cols()) * f64::from(base.rows()) * visible.min(1.0);
    let level =
        ((texels / area).sqrt().max(1.0).log2().floor() as usize).min(wall.pyramid.len() - 1);
    let texture = &wall.pyramid[level];
    // Texel (a, b) of level 0 is centred at the corner plus (a + 1/2, b + 1/2) texels;
    // `pyrDown` centres texel a of the next level on texel 2a of its own, so texel a of
    // level L sits at level-0 coordinate 2^L a. (Centring it at 2^L (a + 1/2) - 1/2
    // instead moved each wall by (2^L - 1) / 2 level-0 texels whenever the level
    // changed between two views: a consistent shift per wall that fitted another `F`.)
    let (w0, h0) = (f64::from(base.cols()), f64::from(base.rows()));
    let along0 = (cam[1] - cam[0]) / w0;
    let down0 = (cam[3] - cam[0]) / h0;
    let step = f64::from(1u32 << level);
    let (along, down) = (along0 * step, down0 * step);
    let origin = cam[0] + along0 * 0.5 + down0 * 0.5;
    let k = nalgebra::Matrix3::new(
        camera.fx_px,
        0.0,
        camera.cx_px - f64::from(x0),
        0.0,
        camera.fy_px,
        camera.cy_px - f64::from(y0),
        0.0,
        0.0,
        1.0,
    );
    let h = k * nalgebra::Matrix3::from_columns(&[along, down, origin]);
    let rows: Vec<[f64; 3]> = (0..3).map(|r| [h[(r, 0)], h[(r, 1)], h[(r, 2)]]).collect();
    let hm = Mat::from_slice_2d(&rows)?;
    let roi = Rect::new(x0, y0, x1 - x0, y1 - y0);
    let mut warped = Mat::default();
    imgproc::warp_perspective(
        texture,
        &mut warped,
        &hm,
        roi.size(),
        imgproc::INTER_LINEAR,
        opencv::core::BORDER_REPLICATE,
        Scalar::all(0.0),
    )?;
    let mut mask =
        Mat::new_rows_cols_with_default(roi.height, roi.width, CV_8UC1, Scalar::all(0.0))?;
    // fillConvexPoly's fixed point: 4 fractional bits, pixel centres at integers.
    const SHIFT: i32 = 4;
    let scale = f64::from(1 << SHIFT);
    let pts: Vector<Point> = px
        .iter()
        .map(|&(u, v)| {
            Point::new(
                ((u - f64::from(x0)) * scale).round().clamp(-1e8, 1e8) as i32,
                ((v - f64::from(y0)) * scale).round().clamp(-1e8, 1e8) as i32,
            )
        })
        .collect();
    imgproc::fill_convex_poly(&mut mask, &pts, Scalar::all(255.0), imgproc::LINE_8, SHIFT)?;
    let mut target = Mat::roi_mut(canvas, roi)?;
    warped.copy_to_masked(&mut target, &mask)?;
    Ok(())
}

/// Area of a pixel polygon.
fn shoelace(p: &[(f64, f64)]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| p[i].0 * p[(i + 1) % n].1 - p[(i + 1) % n].0 * p[i].1)
        .sum::<f64>()
        .abs()
        / 2.0
}

/// Area of a planar polygon in 3D.
fn shoelace_cam(p: &[Vector3<f64>]) -> f64 {
    let n = p.len();
    (1..n.saturating_sub(1))
        .map(|i| (p[i] - p[0]).cross(&(p[i + 1] - p[0])).norm() / 2.0)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use vs_geometry::DESIRED_POSE;

    fn scene(dir: &Path) -> PhotoScene {
        // A photograph of known content: a gradient with a dark square in its top-left
        // quarter.
        let mut img =
            Mat::new_rows_cols_with_default(200, 400, CV_8UC1, Scalar::all(200.0)).unwrap();
        imgproc::rectangle(
            &mut img,
            Rect::new(0, 0, 200, 100),
            Scalar::all(20.0),
            -1,
            imgproc::LINE_8,
            0,
        )
        .unwrap();
        let path = dir.join("photo.png");
        imgcodecs::imwrite(&path, &img, &Vector::new()).unwrap();
        PhotoScene {
            walls: vec![PhotoWall {
                centre_m: [0.0, 10.0, 0.0],
                facing: [0.0, -1.0],
                width_m: 4.0,
                height_m: 2.0,
                image: path,
            }],
        }
    }

    #[test]
    fn a_wall_facing_the_goal_appears_where_its_corners_project_the_right_way_up() {
        let dir = tempfile::tempdir().unwrap();
        let target = PhotoTarget::from_scene(&scene(dir.path())).unwrap();
        let camera = PinholeCamera::wide_120();
        let img = target.render(&camera, &DESIRED_POSE).unwrap();
        let at = |u: i32, v: i32| *img.at_2d::<u8>(v, u).unwrap();
        // The wall spans x in [-2, 2] m, z in [-1, 1] m at 10 m: +-36.95 px, +-18.5 px.
        let (cu, cv) = (320, 240);
        assert_eq!(at(cu - 20, cv - 10), 20, "the dark quarter is top-left");
        assert_eq!(at(cu + 20, cv - 10), 200);
        assert_eq!(at(cu - 20, cv + 10), 200);
        assert_eq!(at(cu - 45, cv), BACKGROUND_GRAY as u8, "outside the wall");
        assert_eq!(at(cu, cv - 25), BACKGROUND_GRAY as u8);
    }

    #[test]
    fn a_wall_partly_behind_the_camera_is_clipped_and_one_seen_from_behind_is_not_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let target = PhotoTarget::from_scene(&scene(dir.path())).unwrap();
        let camera = PinholeCamera::wide_120();
        // Standing on the wall's line, looking along it: the wall is edge-on.
        let beside = Pose2::new(-1.0, 10.0, 0.0);
        let img = target.render(&camera, &beside).unwrap();
        let drawn = (0..img.rows())
            .flat_map(|v| (0..img.cols()).map(move |u| (u, v)))
            .filter(|&(u, v)| *img.at_2d::<u8>(v, u).unwrap() != BACKGROUND_GRAY as u8)
            .count();
        assert!(drawn < 2000, "edge-on: {drawn} px drawn");
        // Close in front and turned: part of the wall is behind the camera.
        let near = Pose2::new(0.0, 9.5, 0.5 * std::f64::consts::PI - 1.2);
        let img = target.render(&camera, &near).unwrap();
        assert!(*img.at_2d::<u8>(240, 0).unwrap() != BACKGROUND_GRAY as u8);
        // From behind the wall, looking back at it: nothing.
        let behind = Pose2::new(0.0, 15.0, -0.5 * std::f64::consts::PI);
        let img = target.render(&camera, &behind).unwrap();
        assert_eq!(*img.at_2d::<u8>(240, 320).unwrap(), BACKGROUND_GRAY as u8);
    }

    #[test]
    fn a_missing_or_undecodable_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = scene(dir.path());
        s.walls[0].image = dir.path().join("absent.png");
        let e = format!("{:#}", PhotoTarget::from_scene(&s).err().unwrap());
        assert!(
            e.contains("wall 0") && e.contains("absent.png") && e.contains("not found"),
            "{e}"
        );
        std::fs::write(dir.path().join("text.png"), "not an image").unwrap();
        s.walls[0].image = dir.path().join("text.png");
        let e = format!("{:#}", PhotoTarget::from_scene(&s).err().unwrap());
        assert!(e.contains("decode"), "{e}");
    }
}
