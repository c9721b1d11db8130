//! The dominant plane's homography refined on the images themselves, for a pair that
//! the plane explains (the paper's Remark 1 case, taken through the homography).
//!
//! Why: the plane's homography from ORB matches inherits their errors. On the real
//! stereo-chessboard pairs the board is nearly fronto-parallel and 1-2 m away, so a
//! few tenths of a pixel in the matches turn the decomposed translation by degrees.
//! The homography is refined by aligning the undistorted images over the hull of
//! the plane's matches (inverse-compositional Lucas-Kanade, Baker and Matthews, IJCV
//! 2004, [`crate::direct_alignment`]), which uses every textured pixel of the plane
//! instead of a few hundred keypoints.
//!
//! The refinement is kept only if it stays with the matches: the plane's inliers must
//! still transfer within [`MAX_MEDIAN_TRANSFER_PX`] (median), so a hull that holds
//! pixels off the plane cannot pull the homography elsewhere.

use crate::direct_alignment::AlignmentTemplate;
use nalgebra::{Matrix3, Point2};
use opencv::calib3d;
use opencv::core::Mat;
use vs_estimators::dominant_plane::PlaneFit;
use vs_estimators::homography::transfer_error_sq;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::gray_image::GrayImage;

/// The refined homography must transfer the plane's inliers to their matches within
/// this median (per-image transfer error), pixels.
pub const MAX_MEDIAN_TRANSFER_PX: f64 = 1.5;

/// The plane's refined homography and what it used.
#[derive(Debug, Clone)]
pub struct AlignedPlane {
    /// The plane, its homography refined (undistorted pixels); inliers unchanged.
    pub plane: PlaneFit,
    /// Template pixels aligned.
    pub pixels: usize,
    /// RMS gray-level residual after alignment.
    pub gray_rms: f64,
}

/// `plane` (fitted on the undistorted matches `x1`, `x2`) refined on the gray images
/// `left`, `right` (distorted, as captured). `Ok(None)` when the alignment fails or
/// is not kept (module doc).
pub fn align_plane(
    left: &Mat,
    right: &Mat,
    cals: (&CameraCalibration, &CameraCalibration),
    plane: &PlaneFit,
    undistorted: (&[Point2<f64>], &[Point2<f64>]),
) -> opencv::Result<Option<AlignedPlane>> {
    let (x1, x2) = undistorted;
    let (in1, in2): (Vec<_>, Vec<_>) = x1
        .iter()
        .zip(x2)
        .zip(&plane.inliers)
        .filter(|(_, k)| **k)
        .map(|((a, b), _)| (*a, *b))
        .unzip();
    let hull = convex_hull(&in1);
    if hull.len() < 3 {
        return Ok(None);
    }
    let (l, r) = (prepared(left, cals.0)?, prepared(right, cals.1)?);
    let (l_img, r_img) = (GrayImage::of_mat(&l)?, GrayImage::of_mat(&r)?);
    let Some(template) = AlignmentTemplate::new(l_img, &hull) else {
        return Ok(None);
    };
    let Some((h, gray_rms)) = template.align(r_img, &plane.h_px) else {
        return Ok(None);
    };
    let Some(h_inv) = h.try_inverse() else {
        return Ok(None);
    };
    let mut errors: Vec<f64> = in1
        .iter()
        .zip(&in2)
        .map(|(a, b)| 0.5 * transfer_error_sq(&h, &h_inv, a, b))
        .collect();
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2].sqrt();
    if !(median <= MAX_MEDIAN_TRANSFER_PX) {
        return Ok(None);
    }
    let rms_px = (errors.iter().sum::<f64>() / errors.len() as f64).sqrt();
    Ok(Some(AlignedPlane {
        plane: PlaneFit {
            h_px: normalised(&h),
            rms_px,
            ..plane.clone()
        },
        pixels: template.pixel_count(),
        gray_rms,
    }))
}

/// `h` scaled to unit Frobenius norm (its scale is arbitrary).
fn normalised(h: &Matrix3<f64>) -> Matrix3<f64> {
    h / h.norm()
}

/// The image undistorted onto its own `K` (the undistorted points' coordinates).
/// It is not smoothed: on the 25 real board pairs a Gaussian of 0.35, 0.5, 0.7, 1 and
/// 2 px gave median translation errors of 0.85, 1.00, 1.13, 1.26 and 1.59 degrees,
/// against 0.86 unsmoothed (`score_natural`).
fn prepared(gray: &Mat, cal: &CameraCalibration) -> opencv::Result<Mat> {
    let k = cal.k_mat()?;
    let mut undistorted = Mat::default();
    calib3d::undistort(gray, &mut undistorted, &k, &cal.distortion_mat()?, &k)?;
    Ok(undistorted)
}

/// The convex hull of `points`, counter-clockwise in image coordinates (Andrew's
/// monotone chain); fewer than three vertices when they are collinear.
pub fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p: Vec<Point2<f64>> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in [&p[..], &p.iter().rev().copied().collect::<Vec<_>>()[..]] {
        let start = hull.len();
        for q in pass {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_with_inner_points_is_its_corners() {
        let mut pts = vec![
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(10.0, 10.0),
            Point2::new(0.0, 10.0),
        ];
        pts.extend((1..9).map(|i| Point2::new(f64::from(i), 5.0)));
        pts.push(Point2::new(5.0, 0.0)); // on an edge: not a vertex
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4, "{hull:?}");
        for c in &pts[..4] {
            assert!(hull.contains(c), "{c:?} missing from {hull:?}");
        }
    }

    #[test]
    fn collinear_points_have_no_area() {
        let pts: Vec<_> = (0..5)
            .map(|i| Point2::new(f64::from(i), 2.0 * f64::from(i)))
            .collect();
        assert!(convex_hull(&pts).len() < 3);
    }
}
