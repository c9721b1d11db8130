//! A real image as a camera rolled about its optical axis would have taken it: the
//! image rotated about the principal point, with the calibration of the rolled camera.
//! Two views of a board rolled against each other by a known angle are what scores the
//! board-frame corner order ([`crate::board::corner_parity::order_in_board_frame`]) on real
//! images: the relative rotation of the rolled pair is known exactly.
//!
//! Exact only for a camera whose projection commutes with a roll: square pixels
//! (`fx = fy`, no skew) and a radially symmetric distortion (no tangential, thin-prism
//! or tilt terms). Any other calibration is refused rather than approximated.

use nalgebra::{Matrix3, Vector2};
use opencv::core::{Mat, MatTraitConst, Scalar, Size, BORDER_CONSTANT};
use opencv::imgproc;
use vs_imaging::calibration::CameraCalibration;

/// Distortion coefficients that a roll changes, by their index in OpenCV's list
/// (`k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 tau_x tau_y`): `p1 p2 s1..s4 tau_x tau_y`.
const NOT_ROLL_SYMMETRIC: [usize; 8] = [2, 3, 8, 9, 10, 11, 12, 13];

/// The rolled view.
pub struct RolledView {
    /// The rotated image, on a canvas that holds all of the original.
    pub image: Mat,
    /// The rolled camera's calibration: the same focal length and distortion, the
    /// principal point where the original's landed on the canvas.
    pub calibration: CameraCalibration,
    /// The roll as a rotation of camera coordinates, `X_rolled = roll * X`.
    pub roll: Matrix3<f64>,
}

/// Rotates `image` by `angle_rad` about the principal point of `cal` (positive turns
/// the image content from +x towards +y, clockwise on screen), onto a canvas just
/// large enough for the whole image, borders black. A roll of exactly 0 is the image
/// and calibration as they are: the canvas would otherwise resample it by the principal
/// point's fraction of a pixel.
pub fn roll_view(
    image: &Mat,
    cal: &CameraCalibration,
    angle_rad: f64,
) -> Result<RolledView, String> {
    if angle_rad == 0.0 {
        return Ok(RolledView {
            image: image.try_clone().map_err(|e| e.to_string())?,
            calibration: cal.clone(),
            roll: Matrix3::identity(),
        });
    }
    let k = cal.k;
    let (fx, fy) = (k[(0, 0)], k[(1, 1)]);
    if (fx - fy).abs() > 1e-9 * fx.abs() || k[(0, 1)] != 0.0 {
        return Err(format!(
            "a roll is an image rotation only with square pixels and no skew (fx {fx}, fy {fy}, skew {})",
            k[(0, 1)]
        ));
    }
    if let Some(i) = NOT_ROLL_SYMMETRIC
        .iter()
        .copied()
        .find(|&i| cal.distortion.get(i).is_some_and(|d| *d != 0.0))
    {
        return Err(format!(
            "distortion coefficient {i} is not radially symmetric: a roll changes it"
        ));
    }
    let (c, s) = (angle_rad.cos(), angle_rad.sin());
    let centre = Vector2::new(k[(0, 2)], k[(1, 2)]);
    let rotate = |p: Vector2<f64>| Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y);
    let (w, h) = (f64::from(image.cols()), f64::from(image.rows()));
    let corners = [
        (0.0, 0.0),
        (w - 1.0, 0.0),
        (0.0, h - 1.0),
        (w - 1.0, h - 1.0),
    ]
    .map(|(x, y)| rotate(Vector2::new(x, y) - centre));
    let min_x = corners.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let min_y = corners.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let max_x = corners
        .iter()
        .map(|p| p.x)
        .fold(f64::NEG_INFINITY, f64::max);
    let max_y = corners
        .iter()
        .map(|p| p.y)
        .fold(f64::NEG_INFINITY, f64::max);
    // Rounding noise (cos of a right angle is 6e-17, not 0) must not add a column.
    let (floor, ceil) = (|v: f64| (v + 1e-9).floor(), |v: f64| (v - 1e-9).ceil());
    let new_centre = Vector2::new(-floor(min_x), -floor(min_y));
    let size = Size::new(
        (ceil(max_x) - floor(min_x)) as i32 + 1,
        (ceil(max_y) - floor(min_y)) as i32 + 1,
    );
    // p' = Q (p - c) + c'
    let offset = new_centre - rotate(centre);
    let m =
        Mat::from_slice_2d(&[[c, -s, offset.x], [s, c, offset.y]]).map_err(|e| e.to_string())?;
    let mut rotated = Mat::default();
    imgproc::warp_affine(
        image,
        &mut rotated,
        &m,
        size,
        imgproc::INTER_LINEAR,
        BORDER_CONSTANT,
        Scalar::all(0.0),
    )
    .map_err(|e| e.to_string())?;
    let mut k_rolled = k;
    k_rolled[(0, 2)] = new_centre.x;
    k_rolled[(1, 2)] = new_centre.y;
    Ok(RolledView {
        image: rotated,
        calibration: CameraCalibration {
            k: k_rolled,
            distortion: cal.distortion.clone(),
        },
        roll: Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_a_roll_would_change_is_refused() {
        let img = Mat::new_rows_cols_with_default(40, 60, opencv::core::CV_8UC1, Scalar::all(0.0))
            .unwrap();
        let square = CameraCalibration {
            k: Matrix3::new(500.0, 0.0, 30.0, 0.0, 500.0, 20.0, 0.0, 0.0, 1.0),
            distortion: vec![0.1, 0.0, 0.0, 0.0, 0.0],
        };
        let rolled = roll_view(&img, &square, std::f64::consts::FRAC_PI_2).unwrap();
        assert_eq!((rolled.image.cols(), rolled.image.rows()), (40, 60));
        let mut non_square = square.clone();
        non_square.k[(1, 1)] = 510.0;
        assert!(roll_view(&img, &non_square, 1.0).is_err());
        let mut tangential = square.clone();
        tangential.distortion[2] = 1e-3;
        assert!(roll_view(&img, &tangential, 1.0)
            .err()
            .is_some_and(|e| e.contains("coefficient 2")));
    }

    #[test]
    fn a_point_lands_where_the_rolled_camera_projects_it() {
        let cal = CameraCalibration {
            k: Matrix3::new(500.0, 0.0, 30.5, 0.0, 500.0, 20.25, 0.0, 0.0, 1.0),
            distortion: vec![0.0; 5],
        };
        let mut img =
            Mat::new_rows_cols_with_default(41, 61, opencv::core::CV_8UC1, Scalar::all(0.0))
                .unwrap();
        *opencv::core::MatTrait::at_2d_mut::<u8>(&mut img, 5, 50).unwrap() = 255;
        let angle = 0.75 * std::f64::consts::PI;
        let rolled = roll_view(&img, &cal, angle).unwrap();
        // The pixel's ray, rolled, projected with the rolled K.
        let ray = cal.k.try_inverse().unwrap() * nalgebra::Vector3::new(50.0, 5.0, 1.0);
        let p = rolled.calibration.k * (rolled.roll * ray);
        let (x, y) = ((p.x / p.z).round() as i32, (p.y / p.z).round() as i32);
        let mut brightest = (0u8, 0, 0);
        for r in 0..rolled.image.rows() {
            for c in 0..rolled.image.cols() {
                let v = *rolled.image.at_2d::<u8>(r, c).unwrap();
                if v > brightest.0 {
                    brightest = (v, c, r);
                }
            }
        }
        assert!(
            (brightest.1 - x).abs() <= 1 && (brightest.2 - y).abs() <= 1,
            "{brightest:?} vs ({x}, {y})"
        );
    }
}
