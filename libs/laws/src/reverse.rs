//! Step 2 of the `three-step-reverse` strategy: turn, back straight to the desired
//! optical axis, turn back. Image-based: the plan uses `e_du`, the features' extent in
//! the image and the heading (homography or epipoles); the travel is measured by
//! fitting `e_du` along the commanded motion. Not in the paper.
//!
//! Why backing: the paper's step 2 drives forward, away from the goal, to the second
//! intermediate configuration (about twice the initial distance), and step 3 then
//! drives all of it back. Backing towards the axis shortens the path.
//!
//! The line: backing at the world heading `psi` from `(x_0, y_0)`, the path to the goal
//! is `x_0 / cos psi` to the axis plus `|y_0 - x_0 tan psi|` along it, shortest at
//! `psi = phi`, the robot's bearing from the goal (straight at the goal). Two things
//! move it:
//! - aiming exactly at the goal ends where both epipoles are singular (no baseline), and
//!   leaves step 3 no travel to learn the scene's depth from, so the line meets the
//!   axis ahead of the goal by a fraction of the start's distance; step 3 backs the
//!   rest;
//! - with the scene ahead of the goal, a backing robot must face the scene, so `psi` is
//!   bounded below by the field of view. From `(2, 1)` with a 120-degree camera
//!   `psi >= 49` degrees while `phi = 26.6`: the line reaches the axis behind the goal,
//!   and step 3 drives forward the rest. It passes `y = 0` beside the goal, where
//!   `e_du = f x / y` is infinite (Remark 1's singular case): the heading is held on
//!   the homography there, and the fit uses only the frames with a finite `e_du`.

use serde::{Deserialize, Serialize};
use vs_geometry::Twist;

/// The reversing step's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReverseConfig {
    /// Half the camera's horizontal field of view, degrees. Default 60 (the 120-degree
    /// camera of the reproduction).
    pub view_half_angle_deg: f64,
    /// Every feature must stay this far inside the view at the turned heading,
    /// degrees. Default 6.
    pub view_margin_deg: f64,
    /// The line meets the axis at least this fraction of the start's distance `y_0`
    /// from the goal, ahead of it where the view allows, else behind: step 3 then has
    /// enough travel for its filter to learn the scene's depth (with 3 degrees short of
    /// the goal, step 3 started 2 cm from it, and 2.9% of the noisy sweep runs ended
    /// 3-8 cm off). Default 0.3.
    pub min_approach_fraction: f64,
    /// Below this turn, degrees, the plan is refused and step 2 is the paper's (eq. 30)
    /// instead. Default 1.
    pub min_turn_deg: f64,
    /// Gain holding the heading while backing, 1/s. Default 4.
    pub heading_gain_per_s: f64,
    /// The backing speed's braking curve plans with this fraction of
    /// `limits.accel_max_m_s2`. Default 0.8.
    pub braking_fraction: f64,
    /// Gain of that curve's linear layer, 1/s. Default 6.
    pub braking_gain_per_s: f64,
    /// Backing ends with this much travel left, metres (the braking curve brings the
    /// robot to rest there). Default 0.005.
    pub travel_tolerance_m: f64,
    /// The final turn ends when the heading, averaged over
    /// `step2.align_exit_window_s`, is within this, radians. Default 0.001.
    pub heading_tolerance_rad: f64,
    /// Noise of one frame's `e_du`, metres, for the fit's prior weight. Default 1e-4
    /// (0.5 px with `f = 0.04 m`, 184.75 px).
    pub e_du_noise_m: f64,
}

impl Default for ReverseConfig {
    fn default() -> Self {
        Self {
            view_half_angle_deg: 60.0,
            view_margin_deg: 6.0,
            min_approach_fraction: 0.3,
            min_turn_deg: 1.0,
            heading_gain_per_s: 4.0,
            braking_fraction: 0.8,
            braking_gain_per_s: 6.0,
            travel_tolerance_m: 0.005,
            heading_tolerance_rad: 0.001,
            e_du_noise_m: 1e-4,
        }
    }
}

/// Where the robot backs to, decided at the end of step 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReversePlan {
    /// The heading error `theta - pi/2` to back at, radians.
    pub heading_error_rad: f64,
}

