//! The non-planar target's renderer: uniquely identified ArUco markers on walls
//! ([`vs_geometry::MarkerScene`]), drawn as the simulated camera sees them.

use opencv::core::{Mat, Point2f, Ptr, Rect, Scalar, Size, Vector, CV_8UC1};
use opencv::prelude::*;
use opencv::{aruco, imgproc};
use vs_geometry::{Marker, MarkerScene, PinholeCamera, Pose2};

/// Gray level around the markers (the walls): each marker carries its own white quiet
/// zone, one cell wide, as printed markers do.
pub const WALL_GRAY: f64 = 255.0;

/// Markers on several planes, as the renderer and the tests use them.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTarget {
    /// The markers.
    pub markers: Vec<Marker>,
}

impl MarkerTarget {
    /// The markers of a configured scene (`[scene] markers`).
    pub fn from_scene(scene: &MarkerScene) -> Self {
        Self {
            markers: scene.markers(),
        }
    }

    /// Nine 0.45 m markers on three planes about `distance_m` ahead of the desired pose
    /// ([`MarkerScene::three_walls`]).
    pub fn three_walls(distance_m: f64) -> Self {
        Self::from_scene(&MarkerScene::three_walls(distance_m))
    }

    /// Renders the target as seen by `camera` at `pose`, 8-bit gray: walls of
    /// [`WALL_GRAY`], black-and-white markers with a white quiet zone, the farthest
    /// drawn first so that nearer markers hide them. Markers with a corner behind the
    /// camera are skipped.
    ///
    /// Anti-aliasing: each marker is drawn at about two texels per image pixel of its
    /// projected side and low-passed by one texel before the perspective warp, so the
    /// bilinear warp averages over the pixel's footprint instead of point-sampling a
    /// far finer pattern.
    pub fn render(&self, camera: &PinholeCamera, pose: &Pose2) -> opencv::Result<Mat> {
        let (w, h) = (camera.width_px as i32, camera.height_px as i32);
        let mut canvas = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(WALL_GRAY))?;
        let dict = dictionary()?;
        let mut visible: Vec<(f64, i32, [Point2f; 4])> = Vec::new();
        for m in &self.markers {
            let mut px = [Point2f::default(); 4];
            let mut depth = 0.0;
            let mut ok = true;
            for (slot, c) in px.iter_mut().zip(&m.corners) {
                let pc = pose.camera_from_world(c);
                match camera.project_px(&pc) {
                    Some(p) => *slot = Point2f::new(p.x as f32, p.y as f32),
                    None => ok = false,
                }
                depth += pc.z;
            }
            if ok {
                visible.push((depth, m.id, px));
            }
        }
        visible.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, id, px) in visible {
            draw_one(&mut canvas, &dict, id, &px)?;
        }
        Ok(canvas)
    }
}

/// The markers' dictionary (4x4 bits, 50 ids): the renderer draws from it and the
/// detector reads it.
pub fn dictionary() -> opencv::Result<Ptr<aruco::Dictionary>> {
    aruco::get_predefined_dictionary(aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50)
}

/// Warps marker `id` onto `canvas` with its corners at `px` (quiet zone outside them).
fn draw_one(
    canvas: &mut Mat,
    dict: &Ptr<aruco::Dictionary>,
    id: i32,
    px: &[Point2f; 4],
) -> opencv::Result<()> {
    // The marker is 6 cells across (4 data bits and a border cell each side), the
    // quiet zone one more cell each side.
    let side_px = (0..4)
        .map(|i| {
            let (a, b) = (px[i], px[(i + 1) % 4]);
            f64::from((a.x - b.x).hypot(a.y - b.y))
        })
        .fold(0.0, f64::max);
    let cell = ((side_px * 2.0 / 6.0).ceil() as i32).clamp(2, 40);
    let side = 6 * cell;
    let mut tile = Mat::default();
    aruco::draw_marker(dict, id, side, &mut tile, 1)?;
    let mut padded = Mat::default();
    opencv::core::copy_make_border(
        &tile,
        &mut padded,
        cell,
        cell,
        cell,
        cell,
        opencv::core::BORDER_CONSTANT,
        Scalar::all(255.0),
    )?;
    let mut smooth = Mat::default();
    imgproc::gaussian_blur(
        &padded,
        &mut smooth,
        Size::new(0, 0),
        1.0,
        1.0,
        opencv::core::BORDER_REPLICATE,
    )?;
    // Pixel centres are at integer coordinates (OpenCV's convention in both images):
    // the marker's outer edge runs half a texel before its first pixel's centre.
    let (a, b) = (cell as f32 - 0.5, (cell + side) as f32 - 0.5);
    let src: Vector<Point2f> = [
        Point2f::new(a, a),
        Point2f::new(b, a),
        Point2f::new(b, b),
        Point2f::new(a, b),
    ]
    .into_iter()
    .collect();
    let dst: Vector<Point2f> = px.iter().copied().collect();
    let hm = imgproc::get_perspective_transform(&src, &dst, opencv::core::DECOMP_LU)?;
    // The quiet zone's outline in the image bounds the region to warp.
    let full = (side + 2 * cell) as f32 - 0.5;
    let outer: Vector<Point2f> = [
        Point2f::new(-0.5, -0.5),
        Point2f::new(full, -0.5),
        Point2f::new(full, full),
        Point2f::new(-0.5, full),
    ]
    .into_iter()
    .collect();
    let mut zone = Vector::<Point2f>::new();
    opencv::core::perspective_transform(&outer, &mut zone, &hm)?;
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for p in zone.iter() {
        (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
    }
    let (cw, ch) = (canvas.cols(), canvas.rows());
    let (x0, y0) = (
        (x0.floor() as i32 - 1).max(0),
        (y0.floor() as i32 - 1).max(0),
    );
    let (x1, y1) = (
        (x1.ceil() as i32 + 1).min(cw),
        (y1.ceil() as i32 + 1).min(ch),
    );
    if x1 <= x0 || y1 <= y0 {
        return Ok(());
    }
    let roi = Rect::new(x0, y0, x1 - x0, y1 - y0);
    let shift = Mat::from_slice_2d(&[
        [1.0, 0.0, -f64::from(x0)],
        [0.0, 1.0, -f64::from(y0)],
        [0.0, 0.0, 1.0],
    ])?;
    let mut hm_roi = Mat::default();
    opencv::core::gemm(&shift, &hm, 1.0, &Mat::default(), 0.0, &mut hm_roi, 0)?;
    let mut warped = Mat::default();
    imgproc::warp_perspective(
        &smooth,
        &mut warped,
        &hm_roi,
        roi.size(),
        imgproc::INTER_LINEAR,
        opencv::core::BORDER_CONSTANT,
        Scalar::all(255.0),
    )?;
    let ones = Mat::new_rows_cols_with_default(
        side + 2 * cell,
        side + 2 * cell,
        CV_8UC1,
        Scalar::all(255.0),
    )?;
    let mut mask = Mat::default();
    imgproc::warp_perspective(
        &ones,
        &mut mask,
        &hm_roi,
        roi.size(),
        imgproc::INTER_NEAREST,
        opencv::core::BORDER_CONSTANT,
        Scalar::all(0.0),
    )?;
    let mut target = Mat::roi_mut(canvas, roi)?;
    warped.copy_to_masked(&mut target, &mask)
}
