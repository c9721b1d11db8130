//! The current view turned upright against the desired one, and brought to its
//! scale, for pairs whose cameras are rolled against each other about the optical
//! axis or see the scene at different scales.
//!
//! Why: the natural path's neighbourhood filter ([`crate::natural::neighbour_support`]) asks
//! neighbouring matches to move by the same vector, and its sub-pixel step
//! ([`crate::natural::subpixel_match`]) compares patches that are not turned. Both hold while
//! the views are turned by at most about `atan(0.25)` = 14 degrees (the filter's slope)
//! against each other; past that, a rolled pair kept 4 to 50 of about 300 matches and
//! gave no pose or a wrong one (`docs/RESULTS.md`). The view is turned back instead,
//! by ORB's common turn ([`crate::natural::orb_matcher::PutativeMatches::common_motion`]), as a
//! virtual camera rolled about its centre: a pure rotation of the camera, so the
//! pose of the turned view gives the original's exactly, for any calibration. A
//! scale (a zoom, or a step along the optical axis seen from afar) breaks the filter
//! the same way past 25%; the virtual camera's focal length takes it out, by the
//! median ratio of ORB's keypoint sizes.
//!
//! The turned view is undistorted (the virtual camera has square pixels and no
//! distortion): OpenCV's `initUndistortRectifyMap` with the roll as the rectifying
//! rotation.

use crate::two_view::chessboard_pair::{pixel, TwoView};
use nalgebra::{Matrix3, Point2, Vector3};
use opencv::calib3d;
use opencv::core::{Mat, MatTraitConst, Scalar, Size, BORDER_CONSTANT, CV_32FC1};
use opencv::imgproc;
use vs_estimators::pose_error::rotation_rows;
use vs_imaging::calibration::CameraCalibration;

/// A roll of at most this much between the views is matched as it is, degrees: the
/// neighbourhood filter's slope (0.25 px of displacement per px of separation)
/// absorbs a turn of up to `atan(0.25)` = 14 degrees.
pub const MAX_UNTURNED_DEG: f64 = 4.0;

/// A scale of at most this much between the views (either way) is matched as it is:
/// the filter's slope absorbs 25%.
pub const MAX_UNSCALED: f64 = 1.1;

/// The turned view.
pub struct UprightView {
    /// The image of the virtual camera, on a canvas that holds all of the original.
    pub image: Mat,
    /// Its calibration: the mean focal length of the original, square pixels, no
    /// distortion.
    pub calibration: CameraCalibration,
    /// The roll from the original camera to the virtual one, `X_virtual = roll * X`.
    pub roll: Matrix3<f64>,
    /// The image's scale against the original: the virtual focal length over the
    /// original's mean one.
    pub scale: f64,
}

