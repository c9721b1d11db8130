//! Detection of the non-planar target's ArUco markers (rendered by
//! [`vs_imaging::marker_render`]), and their correspondences:
//! correspondences come from marker ids and corner indices, so they survive partial
//! visibility, and the point set is not planar, so the fundamental-matrix path applies.

use nalgebra::Point2;
use opencv::aruco;
use opencv::core::{Mat, Point2f, Vector};
use opencv::prelude::*;
use std::collections::HashMap;
pub use vs_geometry::Marker;
use vs_imaging::marker_render::dictionary;

/// Half-size of the sub-pixel corner window, pixels. A marker cell is 3.5 px at the
/// smallest markers of `configs/sim-3d.toml`; OpenCV's default (5, an 11x11 window)
/// reaches the edges of the inner bits and pulled the corners by 1.4-1.5 px RMS there,
/// 3 leaves 0.2-0.3 px (`cargo run --release -p vs-camera --example
/// markers_along_path`).
pub const SUBPIX_HALF_WINDOW_PX: i32 = 3;

/// Detected markers: id to the four corner pixels (sub-pixel refined).
pub fn detect(image: &Mat) -> opencv::Result<HashMap<i32, [Point2<f64>; 4]>> {
    let dict = dictionary()?;
    let mut params = aruco::DetectorParameters::create()?;
    params.set_corner_refinement_method(aruco::CORNER_REFINE_SUBPIX);
    params.set_corner_refinement_win_size(SUBPIX_HALF_WINDOW_PX);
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
