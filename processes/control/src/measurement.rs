//! What the controller consumes from vision, one per camera frame.

use serde::{Deserialize, Serialize};
use vs_geometry::{Epipoles, PinholeCamera};
use vs_ipc_types::{EpipoleMeasurement, MeasurementStatus};

/// How step 3's `D` is formed from the features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeatureNorm {
    /// The paper's `D = sum_i ||p_a,i||^2 - ||p_d,i||^2` (its single-feature `D`,
    /// summed over the stacked features).
    Raw,
    /// The same with each image's centroid removed:
    /// `D = sum_i ||p_a,i - mean(p_a)||^2 - sum_i ||p_d,i - mean(p_d)||^2`.
    ///
    /// Departure from the paper, the default. A heading error `delta` shifts every
    /// feature by about `f delta`, which changes the raw `D` to first order: with the
    /// features `Z` metres ahead it moves step 3's equilibrium by about
    /// `delta Z^2 sum X_i / sum (X_i^2 + h_i^2)` (12 cm for 0.14 degrees at 14 m in
    /// the default scene). The spread about the centroid is invariant to that shift
    /// and still grows as `1 / Z^2` when the robot approaches.
    #[default]
    Centred,
}

/// The feature error of step 3 and the scale it is judged against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeatureError {
    /// `D`, m^2 (metric image-plane coordinates).
    pub d_m2: f64,
    /// `sum_i ||p_d,i||^2`, m^2: the desired features' squared norm, to make the
    /// convergence test independent of the scene.
    pub desired_norm_sq_m2: f64,
}

impl FeatureError {
    /// `D` from matched current and desired features in metric image-plane
    /// coordinates (metres), `[u, v]` each. `None` if the lists are empty or differ in
    /// length.
    pub fn from_points(
        current_m: &[[f64; 2]],
        desired_m: &[[f64; 2]],
        norm: FeatureNorm,
    ) -> Option<Self> {
        if current_m.is_empty() || current_m.len() != desired_m.len() {
            return None;
        }
        let spread = |pts: &[[f64; 2]]| {
            let n = pts.len() as f64;
            let (cu, cv) = match norm {
                FeatureNorm::Raw => (0.0, 0.0),
                FeatureNorm::Centred => (
                    pts.iter().map(|p| p[0]).sum::<f64>() / n,
                    pts.iter().map(|p| p[1]).sum::<f64>() / n,
                ),
            };
            pts.iter()
                .map(|p| (p[0] - cu).powi(2) + (p[1] - cv).powi(2))
                .sum::<f64>()
        };
        let desired = spread(desired_m);
        Some(Self {
            d_m2: spread(current_m) - desired,
            desired_norm_sq_m2: desired,
        })
    }
}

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

impl Measurement {
    /// The controller's view of a measurement on the wire; `None` if vision flagged
    /// it invalid, or if a flag or the status is not a valid value (garbage in shared
    /// memory): the control process then calls
    /// [`Controller::on_invalid_measurement`](crate::Controller::on_invalid_measurement).
    pub fn from_wire(m: &EpipoleMeasurement) -> Option<Self> {
        if m.status.get() != Some(MeasurementStatus::Valid) {
            return None;
        }
        let epipoles_defined = m.epipoles_defined.get()?;
        let desired_centre_behind = m.desired_centre_behind.get()?;
        let rotation_defined = m.rotation_defined.get()?;
        let feature_error_defined = m.feature_error_defined.get()?;
        Some(Self {
            epipoles: epipoles_defined.then_some(Epipoles {
                e_au_m: m.e_au_m,
                e_du_m: m.e_du_m,
                desired_centre_behind,
            }),
            heading_error_rad: rotation_defined.then_some(m.heading_error_rad),
            features: feature_error_defined.then_some(FeatureError {
                d_m2: m.d_m2,
                desired_norm_sq_m2: m.desired_norm_sq_m2,
            }),
            // Pixels become metric coordinates with the camera:
            // [`Measurement::from_wire_in_view`].
            feature_u_range_m: None,
            image_u_range_m: None,
        })
    }

    /// [`Measurement::from_wire`], with the features' and the image's horizontal
    /// extents from the current feature pixels and `camera` (the scene's camera, whose
    /// `K` vision measures in). What the control process and `vservo replay` use.
    pub fn from_wire_in_view(m: &EpipoleMeasurement, camera: &PinholeCamera) -> Option<Self> {
        let mut out = Self::from_wire(m)?;
        let count = (m.feature_count as usize).min(m.features_px.len());
        out.feature_u_range_m = feature_u_range(
            camera,
            m.features_px[..count]
                .iter()
                .map(|p| f64::from(p[0]))
                .filter(|u| u.is_finite()),
        );
        out.image_u_range_m = Some(image_u_range(camera));
        Some(out)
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