/// `image` (of a camera `cal`) as the camera rolled by `-turn_rad`, its focal length
/// divided by `scale`, would have taken it: content turned by `turn_rad` against the
/// desired view (positive from +x towards +y) and `scale` times as large is upright
/// and at the desired view's scale again.
pub fn upright_view(
    image: &Mat,
    cal: &CameraCalibration,
    turn_rad: f64,
    scale: f64,
) -> Result<UprightView, String> {
    let err = |e: opencv::Error| format!("turning the view upright: {e}");
    let (c, s) = ((-turn_rad).cos(), (-turn_rad).sin());
    let roll = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    let focal = 0.5 * (cal.k[(0, 0)] + cal.k[(1, 1)]) / scale;
    let k0 = Matrix3::new(focal, 0.0, 0.0, 0.0, focal, 0.0, 0.0, 0.0, 1.0);
    let (w, h) = (image.cols(), image.rows());
    if w < 2 || h < 2 {
        return Err(format!("turning the view upright: a {w}x{h} image"));
    }
    // The canvas holds the image's corners as a pinhole camera without distortion
    // would turn them: undistorting the border itself diverges where a view is
    // already padded (a rolled view's black corners lie far outside the lens's
    // calibrated field).
    let k_inv = cal
        .k
        .try_inverse()
        .ok_or_else(|| "turning the view upright: a singular camera matrix".to_string())?;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (x, y) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
        let p = k0 * (roll * (k_inv * Vector3::new(f64::from(x), f64::from(y), 1.0)));
        let p = [p.x / p.z, p.y / p.z];
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    let mat3 = |m: &Matrix3<f64>| {
        Mat::from_slice_2d(&[
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ])
    };
    let (k, dist, roll_mat) = (
        cal.k_mat().map_err(err)?,
        cal.distortion_mat().map_err(err)?,
        mat3(&roll).map_err(err)?,
    );
    let side = |i: usize| hi[i].ceil() - lo[i].floor() + 1.0;
    let mut k_new = k0;
    k_new[(0, 2)] = -lo[0].floor();
    k_new[(1, 2)] = -lo[1].floor();
    let size = Size::new(side(0) as i32, side(1) as i32);
    let (mut map_x, mut map_y) = (Mat::default(), Mat::default());
    calib3d::init_undistort_rectify_map(
        &k,
        &dist,
        &roll_mat,
        &mat3(&k_new).map_err(err)?,
        size,
        CV_32FC1,
        &mut map_x,
        &mut map_y,
    )
    .map_err(err)?;
    let mut turned = Mat::default();
    imgproc::remap(
        image,
        &mut turned,
        &map_x,
        &map_y,
        imgproc::INTER_LINEAR,
        BORDER_CONSTANT,
        Scalar::all(0.0),
    )
    .map_err(err)?;
    Ok(UprightView {
        image: turned,
        calibration: CameraCalibration {
            k: k_new,
            distortion: vec![0.0; 5],
        },
        roll,
        scale: 1.0 / scale,
    })
}

impl UprightView {
    /// Undistorted pixels of the virtual camera as undistorted pixels of the original
    /// one (its camera matrix `k_original`): `K roll^T K_virtual^-1 x`, exact.
    pub fn undistorted_back(
        &self,
        points: &[Point2<f64>],
        k_original: &Matrix3<f64>,
    ) -> Vec<Point2<f64>> {
        let Some(k_virtual_inv) = self.calibration.k.try_inverse() else {
            return vec![];
        };
        let h = k_original * self.roll.transpose() * k_virtual_inv;
        points
            .iter()
            .map(|p| {
                let q = h * Vector3::new(p.x, p.y, 1.0);
                Point2::new(q.x / q.z, q.y / q.z)
            })
            .collect()
    }
}

