//! Step 3's feature error `D` (eq. 32): computed by vision and by the simulator's
//! estimator, read by the controller.

use serde::{Deserialize, Serialize};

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
