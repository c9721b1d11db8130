//! What the controller consumes from vision, one per camera frame.

use serde::{Deserialize, Serialize};
use vs_geometry::{Epipoles, FeatureError, PinholeCamera};

/// One camera frame's worth of measurements. Any part may be missing; the controller
/// stops the robot when the part its current step needs is missing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// The epipoles and the cheirality bit; `None` where the epipolar geometry is
    /// undefined (Remark 1) or was not estimated.
    pub epipoles: Option<Epipoles>,
    /// Heading error `theta - pi/2`, radians, from the homography between the views
    /// (Remark 1): the place where the vision library supplies the rotation `R`.
    pub heading_error_rad: Option<f64>,
    /// The step-3 feature error.
    pub features: Option<FeatureError>,
    /// The smallest and largest horizontal coordinate of the current features on the
    /// metric image plane, metres: how far the reversing step 2 may turn before one
    /// leaves the view ([`crate::reverse::ReversePlan`]). `None`: not measured.
    #[serde(default)]
    pub feature_u_range_m: Option<[f64; 2]>,
    /// The image's own horizontal extent on the metric image plane, `[u at the left
    /// edge, u at the right edge]`, metres: where a feature leaves the view
    /// ([`crate::view_guard`]). `None`: not known.
    #[serde(default)]
    pub image_u_range_m: Option<[f64; 2]>,
}

/// The age, s, at `now_ns` of a measurement captured at `capture_ns` (both ns of
/// `CLOCK_MONOTONIC`): infinite when there is no capture stamp (0) or it is later than
/// now (not from this clock), so that such a measurement is never fresh. What the
/// control process passes to
/// [`Controller::tick_with_measurement_age`](crate::Controller::tick_with_measurement_age),
/// and `vservo replay` recomputes from the recorded stamps.
pub fn measurement_age_s(capture_ns: u64, now_ns: u64) -> f64 {
    if capture_ns == 0 || capture_ns > now_ns {
        f64::INFINITY
    } else {
        (now_ns - capture_ns) as f64 * 1e-9
    }
}

/// `[min, max]` of the horizontal metric coordinate of the pixels' `u`s, metres;
/// `None` for no pixel.
pub fn feature_u_range(
    camera: &PinholeCamera,
    u_px: impl IntoIterator<Item = f64>,
) -> Option<[f64; 2]> {
    u_px.into_iter()
        .map(|u| camera.px_u_to_metric(u))
        .fold(None, |acc: Option<[f64; 2]>, u| {
            Some(acc.map_or([u, u], |[lo, hi]| [lo.min(u), hi.max(u)]))
        })
}

/// The image's horizontal extent on the metric plane, metres: the centres of its
/// first and last pixel columns.
pub fn image_u_range(camera: &PinholeCamera) -> [f64; 2] {
    [
        camera.px_u_to_metric(0.0),
        camera.px_u_to_metric(f64::from(camera.width_px) - 1.0),
    ]
}
