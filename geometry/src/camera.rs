//! Pinhole camera: pixels, metric image-plane units and the field of view.

use nalgebra::{Point2, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a camera description was rejected.
#[derive(Debug, Error, PartialEq)]
pub enum CameraError {
    /// A focal length, image size or field of view is not a finite positive number.
    #[error("camera parameter `{0}` must be finite and positive")]
    NotPositive(&'static str),
    /// The horizontal field of view is not below 180 degrees.
    #[error("horizontal field of view must be below 180 degrees, got {0}")]
    FovTooWide(f64),
}

/// An ideal pinhole camera (no distortion) with pixel intrinsics `K` and the metric
/// focal distance `f` that the control laws use.
///
/// Metric image coordinates are `p_m = f * ((u - c_x) / f_x, (v - c_y) / f_y)`: the
/// point where the ray meets an image plane at distance `f`. The epipoles and the
/// feature norms of the paper live in these units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PinholeCamera {
    /// Horizontal focal length, pixels (`f k_u` in eq. 34).
    pub fx_px: f64,
    /// Vertical focal length, pixels (`f k_v`).
    pub fy_px: f64,
    /// Principal point `u_0`, pixels.
    pub cx_px: f64,
    /// Principal point `v_0`, pixels.
    pub cy_px: f64,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Metric focal distance of the image plane used by the control laws, metres.
    pub focal_length_m: f64,
}

/// The paper's metric focal distance, `f = 0.04 m` (Section 4).
pub const PAPER_FOCAL_LENGTH_M: f64 = 0.04;

impl PinholeCamera {
    /// A 640x480 camera with the given horizontal field of view and square pixels,
    /// principal point at the centre. The paper assumes 120 degrees (Section 3.2).
    pub fn from_horizontal_fov(
        horizontal_fov_deg: f64,
        width_px: u32,
        height_px: u32,
        focal_length_m: f64,
    ) -> Result<Self, CameraError> {
        if !(horizontal_fov_deg.is_finite() && horizontal_fov_deg > 0.0) {
            return Err(CameraError::NotPositive("horizontal_fov_deg"));
        }
        if horizontal_fov_deg >= 180.0 {
            return Err(CameraError::FovTooWide(horizontal_fov_deg));
        }
        let fx = f64::from(width_px) / 2.0 / (horizontal_fov_deg.to_radians() / 2.0).tan();
        Self::new(
            fx,
            fx,
            (f64::from(width_px) - 1.0) / 2.0,
            (f64::from(height_px) - 1.0) / 2.0,
            width_px,
            height_px,
            focal_length_m,
        )
    }

    /// 640x480 with a 120-degree horizontal field of view (the paper's assumption,
    /// Section 3.2; `f_x = 320 / tan 60 deg = 184.8 px`), `f = 0.04 m`: the
    /// simulator's and the simulated pipeline's default camera.
    pub fn wide_120() -> Self {
        let fx = 320.0 / 3f64.sqrt();
        Self {
            fx_px: fx,
            fy_px: fx,
            cx_px: 319.5,
            cy_px: 239.5,
            width_px: 640,
            height_px: 480,
            focal_length_m: PAPER_FOCAL_LENGTH_M,
        }
    }

    /// The paper's Kinect intrinsics, eq. (34): `f k_u = f k_v = 620.7 px`,
    /// `(u_0, v_0) = (319.5, 239.5) px`, 640x480. Its horizontal field of view is only
    /// about 55 degrees.
    pub fn paper_kinect() -> Self {
        Self {
            fx_px: 620.7,
            fy_px: 620.7,
            cx_px: 319.5,
            cy_px: 239.5,
            width_px: 640,
            height_px: 480,
            focal_length_m: PAPER_FOCAL_LENGTH_M,
        }
    }

    /// A camera from explicit intrinsics, validated.
    pub fn new(
        fx_px: f64,
        fy_px: f64,
        cx_px: f64,
        cy_px: f64,
        width_px: u32,
        height_px: u32,
        focal_length_m: f64,
    ) -> Result<Self, CameraError> {
        for (name, v) in [
            ("fx_px", fx_px),
            ("fy_px", fy_px),
            ("focal_length_m", focal_length_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CameraError::NotPositive(name));
            }
        }
        if width_px == 0 || height_px == 0 {
            return Err(CameraError::NotPositive("image size"));
        }
        if !(cx_px.is_finite() && cy_px.is_finite()) {
            return Err(CameraError::NotPositive("principal point"));
        }
        Ok(Self {
            fx_px,
            fy_px,
            cx_px,
            cy_px,
            width_px,
            height_px,
            focal_length_m,
        })
    }

    /// Metres on the metric image plane per horizontal pixel, `f / f_x`.
    pub fn metres_per_px(&self) -> f64 {
        self.focal_length_m / self.fx_px
    }

    /// Horizontal half field of view, radians, from the image bounds.
    pub fn half_fov_horizontal_rad(&self) -> f64 {
        let half_w = (f64::from(self.width_px) - 1.0 - self.cx_px).max(self.cx_px);
        (half_w / self.fx_px).atan()
    }

    /// Projects a point given in this camera's frame to pixels. `None` when the point
    /// is not in front of the camera.
    pub fn project_px(&self, p_cam: &Vector3<f64>) -> Option<Point2<f64>> {
        if !(p_cam.z > 0.0) {
            return None;
        }
        Some(Point2::new(
            self.cx_px + self.fx_px * p_cam.x / p_cam.z,
            self.cy_px + self.fy_px * p_cam.y / p_cam.z,
        ))
    }

    /// Converts pixels to metric image-plane coordinates (metres from the principal
    /// point at distance `f`).
    pub fn px_to_metric(&self, p_px: &Point2<f64>) -> Point2<f64> {
        Point2::new(
            self.px_u_to_metric(p_px.x),
            self.focal_length_m * (p_px.y - self.cy_px) / self.fy_px,
        )
    }

    /// Converts a horizontal pixel coordinate to the metric image plane, metres.
    pub fn px_u_to_metric(&self, u_px: f64) -> f64 {
        self.focal_length_m * (u_px - self.cx_px) / self.fx_px
    }

    /// Converts a horizontal metric image coordinate to pixels.
    pub fn metric_u_to_px(&self, u_m: f64) -> f64 {
        self.cx_px + u_m * self.fx_px / self.focal_length_m
    }

    /// Whether a pixel lies inside the image bounds.
    pub fn in_image(&self, p_px: &Point2<f64>) -> bool {
        p_px.x >= 0.0
            && p_px.y >= 0.0
            && p_px.x <= f64::from(self.width_px) - 1.0
            && p_px.y <= f64::from(self.height_px) - 1.0
    }

    /// Angular margin, degrees, by which a point in the camera frame lies inside the
    /// image: the smallest angle between its ray and the four borders of the view
    /// frustum. Negative when outside; `-90` or less when behind the camera.
    pub fn fov_margin_deg(&self, p_cam: &Vector3<f64>) -> f64 {
        if !(p_cam.z > 0.0) {
            return -90.0 - p_cam.z.abs().atan2(p_cam.x.hypot(p_cam.y)).to_degrees();
        }
        let left = (self.cx_px / self.fx_px).atan();
        let right = ((f64::from(self.width_px) - 1.0 - self.cx_px) / self.fx_px).atan();
        let top = (self.cy_px / self.fy_px).atan();
        let bottom = ((f64::from(self.height_px) - 1.0 - self.cy_px) / self.fy_px).atan();
        let az = (p_cam.x / p_cam.z).atan();
        let el = (p_cam.y / p_cam.z).atan();
        (right - az)
            .min(az + left)
            .min(bottom - el)
            .min(el + top)
            .to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn a_120_degree_camera_sees_exactly_to_60_degrees() {
        let cam = PinholeCamera::from_horizontal_fov(120.0, 640, 480, 0.04).unwrap();
        let edge = Vector3::new(60f64.to_radians().tan(), 0.0, 1.0);
        assert_abs_diff_eq!(cam.fov_margin_deg(&edge), 0.0, epsilon = 0.2);
        assert_abs_diff_eq!(
            cam.half_fov_horizontal_rad().to_degrees(),
            60.0,
            epsilon = 0.2
        );
    }

    #[test]
    fn pixels_and_metric_coordinates_agree() {
        let cam = PinholeCamera::paper_kinect();
        let p = Vector3::new(0.3, -0.2, 2.0);
        let px = cam.project_px(&p).unwrap();
        let m = cam.px_to_metric(&px);
        assert_abs_diff_eq!(m.x, 0.04 * 0.15, epsilon = 1e-12);
        assert_abs_diff_eq!(m.y, -0.04 * 0.1, epsilon = 1e-12);
        assert_abs_diff_eq!(cam.metric_u_to_px(m.x), px.x, epsilon = 1e-9);
    }

    #[test]
    fn invalid_parameters_are_rejected_by_name() {
        assert_eq!(
            PinholeCamera::from_horizontal_fov(190.0, 640, 480, 0.04),
            Err(CameraError::FovTooWide(190.0))
        );
        assert_eq!(
            PinholeCamera::new(f64::NAN, 1.0, 0.0, 0.0, 640, 480, 0.04),
            Err(CameraError::NotPositive("fx_px"))
        );
    }

    #[test]
    fn points_behind_the_camera_have_no_projection_and_negative_margin() {
        let cam = PinholeCamera::paper_kinect();
        let behind = Vector3::new(0.0, 0.0, -1.0);
        assert!(cam.project_px(&behind).is_none());
        assert!(cam.fov_margin_deg(&behind) <= -90.0);
    }
}