impl ReversePlan {
    /// The plan from the end of step 1 (heading `pi/2`): `e_du_m` gives the robot's
    /// bearing from the goal (`e_du = f cot phi`), and `feature_u_range_m` the
    /// features' extent on the metric image plane (`None`: not measured, the view
    /// bounds the turn alone). `None` when the turn would be smaller than
    /// `min_turn_deg` or not finite.
    pub fn new(
        e_du_m: f64,
        feature_u_range_m: Option<[f64; 2]>,
        f_m: f64,
        cfg: &ReverseConfig,
    ) -> Option<Self> {
        if !e_du_m.is_finite() {
            return None;
        }
        // phi in (0, pi/2] measured from the side the robot is on.
        let phi = (f_m / e_du_m.abs()).atan();
        let side = e_du_m.signum();
        let room = (cfg.view_half_angle_deg - cfg.view_margin_deg).to_radians();
        // Turning towards the robot's side (clockwise for x > 0) moves the features
        // towards -u by the turn; the feature nearest that edge bounds it.
        let view = match feature_u_range_m {
            Some([lo, _]) if side > 0.0 => room + (lo / f_m).atan(),
            Some([_, hi]) => room - (hi / f_m).atan(),
            None => room,
        };
        // The axis is met at y = y_0 - x_0 tan psi: ahead of the goal by the fraction k
        // of y_0 at tan psi = (1 - k) tan phi, behind it at (1 + k) tan phi.
        let k = cfg.min_approach_fraction;
        let half_pi = std::f64::consts::FRAC_PI_2;
        let ahead = half_pi - ((1.0 - k) * phi.tan()).atan();
        let behind = half_pi - ((1.0 + k) * phi.tan()).atan();
        let turn = if ahead <= view {
            ahead
        } else {
            behind.min(view)
        };
        (turn.is_finite() && turn >= cfg.min_turn_deg.to_radians()).then_some(Self {
            heading_error_rad: -side * turn,
        })
    }
}

/// Fit of where the backing line meets the desired optical axis, from `e_du` along the
/// commanded travel.
///
/// Backing a distance `s` at the world heading `psi` from `(x_0, y_0)` reaches
/// `x = x_0 - s cos psi`, `y = y_0 - s sin psi`, and `e_du = f x / y` (eq. 4). With
/// `rho = x_0 / y_0` and `kappa = 1 / y_0`:
/// `e_du / f = (rho - s cos(psi) kappa) / (1 - s sin(psi) kappa)`. Frames taken before
/// the motion (`s = 0`) give `rho`, moving ones the scale `kappa`. The noise is on
/// `e_du`, so the fit minimises the residuals of that equation (Gauss-Newton over the
/// frames kept), with a prior on `kappa` from `d_hat`. The linear form
/// `e y_0 - f x_0 = s (...)` has the noise in its regressor, and shrank the estimate
/// towards zero: in the noisy sweep it stopped the robot after 0.15 m of a 2.2 m line.
/// The axis is reached after `s* = x_0 / cos psi`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossingFit {
    /// `(travel m, e_du / f)` of the frames so far.
    frames: Vec<(f64, f64)>,
    rho: f64,
    kappa_per_m: f64,
    prior_kappa_per_m: f64,
    /// Weight of the prior against one frame.
    prior_weight: f64,
    /// The world heading of the line, radians.
    psi_rad: f64,
}

/// At most this many frames are kept (the oldest are dropped): 20 s at 30 Hz.
const MAX_FRAMES: usize = 600;

impl CrossingFit {
    /// An empty fit for the line at the world heading `psi_rad`, with the prior
    /// `y_0 = prior_y_m` (for example `d_hat sin phi`) of relative standard deviation
    /// `prior_rel_std`, and `ratio_std` the noise of one frame's `e_du / f`.
    pub fn new(psi_rad: f64, prior_y_m: f64, prior_rel_std: f64, ratio_std: f64) -> Self {
        let kappa = 1.0 / prior_y_m.max(1e-3);
        Self {
            frames: Vec::new(),
            rho: 0.0,
            kappa_per_m: kappa,
            prior_kappa_per_m: kappa,
            prior_weight: (ratio_std / (prior_rel_std * kappa)).powi(2),
            psi_rad,
        }
    }

    /// Adds a frame: `e_du` measured after `travel_m` of backing, and refits.
    pub fn add(&mut self, e_du_m: f64, travel_m: f64, f_m: f64) {
        if !e_du_m.is_finite() {
            return;
        }
        if self.frames.len() == MAX_FRAMES {
            self.frames.remove(0);
        }
        self.frames.push((travel_m, e_du_m / f_m));
        if self.frames.len() == 1 {
            self.rho = e_du_m / f_m;
        }
        for _ in 0..3 {
            self.gauss_newton_step();
        }
    }

