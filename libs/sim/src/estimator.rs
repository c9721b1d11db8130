//! The hook between the camera and the controller: an [`Estimator`] turns one frame
//! of image points into a controller [`Measurement`]. The simulator's default is
//! [`GeometricEstimator`] (exact epipoles from the true pose, plus pixel noise); the
//! vision library plugs in here with epipoles estimated from the points alone.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use thiserror::Error;
use vs_geometry::{epipoles, Epipoles, PinholeCamera, Pose2};
use vs_geometry::{FeatureError, FeatureNorm};
use vs_laws::measurement;
use vs_laws::Measurement;

/// Why a frame yields no measurement.
#[derive(Debug, Clone, Copy, Error, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoMeasurement {
    /// At least one feature is behind the camera or outside the image.
    #[error("features left the field of view")]
    FeaturesOutOfView,
    /// The estimator could not produce the measurement.
    #[error("estimation failed")]
    EstimationFailed,
}

/// One camera frame as the estimator sees it.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Capture time, seconds since the start of the run.
    pub t_s: f64,
    /// Feature pixels in the current image (noise included), in scene order.
    pub points_px: &'a [nalgebra::Point2<f64>],
    /// Feature pixels in the desired image, in the same order.
    pub desired_px: &'a [nalgebra::Point2<f64>],
    /// The camera.
    pub camera: &'a PinholeCamera,
    /// The robot's true pose at capture: for estimators that stand in for vision; a
    /// real estimator must not read it.
    pub true_pose: Pose2,
}

/// Turns frames into measurements.
pub trait Estimator {
    /// Estimates the controller's inputs from one frame.
    fn estimate(
        &mut self,
        frame: &Frame<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Measurement, NoMeasurement>;
}

/// Step 3's `D` from matched pixel lists, in metric image-plane units.
pub fn feature_error(
    camera: &PinholeCamera,
    current_px: &[nalgebra::Point2<f64>],
    desired_px: &[nalgebra::Point2<f64>],
    norm: FeatureNorm,
) -> Option<FeatureError> {
    let metric = |pts: &[nalgebra::Point2<f64>]| {
        pts.iter()
            .map(|p| camera.px_to_metric(p))
            .map(|m| [m.x, m.y])
            .collect::<Vec<_>>()
    };
    FeatureError::from_points(&metric(current_px), &metric(desired_px), norm)
}

/// Exact epipoles and heading from the true pose, with Gaussian noise of
/// `epipole_noise_px` pixels on each epipole and the equivalent angle on the heading;
/// `D` from the (noisy) feature pixels. Stands in for vision until the vision library
/// estimates these from the points.
#[derive(Debug, Clone, Copy)]
pub struct GeometricEstimator {
    /// Standard deviation of the noise on each epipole, pixels.
    pub epipole_noise_px: f64,
    /// How `D` is formed.
    pub feature_norm: FeatureNorm,
}

impl Estimator for GeometricEstimator {
    fn estimate(
        &mut self,
        frame: &Frame<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Measurement, NoMeasurement> {
        let cam = frame.camera;
        let f = cam.focal_length_m;
        let sigma_m = self.epipole_noise_px * cam.metres_per_px();
        let mut noise = |sigma: f64| {
            if sigma > 0.0 {
                Normal::new(0.0, sigma)
                    .map(|n| n.sample(rng))
                    .unwrap_or(0.0)
            } else {
                0.0
            }
        };
        let epipoles = epipoles::by_projection(&frame.true_pose, f)
            .ok()
            .map(|e| Epipoles {
                e_au_m: e.e_au_m + noise(sigma_m),
                e_du_m: e.e_du_m + noise(sigma_m),
                desired_centre_behind: e.desired_centre_behind,
            });
        let heading =
            frame.true_pose.heading_error_rad() + noise(self.epipole_noise_px / cam.fx_px);
        Ok(Measurement {
            epipoles,
            heading_error_rad: Some(heading),
            features: feature_error(cam, frame.points_px, frame.desired_px, self.feature_norm),
            feature_u_range_m: measurement::feature_u_range(
                cam,
                frame.points_px.iter().map(|p| p.x),
            ),
            image_u_range_m: Some(measurement::image_u_range(cam)),
        })
    }
}

/// Adds independent Gaussian noise of `sigma_px` to each coordinate.
pub fn add_pixel_noise(points: &mut [nalgebra::Point2<f64>], sigma_px: f64, rng: &mut ChaCha8Rng) {
    if sigma_px <= 0.0 {
        return;
    }
    let Ok(n) = Normal::new(0.0, sigma_px) else {
        return;
    };
    for p in points {
        p.x += n.sample(rng);
        p.y += n.sample(rng);
    }
}
