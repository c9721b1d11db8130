//! What the controller consumes from vision, one per camera frame.

use serde::{Deserialize, Serialize};
use vs_geometry::Epipoles;

/// The feature error of step 3: `D = sum_i ||p_a,i||^2 - ||p_d,i||^2` (eq. 32's `D`,
/// summed over the stacked features) and the scale it is judged against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeatureError {
    /// `D`, m^2 (metric image-plane coordinates).
    pub d_m2: f64,
    /// `sum_i ||p_d,i||^2`, m^2: the desired features' squared norm, to make the
    /// convergence test independent of the scene.
    pub desired_norm_sq_m2: f64,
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
}
