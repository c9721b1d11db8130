//! Keeping the target in view during step 2: a bound on the turn rate of eq. (30).
//!
//! The paper keeps the features in view by assumption (Section 3.2, Fig. 5): they lie
//! where the views at the start and at the end of step 2 overlap. That does not bound
//! the views in between. From a start far to the side, eq. (30) turns the robot
//! towards the desired axis while `e_du` converges faster than `e_au`: from
//! (-2.46, 0.66) with the board of `configs/sim.toml` 14 m ahead, the heading reached
//! 39 degrees (51 off the axis) 4.4 m out and the board's near edge left the
//! 120-degree view (`SCENE=board cargo run --release -p vs-sim --example trace --
//! -2.46 0.66 0.2928`). Not in the paper.
//!
//! The bound is a control barrier on each extreme feature. A rotation `omega` moves
//! every image point by `du/dt = (u^2 + f^2) / f * omega` (eq. 19's rotational term,
//! which holds for any image point, not only the epipole). With `h_hi = u_hi - u_max`
//! the room left on the right and `h_lo = u_min - u_lo` on the left, the guard asks
//! `dh/dt >= -k h` of both:
//!
//! ```text
//! -k h_lo f / (u_min^2 + f^2)  <=  omega  <=  k h_hi f / (u_max^2 + f^2)
//! ```
//!
//! so the features approach the margin no faster than exponentially and never cross
//! it through the turn; where one already has, the bound turns the robot back. The
//! law's `v` is left as it is: the robot still drives towards the axis, and
//! [`crate::Phase::AlignRotation`] removes the heading the bound left. The
//! translation's own image motion (`u v / Z`, about a tenth of the rotation's here)
//! is not modelled; the margin absorbs it.

use serde::{Deserialize, Serialize};
use vs_geometry::Twist;

/// The guard's settings (`[control.law.step2.view_guard]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViewGuardConfig {
    /// Every feature is kept at least this far inside the image's horizontal edges,
    /// degrees of bearing. 0 turns the guard off (the paper's and ref. [6]'s presets,
    /// which reproduce the laws as published). Tuned: 8 (the board's corners are
    /// half a square inside its drawn edge, and detection needs its quiet zone).
    pub margin_deg: f64,
    /// `k`, 1/s: how fast a feature may approach the margin. Tuned: 3.
    pub gain_per_s: f64,
}

impl Default for ViewGuardConfig {
    fn default() -> Self {
        Self {
            margin_deg: 8.0,
            gain_per_s: 3.0,
        }
    }
}

impl ViewGuardConfig {
    /// The guard that does nothing.
    pub const OFF: Self = Self {
        margin_deg: 0.0,
        gain_per_s: 3.0,
    };

    /// Whether the guard acts.
    pub fn enabled(&self) -> bool {
        self.margin_deg > 0.0
    }

    /// The turn-rate interval `[omega_min, omega_max]`, rad/s, that keeps features
    /// spanning `feature_u_m = [u_min, u_max]` inside the image `image_u_m = [u_lo,
    /// u_hi]` less the margin (metric image plane, metres, focal distance `f_m`).
    /// Where the features are wider than the allowed window the interval is the one
    /// turn rate that centres them.
    pub fn turn_rate_bounds(
        &self,
        feature_u_m: [f64; 2],
        image_u_m: [f64; 2],
        f_m: f64,
    ) -> [f64; 2] {
        let margin = self.margin_deg.to_radians();
        let lo = f_m * ((image_u_m[0] / f_m).atan() + margin).tan();
        let hi = f_m * ((image_u_m[1] / f_m).atan() - margin).tan();
        let [u_min, u_max] = feature_u_m;
        let k = self.gain_per_s;
        let omega_min = -k * (u_min - lo) * f_m / (u_min * u_min + f_m * f_m);
        let omega_max = k * (hi - u_max) * f_m / (u_max * u_max + f_m * f_m);
        if omega_min <= omega_max {
            [omega_min, omega_max]
        } else {
            let mid = 0.5 * (omega_min + omega_max);
            [mid, mid]
        }
    }

    /// `law` with its turn rate clamped to [`Self::turn_rate_bounds`]; unchanged when
    /// the guard is off or either range is unknown.
    pub fn apply(
        &self,
        law: Twist,
        feature_u_m: Option<[f64; 2]>,
        image_u_m: Option<[f64; 2]>,
        f_m: f64,
    ) -> Twist {
        let (true, Some(features), Some(image)) = (self.enabled(), feature_u_m, image_u_m) else {
            return law;
        };
        let [omega_min, omega_max] = self.turn_rate_bounds(features, image, f_m);
        Twist::new(law.v_m_s, law.omega_rad_s.clamp(omega_min, omega_max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: f64 = 0.04;
    /// The 120-degree camera: `u = +-f tan(60 deg)`.
    fn image() -> [f64; 2] {
        let w = F * 60f64.to_radians().tan();
        [-w, w]
    }

    #[test]
    fn features_well_inside_leave_the_law_alone() {
        let g = ViewGuardConfig::default();
        let law = Twist::new(1.0, -0.3);
        assert_eq!(g.apply(law, Some([-0.005, 0.005]), Some(image()), F), law);
    }

    #[test]
    fn a_turn_that_would_push_a_feature_out_is_slowed_to_the_barrier() {
        let g = ViewGuardConfig::default();
        // The left-most feature 50 deg left, 2 deg from the 8-degree margin; a right
        // turn (omega < 0) moves every feature further left.
        let u_min = -F * 50f64.to_radians().tan();
        let out = g.apply(Twist::new(1.0, -0.5), Some([u_min, 0.0]), Some(image()), F);
        assert_eq!(out.v_m_s, 1.0, "v is the law's");
        assert!(out.omega_rad_s > -0.5 && out.omega_rad_s < 0.0, "{out:?}");
        // At the barrier: du/dt = -k h.
        let lo = -F * 52f64.to_radians().tan();
        let du_dt = (u_min * u_min + F * F) / F * out.omega_rad_s;
        assert!((du_dt + g.gain_per_s * (u_min - lo)).abs() < 1e-12);
        // A turn the other way is not touched.
        let away = Twist::new(1.0, 0.5);
        assert_eq!(g.apply(away, Some([u_min, 0.0]), Some(image()), F), away);
    }

    #[test]
    fn a_feature_past_the_margin_is_turned_back() {
        let g = ViewGuardConfig::default();
        let u_max = F * 57f64.to_radians().tan();
        let out = g.apply(Twist::new(0.5, 0.0), Some([0.0, u_max]), Some(image()), F);
        assert!(
            out.omega_rad_s < 0.0,
            "turns right, moving features left: {out:?}"
        );
    }

    #[test]
    fn features_wider_than_the_window_are_centred() {
        let g = ViewGuardConfig::default();
        let w = F * 56f64.to_radians().tan();
        let [a, b] = g.turn_rate_bounds([-w, w], image(), F);
        assert_eq!(a, b);
        assert!(a.abs() < 1e-12, "symmetric: no turn, {a}");
    }

    #[test]
    fn off_or_unmeasured_changes_nothing() {
        let law = Twist::new(1.0, -2.0);
        let edge = Some([-0.068, 0.0]);
        assert_eq!(ViewGuardConfig::OFF.apply(law, edge, Some(image()), F), law);
        let on = ViewGuardConfig::default();
        assert_eq!(on.apply(law, None, Some(image()), F), law);
        assert_eq!(on.apply(law, edge, None, F), law);
    }
}