    fn gauss_newton_step(&mut self) {
        let (sin, cos) = self.psi_rad.sin_cos();
        let (rho, kappa) = (self.rho, self.kappa_per_m);
        // J^T J and J^T r over (rho, kappa), plus the prior on kappa.
        let mut jtj = [[0.0, 0.0], [0.0, self.prior_weight]];
        let mut jtr = [0.0, self.prior_weight * (self.prior_kappa_per_m - kappa)];
        for &(s, u) in &self.frames {
            let den = 1.0 - s * sin * kappa;
            if den.abs() < 1e-3 {
                continue;
            }
            let model = (rho - s * cos * kappa) / den;
            let d_rho = 1.0 / den;
            let d_kappa = (-s * cos * den + (rho - s * cos * kappa) * s * sin) / (den * den);
            let r = u - model;
            let j = [d_rho, d_kappa];
            for a in 0..2 {
                for b in 0..2 {
                    jtj[a][b] += j[a] * j[b];
                }
                jtr[a] += j[a] * r;
            }
        }
        let det = jtj[0][0] * jtj[1][1] - jtj[0][1] * jtj[1][0];
        if !(det.abs() > 1e-30) {
            return;
        }
        let d_rho = (jtj[1][1] * jtr[0] - jtj[0][1] * jtr[1]) / det;
        let d_kappa = (jtj[0][0] * jtr[1] - jtj[1][0] * jtr[0]) / det;
        if d_rho.is_finite() && d_kappa.is_finite() {
            self.rho += d_rho;
            // y_0 stays positive and finite.
            self.kappa_per_m = (self.kappa_per_m + d_kappa).clamp(1e-3, 1e3);
        }
    }

    /// The fitted start `(x_0, y_0)`, metres.
    pub fn start_m(&self) -> (f64, f64) {
        let y0 = 1.0 / self.kappa_per_m;
        (self.rho * y0, y0)
    }

    /// The travel, metres, at which the line meets the axis, and the `y` there.
    pub fn crossing(&self) -> (f64, f64) {
        let (x0, y0) = self.start_m();
        let (sin, cos) = self.psi_rad.sin_cos();
        if cos.abs() < 1e-9 {
            return (0.0, y0);
        }
        let s = x0 / cos;
        (s, y0 - s * sin)
    }
}

/// The backing command: `v = -curve(travel left)`, `omega` holding the heading.
pub fn backing(
    travel_left_m: f64,
    heading_error_rad: f64,
    plan: &ReversePlan,
    curve: &crate::shaped_laws::BrakingCurve,
    cfg: &ReverseConfig,
) -> Twist {
    Twist::new(
        -curve.rate(travel_left_m.max(0.0)),
        -cfg.heading_gain_per_s * (heading_error_rad - plan.heading_error_rad),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use vs_geometry::{epipoles, Pose2};

    const F: f64 = 0.04;

    #[test]
    fn the_plan_aims_near_the_goal_within_the_view() {
        let cfg = ReverseConfig::default();
        // (2, 1): the goal at 26.6 degrees; features within 14 degrees to the left: the
        // view bounds the turn, and the line meets the axis behind the goal.
        let e =
            epipoles::closed_form(&Pose2::new(2.0, 1.0, std::f64::consts::FRAC_PI_2), F).unwrap();
        let lo = -F * 14f64.to_radians().tan();
        let p = ReversePlan::new(e.e_du_m, Some([lo, 0.01]), F, &cfg).unwrap();
        assert_relative_eq!(
            p.heading_error_rad,
            -(54f64 - 14.0).to_radians(),
            epsilon = 1e-9
        );
        // (1, 4): the goal at 76 degrees: the line meets the axis 1.2 m ahead of it.
        let e =
            epipoles::closed_form(&Pose2::new(1.0, 4.0, std::f64::consts::FRAC_PI_2), F).unwrap();
        let p = ReversePlan::new(e.e_du_m, None, F, &cfg).unwrap();
        let psi = std::f64::consts::FRAC_PI_2 + p.heading_error_rad;
        assert_relative_eq!(4.0 - psi.tan(), 0.3 * 4.0, epsilon = 1e-9);
        // Mirrored: turns the other way.
        let e =
            epipoles::closed_form(&Pose2::new(-1.0, 4.0, std::f64::consts::FRAC_PI_2), F).unwrap();
        assert!(
            ReversePlan::new(e.e_du_m, None, F, &cfg)
                .unwrap()
                .heading_error_rad
                > 0.0
        );
        // Not finite: no plan.
        assert!(ReversePlan::new(f64::NAN, None, F, &cfg).is_none());
    }

    #[test]
    fn the_fit_finds_where_the_line_meets_the_axis() {
        let (x0, y0, psi) = (2.0, 1.0, 49f64.to_radians());
        let mut fit = CrossingFit::new(psi, 3.0, 0.5, 2.7e-3);
        for i in 0..200 {
            let s = 0.02 * f64::from(i);
            let (x, y) = (x0 - s * psi.cos(), y0 - s * psi.sin());
            if y.abs() > 0.05 {
                fit.add(F * x / y, s, F);
            }
        }
        let (s_star, y_star) = fit.crossing();
        assert_relative_eq!(s_star, x0 / psi.cos(), epsilon = 1e-6);
        assert_relative_eq!(y_star, y0 - x0 * psi.tan(), epsilon = 1e-6);
    }
}
