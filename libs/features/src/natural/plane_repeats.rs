//! Matches off the dominant plane that the plane explains by their appearance: the
//! desired patch matches the current image where the plane's homography puts it as
//! well as where the match put it. On a repeated pattern (a checkerboard, tiles) that
//! is a mismatch by one period, whose true partner is the plane's; a real point off
//! the plane shows something else where the plane would put it. Such mismatches fit
//! a fundamental matrix as off-plane points would, and a cluster of them mismatched by
//! the same period support one another past [`crate::natural::neighbour_support`].

use crate::natural::subpixel_match::patch_ncc;
use nalgebra::{Point2, Vector3};
use opencv::core::Mat;
use vs_estimators::dominant_plane::PlaneFit;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::distortion::distort;

/// The check's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneRepeatCheck {
    /// Half the patch side, pixels. Default 4 (the sub-pixel refinement's patch).
    pub half_window_px: i32,
    /// The plane's location must correlate at least this well. Default 0.7.
    pub min_ncc: f64,
    /// ... and at most this much worse than the match's own location. Default 0.05.
    pub margin: f64,
}

impl PlaneRepeatCheck {
    /// The plane's location must lie this far from the match's, pixels: the two
    /// patches do not overlap (`2 r + 1`), so that their likeness is not that of one
    /// patch shifted by a few pixels (a real point just off the plane), but of a
    /// pattern that repeats.
    pub fn min_separation_px(&self) -> f64 {
        f64::from(2 * self.half_window_px.max(1) + 1)
    }
}

impl Default for PlaneRepeatCheck {
    fn default() -> Self {
        Self {
            half_window_px: 4,
            min_ncc: 0.7,
            margin: 0.05,
        }
    }
}

/// The images and calibrations of a pair, and its matches both as found (distorted
/// pixels) and undistorted.
pub struct PairView<'a> {
    /// Left (desired) image, 8-bit gray.
    pub left: &'a Mat,
    /// Right (current) image, 8-bit gray.
    pub right: &'a Mat,
    /// Left camera.
    pub cal_left: &'a CameraCalibration,
    /// Right camera.
    pub cal_right: &'a CameraCalibration,
    /// Matches in the images' own (distorted) pixels.
    pub raw: (&'a [Point2<f64>], &'a [Point2<f64>]),
    /// The same, undistorted.
    pub undistorted: (&'a [Point2<f64>], &'a [Point2<f64>]),
}

impl PlaneRepeatCheck {
    /// Which matches are repeats of the plane (`true`): off the plane's inliers, with
    /// the plane's location in the right image a patch away from the match's, and
    /// correlating at least `min_ncc` with the left patch and within `margin` of the
    /// match's own.
    pub fn repeats(&self, pair: &PairView, plane: &PlaneFit) -> opencv::Result<Vec<bool>> {
        let (und1, _) = pair.undistorted;
        let (raw1, raw2) = pair.raw;
        let predicted_undistorted: Vec<Point2<f64>> = und1
            .iter()
            .map(|p| {
                let q = plane.h_px * Vector3::new(p.x, p.y, 1.0);
                Point2::new(q.x / q.z, q.y / q.z)
            })
            .collect();
        let predicted = distort(&predicted_undistorted, pair.cal_right)?;
        let ncc = |a: &Point2<f64>, b: &Point2<f64>| {
            patch_ncc(pair.left, pair.right, a, b, self.half_window_px)
        };
        Ok((0..raw1.len())
            .map(|i| {
                if plane.inliers.get(i) != Some(&false)
                    || (predicted[i] - raw2[i]).norm() < self.min_separation_px()
                {
                    return false;
                }
                match (ncc(&raw1[i], &predicted[i]), ncc(&raw1[i], &raw2[i])) {
                    (Some(at_plane), Some(at_match)) => {
                        at_plane >= self.min_ncc && at_plane >= at_match - self.margin
                    }
                    _ => false,
                }
            })
            .collect())
    }
}
