//! A view turned about its camera centre: a real image becomes a second real view with
//! known geometry. A rotation `R_w` of a camera about its centre maps its image by the
//! homography `K R_w K^-1` exactly, whatever the scene's depth, so a pair `(R, t)`
//! with its second image turned is the pair `(R_w R, R_w t)`. A zoom (the focal
//! length scaled) maps it by `K' K^-1` and leaves the pose as it is.

use nalgebra::{Matrix3, Vector3};
use opencv::core::Mat;
use opencv::prelude::*;
use vs_imaging::calibration::CameraCalibration;

/// The camera rotation `R_w = R_z(roll) R_y(yaw) R_x(pitch)`, degrees, in the camera
/// frame (`x` right, `y` down, `z` forward).
pub fn camera_rotation(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Matrix3<f64> {
    let r = |axis: Vector3<f64>, deg: f64| {
        nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians())
            .into_inner()
    };
    r(Vector3::z(), roll_deg) * r(Vector3::y(), yaw_deg) * r(Vector3::x(), pitch_deg)
}

/// The view of camera `k` turned by `r_w` about its centre: `K R_w K^-1` applied to
/// the image (bilinear), on a canvas of the same size. A singular `k` is an error.
pub fn turned_view(img: &Mat, k: &Matrix3<f64>, r_w: &Matrix3<f64>) -> opencv::Result<Mat> {
    warped(img, &(k * r_w * inverse(k)?))
}

/// The view of camera `cal` zoomed by `scale` about its principal point (focal lengths
/// times `scale`), on a canvas of the same size, and the zoomed camera's calibration.
/// Exact for an image without distortion (a rectified pair's).
pub fn zoomed_view(
    img: &Mat,
    cal: &CameraCalibration,
    scale: f64,
) -> opencv::Result<(Mat, CameraCalibration)> {
    let mut zoomed = cal.clone();
    for (i, j) in [(0, 0), (0, 1), (1, 1)] {
        zoomed.k[(i, j)] *= scale;
    }
    let view = warped(img, &(zoomed.k * inverse(&cal.k)?))?;
    Ok((view, zoomed))
}

fn inverse(k: &Matrix3<f64>) -> opencv::Result<Matrix3<f64>> {
    k.try_inverse()
        .ok_or_else(|| opencv::Error::new(opencv::core::StsBadArg, "singular camera matrix K"))
}

/// `img` mapped by the homography `h` (bilinear), on a canvas of the same size.
fn warped(img: &Mat, h: &Matrix3<f64>) -> opencv::Result<Mat> {
    let rows: Vec<[f64; 3]> = (0..3).map(|i| [h[(i, 0)], h[(i, 1)], h[(i, 2)]]).collect();
    let mut out = Mat::default();
    opencv::imgproc::warp_perspective(
        img,
        &mut out,
        &Mat::from_slice_2d(&rows)?,
        img.size()?,
        opencv::imgproc::INTER_LINEAR,
        opencv::core::BORDER_CONSTANT,
        opencv::core::Scalar::all(0.0),
    )?;
    Ok(out)
}