/// The pair's view `of_upright` (between the virtual cameras `left` and `right`) as
/// the original cameras' view: `R = roll_right^T R' roll_left`, `t = roll_right^T t'`,
/// the epipoles in the original cameras' own undistorted pixels (`k_left`,
/// `k_right`). The counts do not change; the reason says how the right view was
/// turned and scaled.
pub fn turned_back(
    of_upright: TwoView,
    (left, right): (&UprightView, &UprightView),
    (k_left, k_right): (&Matrix3<f64>, &Matrix3<f64>),
) -> TwoView {
    let (roll_left, roll_right) = (&left.roll, &right.roll);
    let rotation = of_upright
        .rotation
        .map(|rows| roll_right.transpose() * Matrix3::from_row_slice(&rows.concat()) * roll_left);
    let t = of_upright
        .translation_dir
        .map(|t| roll_right.transpose() * Vector3::from(t));
    let relative = roll_right * roll_left.transpose();
    let turn_deg = relative[(1, 0)].atan2(relative[(0, 0)]).to_degrees();
    let note = format!(
        "the right view was turned by {turn_deg:.1} deg about its optical axis and scaled by {:.2} against the left before matching (ORB's common turn and scale)",
        right.scale / left.scale
    );
    let epipole_left = match (rotation, t) {
        (Some(r), Some(t)) => pixel(&(k_left * (-(r.transpose() * t)))),
        _ => None,
    };
    TwoView {
        rotation: rotation.map(|r| rotation_rows(&r)),
        translation_dir: t.map(|t| [t.x, t.y, t.z]),
        epipole_left_px: epipole_left,
        epipole_right_px: t.and_then(|t| pixel(&(k_right * t))),
        reason: Some(match of_upright.reason {
            Some(r) => format!("{r}; {note}"),
            None => note,
        }),
        ..of_upright
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_imaging::distortion::{distort, undistort};

    fn calibration() -> CameraCalibration {
        CameraCalibration {
            k: Matrix3::new(520.0, 0.0, 318.0, 0.0, 515.0, 243.0, 0.0, 0.0, 1.0),
            distortion: vec![-0.2, 0.05, 1e-3, -5e-4, 0.0],
        }
    }

    /// A pixel of the original lands where the virtual camera projects its ray.
    #[test]
    fn a_pixel_lands_where_the_rolled_virtual_camera_sees_its_ray() {
        let cal = calibration();
        let img =
            Mat::new_rows_cols_with_default(480, 640, opencv::core::CV_8UC1, Scalar::all(0.0))
                .unwrap();
        let turn = 100f64.to_radians();
        let up = upright_view(&img, &cal, turn, 1.0).unwrap();
        let raw = [Point2::new(100.0, 80.0), Point2::new(500.0, 400.0)];
        let und = undistort(&raw, &cal).unwrap();
        for (r, u) in raw.iter().zip(&und) {
            let ray = cal.k.try_inverse().unwrap() * Vector3::new(u.x, u.y, 1.0);
            let q = up.calibration.k * (up.roll * ray);
            let q = Point2::new(q.x / q.z, q.y / q.z);
            assert!(q.x >= 0.0 && q.y >= 0.0);
            assert!(q.x < f64::from(up.image.cols()) && q.y < f64::from(up.image.rows()));
            // And back: the virtual pixel's ray, rolled back, distorts onto the original.
            let back = up.roll.transpose()
                * (up.calibration.k.try_inverse().unwrap() * Vector3::new(q.x, q.y, 1.0));
            let p = cal.k * (back / back.z);
            let d = distort(&[Point2::new(p.x, p.y)], &cal).unwrap()[0];
            assert!((d - r).norm() < 1e-3, "{d} against {r}");
        }
    }

    /// The pose found against the upright view is turned back to the original's.
    #[test]
    fn a_pose_against_the_upright_view_turns_back_to_the_original() {
        let cal = calibration();
        let r = crate::two_view::turned_view::camera_rotation(4.0, -2.0, 30.0);
        let t = Vector3::new(-0.9, 0.1, 0.2).normalize();
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let roll = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let (r_up, t_up) = (roll * r, roll * t);
        let view = TwoView {
            rotation: Some(rotation_rows(&r_up)),
            translation_dir: Some([t_up.x, t_up.y, t_up.z]),
            ..TwoView::failed(String::new())
        };
        let virtual_camera = |roll: Matrix3<f64>, scale: f64| UprightView {
            image: Mat::default(),
            calibration: cal.clone(),
            roll,
            scale,
        };
        let back = turned_back(
            view,
            (
                &virtual_camera(Matrix3::identity(), 0.9),
                &virtual_camera(roll, 0.72),
            ),
            (&cal.k, &cal.k),
        );
        let r_back = Matrix3::from_row_slice(&back.rotation.unwrap().concat());
        assert!((r_back - r).norm() < 1e-12);
        assert!((Vector3::from(back.translation_dir.unwrap()) - t).norm() < 1e-12);
        let (e_left, e_right) = (
            back.epipole_left_px.unwrap(),
            back.epipole_right_px.unwrap(),
        );
        let (at_left, at_right) = (cal.k * (-(r.transpose() * t)), cal.k * t);
        assert!((e_left[1] - at_left.y / at_left.z).abs() < 1e-9);
        assert!((e_right[0] - at_right.x / at_right.z).abs() < 1e-9);
        let reason = back.reason.unwrap();
        assert!(
            reason.contains("17.2 deg") && reason.contains("scaled by 0.80"),
            "{reason}"
        );
    }
}
