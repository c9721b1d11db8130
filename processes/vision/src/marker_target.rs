//! A non-planar target of uniquely identified ArUco markers on several planes:
//! correspondences come from marker ids and corner indices, so they survive partial
//! visibility, and the point set is not planar, so the fundamental-matrix path applies.

use nalgebra::{Point2, Point3, Vector3};
use opencv::core::{Mat, Point2f, Ptr, Scalar, Size, Vector, CV_8UC1};
use opencv::prelude::*;
use opencv::{aruco, imgproc};
use std::collections::HashMap;
use vs_geometry::{PinholeCamera, Pose2};

/// One marker: its dictionary id and its four corners in the world (metres), in
/// ArUco's order (top-left, top-right, bottom-right, bottom-left as seen from the front).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Dictionary id.
    pub id: i32,
    /// Corners in the world frame.
    pub corners: [Point3<f64>; 4],
}

/// Markers on several planes.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTarget {
    /// The markers.
    pub markers: Vec<Marker>,
}

/// A square marker of side `side_m` centred at `centre`, facing along `normal` (towards
/// the viewer), with `up` giving its vertical direction.
fn square(
    id: i32,
    centre: Point3<f64>,
    normal: Vector3<f64>,
    up: Vector3<f64>,
    side_m: f64,
) -> Marker {
    let n = normal.normalize();
    let right = up.cross(&n).normalize();
    let up = n.cross(&right).normalize();
    let h = side_m / 2.0;
    let c = |dx: f64, dy: f64| centre + right * dx + up * dy;
    Marker {
        id,
        corners: [c(-h, h), c(h, h), c(h, -h), c(-h, -h)],
    }
}

impl MarkerTarget {
    /// Nine 0.5 m markers on three planes about `distance_m` ahead of the desired pose
    /// (which looks along world `+y`): a back wall and two side walls angled towards the
    /// camera, at three heights.
    pub fn three_walls(distance_m: f64) -> Self {
        let up = Vector3::z();
        let mut markers = Vec::new();
        let mut id = 0;
        for (x, normal) in [
            (-1.2, Vector3::new(0.6, -1.0, 0.0)),
            (0.0, Vector3::new(0.0, -1.0, 0.0)),
            (1.2, Vector3::new(-0.6, -1.0, 0.0)),
        ] {
            let depth = if x == 0.0 {
                distance_m + 0.8
            } else {
                distance_m
            };
            for z in [-0.6, 0.0, 0.6] {
                markers.push(square(id, Point3::new(x, depth, z), normal, up, 0.45));
                id += 1;
            }
        }
        Self { markers }
    }

    /// Renders the target as seen by `camera` at `pose`: white background, black-and-
    /// white markers, 8-bit gray. Markers partly behind the camera are skipped.
    pub fn render(&self, camera: &PinholeCamera, pose: &Pose2) -> opencv::Result<Mat> {
        let (w, h) = (camera.width_px as i32, camera.height_px as i32);
        let mut canvas = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(255.0))?;
        let dict = dictionary()?;
        let side = 240;
        for m in &self.markers {
            let px: Option<Vec<Point2f>> = m
                .corners
                .iter()
                .map(|c| {
                    camera
                        .project_px(&pose.camera_from_world(c))
                        .map(|p| Point2f::new(p.x as f32, p.y as f32))
                })
                .collect();
            let Some(px) = px else { continue };
            let mut tile = Mat::default();
            aruco::draw_marker(&dict, m.id, side, &mut tile, 1)?;
            // A white quiet zone around the marker, as printed targets have.
            let mut padded = Mat::default();
            let pad = side / 6;
            opencv::core::copy_make_border(
                &tile,
                &mut padded,
                pad,
                pad,
                pad,
                pad,
                opencv::core::BORDER_CONSTANT,
                Scalar::all(255.0),
            )?;
            let s = (side + 2 * pad) as f32;
            let (a, b) = (pad as f32, (pad + side) as f32);
            let src: Vector<Point2f> = [
                Point2f::new(a, a),
                Point2f::new(b, a),
                Point2f::new(b, b),
                Point2f::new(a, b),
            ]
            .into_iter()
            .collect();
            let dst: Vector<Point2f> = px.into_iter().collect();
            let hm = imgproc::get_perspective_transform(&src, &dst, opencv::core::DECOMP_LU)?;
            let mut warped = Mat::default();
            imgproc::warp_perspective(
                &padded,
                &mut warped,
                &hm,
                Size::new(w, h),
                imgproc::INTER_LINEAR,
                opencv::core::BORDER_CONSTANT,
                Scalar::all(255.0),
            )?;
            let ones =
                Mat::new_rows_cols_with_default(s as i32, s as i32, CV_8UC1, Scalar::all(255.0))?;
            let mut mask = Mat::default();
            imgproc::warp_perspective(
                &ones,
                &mut mask,
                &hm,
                Size::new(w, h),
                imgproc::INTER_NEAREST,
                opencv::core::BORDER_CONSTANT,
                Scalar::all(0.0),
            )?;
            warped.copy_to_masked(&mut canvas, &mask)?;
        }
        Ok(canvas)
    }
}

fn dictionary() -> opencv::Result<Ptr<aruco::Dictionary>> {
    aruco::get_predefined_dictionary(aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50)
}

/// Detected markers: id to the four corner pixels (sub-pixel refined).
pub fn detect(image: &Mat) -> opencv::Result<HashMap<i32, [Point2<f64>; 4]>> {
    let dict = dictionary()?;
    let mut params = aruco::DetectorParameters::create()?;
    params.set_corner_refinement_method(aruco::CORNER_REFINE_SUBPIX);
    let mut corners = Vector::<Vector<Point2f>>::new();
    let mut ids = Vector::<i32>::new();
    let mut rejected = Vector::<Vector<Point2f>>::new();
    aruco::detect_markers(image, &dict, &mut corners, &mut ids, &params, &mut rejected)?;
    let mut out = HashMap::new();
    for (id, c) in ids.iter().zip(corners.iter()) {
        if c.len() == 4 {
            let p = |i: usize| {
                c.get(i)
                    .map(|q| Point2::new(f64::from(q.x), f64::from(q.y)))
            };
            if let (Ok(a), Ok(b), Ok(cc), Ok(d)) = (p(0), p(1), p(2), p(3)) {
                out.insert(id, [a, b, cc, d]);
            }
        }
    }
    Ok(out)
}

/// Correspondences between two detections, by marker id and corner index, in
/// increasing id order: `(x1, x2, ids)`.
pub fn correspondences(
    a: &HashMap<i32, [Point2<f64>; 4]>,
    b: &HashMap<i32, [Point2<f64>; 4]>,
) -> (Vec<Point2<f64>>, Vec<Point2<f64>>, Vec<i32>) {
    let mut ids: Vec<i32> = a.keys().filter(|id| b.contains_key(id)).copied().collect();
    ids.sort_unstable();
    let (mut x1, mut x2) = (Vec::new(), Vec::new());
    for id in &ids {
        x1.extend_from_slice(&a[id]);
        x2.extend_from_slice(&b[id]);
    }
    (x1, x2, ids)
}
