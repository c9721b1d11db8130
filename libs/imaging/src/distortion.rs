//! Lens distortion of a calibrated camera (OpenCV's model): pixels distorted and
//! undistorted with a [`CameraCalibration`]'s `K` and coefficients.

use crate::calibration::CameraCalibration;
use nalgebra::Point2;
use opencv::calib3d;
use opencv::core::{Point2f, Vector};
use opencv::prelude::*;

/// Adds lens distortion to undistorted pixel points (the inverse of [`undistort`]):
/// each is taken back to its normalised ray by `K^-1` and projected through `K` and
/// the distortion (OpenCV `projectPoints` from the camera's own centre).
pub fn distort(
    points: &[Point2<f64>],
    cal: &CameraCalibration,
) -> opencv::Result<Vec<Point2<f64>>> {
    let Some(k_inv) = cal.k.try_inverse() else {
        return Err(opencv::Error::new(
            opencv::core::StsBadArg,
            "singular camera matrix",
        ));
    };
    let rays: Vector<opencv::core::Point3d> = points
        .iter()
        .map(|p| {
            let m = k_inv * nalgebra::Vector3::new(p.x, p.y, 1.0);
            opencv::core::Point3d::new(m.x / m.z, m.y / m.z, 1.0)
        })
        .collect();
    let zero = Mat::from_slice(&[0.0f64; 3])?.try_clone()?;
    let mut out = Vector::<opencv::core::Point2d>::new();
    calib3d::project_points(
        &rays,
        &zero,
        &zero,
        &cal.k_mat()?,
        &cal.distortion_mat()?,
        &mut out,
        &mut opencv::core::no_array(),
        0.0,
    )?;
    Ok(out.iter().map(|p| Point2::new(p.x, p.y)).collect())
}

/// Removes lens distortion from pixel points, returning undistorted pixels in the same
/// camera matrix (OpenCV `undistortPoints` with `P = K`).
pub fn undistort(
    points: &[Point2<f64>],
    cal: &CameraCalibration,
) -> opencv::Result<Vec<Point2<f64>>> {
    let src: Vector<Point2f> = points
        .iter()
        .map(|p| Point2f::new(p.x as f32, p.y as f32))
        .collect();
    let mut dst = Vector::<Point2f>::new();
    let k = cal.k_mat()?;
    calib3d::undistort_points(
        &src,
        &mut dst,
        &k,
        &cal.distortion_mat()?,
        &opencv::core::no_array(),
        &k,
    )?;
    Ok(dst
        .iter()
        .map(|p| Point2::new(f64::from(p.x), f64::from(p.y)))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `distort` undoes `undistort` to well under a pixel on a lens with barrel
    /// distortion, over the image.
    #[test]
    fn distort_inverts_undistort() {
        let cal = CameraCalibration {
            k: nalgebra::Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 256.0, 0.0, 0.0, 1.0),
            distortion: vec![-0.25, 0.08, 0.001, -0.0005, 0.0],
        };
        let raw: Vec<Point2<f64>> = (0..9)
            .flat_map(|i| {
                (0..7).map(move |j| {
                    Point2::new(20.0 + 75.0 * f64::from(i), 16.0 + 80.0 * f64::from(j))
                })
            })
            .collect();
        let back = distort(&undistort(&raw, &cal).unwrap(), &cal).unwrap();
        for (a, b) in raw.iter().zip(&back) {
            assert!((a - b).norm() < 0.05, "{a} -> {b}");
        }
    }
}
