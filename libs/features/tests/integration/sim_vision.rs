//! The simulator's estimator hook served by [`EpipolarMeasurer`]: the epipoles,
//! rotation and cheirality come from the frame's noisy image points, not the true pose.
//! Shared by the closed-loop test and the `closed_loop_vision` example.

use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use vs_estimators::epipolar_measurement::{EpipolarConfig, EpipolarMeasurer, EpipolarModel};
use vs_geometry::FeatureNorm;
use vs_geometry::{epipoles, Epipoles};
use vs_laws::Measurement;
use vs_sim::estimator::feature_error;
use vs_sim::{Estimator, Frame, NoMeasurement};

/// Estimation errors on one frame near the desired axis, against the true pose.
#[derive(Debug, Clone, Copy)]
pub struct FrameError {
    /// `e_au` error, pixels.
    pub e_au_px: f64,
    /// `e_du` error, pixels.
    pub e_du_px: f64,
    /// Heading error, radians.
    pub heading_rad: f64,
}

/// Vision on the simulator's frames.
#[derive(Default)]
pub struct EstimatedVision {
    measurer: Option<EpipolarMeasurer>,
    /// Frames per model used.
    pub models: BTreeMap<EpipolarModel, usize>,
    /// Errors on the frames with both true epipoles within 2e-3 m (9 px) of the centre,
    /// 2 m or more from the goal: where steps 1 and 2 end.
    pub near_axis: Vec<FrameError>,
    /// (estimated, true) heading of the first frame.
    pub first_heading: Option<(f64, f64)>,
}

impl Estimator for EstimatedVision {
    fn estimate(
        &mut self,
        frame: &Frame<'_>,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Measurement, NoMeasurement> {
        let cam = frame.camera;
        let features = feature_error(cam, frame.points_px, frame.desired_px, FeatureNorm::Centred);
        let k = nalgebra::Matrix3::new(
            cam.fx_px, 0.0, cam.cx_px, 0.0, cam.fy_px, cam.cy_px, 0.0, 0.0, 1.0,
        );
        let cfg = EpipolarConfig {
            focal_length_m: cam.focal_length_m,
            ..EpipolarConfig::default()
        };
        let measurer = self
            .measurer
            .get_or_insert_with(|| EpipolarMeasurer::new(k, cfg));
        let Ok(out) = measurer.measure(frame.desired_px, frame.points_px) else {
            // Step 3 needs only the features.
            return Ok(Measurement {
                epipoles: None,
                heading_error_rad: None,
                features,
                feature_u_range_m: None,
                image_u_range_m: None,
            });
        };
        *self.models.entry(out.model).or_default() += 1;
        let estimated = match (out.e_au_m, out.e_du_m) {
            (Some(e_au_m), Some(e_du_m)) => Some(Epipoles {
                e_au_m,
                e_du_m,
                desired_centre_behind: out.desired_centre_behind,
            }),
            _ => None,
        };
        let true_heading = frame.true_pose.heading_error_rad();
        self.first_heading
            .get_or_insert((out.heading_error_rad, true_heading));
        let truth = epipoles::by_projection(&frame.true_pose, cam.focal_length_m).ok();
        if let (Some(e), Some(t)) = (estimated, truth) {
            if t.e_au_m.abs() < 2e-3 && t.e_du_m.abs() < 2e-3 && frame.true_pose.y_m >= 2.0 {
                let px = cam.fx_px / cam.focal_length_m;
                self.near_axis.push(FrameError {
                    e_au_px: (e.e_au_m - t.e_au_m) * px,
                    e_du_px: (e.e_du_m - t.e_du_m) * px,
                    heading_rad: out.heading_error_rad - true_heading,
                });
            }
        }
        Ok(Measurement {
            epipoles: estimated,
            heading_error_rad: Some(out.heading_error_rad),
            features,
            feature_u_range_m: None,
            image_u_range_m: None,
        })
    }
}

/// The median of `|values|`; NaN if empty.
pub fn median_abs(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.map(f64::abs).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}
