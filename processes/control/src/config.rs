//! Typed controller configuration. Defaults are the paper's values (Section 4) where
//! the paper gives one; every other default is justified next to its field.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which control scheme runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// The paper's scheme: orientation (step 1), epipole zeroing (step 2), PI
    /// approach (step 3).
    ThreeStep,
    /// Ref. [6] (Mariottini, Oriolo, Prattichizzo, IEEE T-RO 2007) as the paper
    /// describes it: no orientation step, the epipole-zeroing law from the initial
    /// configuration, then a proportional feature law (`g_i = 0`).
    Baseline,
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Strategy::ThreeStep => "three-step",
            Strategy::Baseline => "baseline",
        })
    }
}

/// Why a configuration was rejected: the key and the reason.
#[derive(Debug, Error, PartialEq)]
#[error("invalid control config `{key}`: {reason}")]
pub struct ConfigError {
    /// The offending key, dotted (`step2.g_2`).
    pub key: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

/// Where step 2 takes `sign(cos(theta - phi))` from (eq. 18).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CosSignSource {
    /// From cheirality: the measurement's `desired_centre_behind` (correct).
    #[default]
    Cheirality,
    /// Eq. (18) as printed, `sign(e_au e_du)`: wrong as soon as the epipoles have
    /// opposite signs. Kept to reproduce the paper's baseline figures.
    EpipoleProduct,
}

/// Step 1 (eq. 7) and its Remark 1 fallback.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step1Config {
    /// `g_x`, rad/s per metre of epipole difference (eq. 7). Paper: 30.
    pub g_x: f64,
    /// Step 1 ends when `|e_du - e_au|` is below this, metres. Default `2e-5 m`:
    /// since `|e_du - e_au| >= f |theta - pi/2|`, a heading within 0.03 degrees
    /// (`f = 0.04 m`). Step 2's path depends on where it starts: `2e-4 m` (0.3
    /// degrees, from either side) moved the SIC by 3% between starts that differ
    /// only in heading (Table 2).
    pub tolerance_m: f64,
    /// Epipoles larger than this, metres, count as ill-conditioned (near infinity) and
    /// hand over to the homography rotation of Remark 1. Default `f tan(85 deg)`
    /// ~ `0.457 m`.
    pub max_epipole_m: f64,
    /// `g_r`, 1/s: gain of Remark 1's proportional rotation on the homography heading
    /// error. The paper gives no value; 1.0 turns 90 degrees in about 3 s.
    pub g_r: f64,
    /// The Remark 1 rotation ends when the heading error is below this, radians.
    /// Default 0.005 rad (0.3 degrees).
    pub homography_tolerance_rad: f64,
    /// Forward speed, m/s, used to leave `y = 0` (where `e_du` is at infinity) after
    /// the Remark 1 rotation. Default 0.1 m/s.
    pub advance_speed_m_s: f64,
}

impl Default for Step1Config {
    fn default() -> Self {
        Self {
            g_x: 30.0,
            tolerance_m: 2e-5,
            max_epipole_m: 0.04 * 85f64.to_radians().tan(),
            g_r: 1.0,
            homography_tolerance_rad: 0.005,
            advance_speed_m_s: 0.1,
        }
    }
}

/// Step 2 (eqs. 23-30), Remarks 3 and 4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step2Config {
    /// `g_1`, 1/s (eq. 26). Paper: 0.6.
    pub g_1: f64,
    /// `g_2`, m^(5/9)/s (eq. 26). Paper: 0.4.
    pub g_2: f64,
    /// `beta`, numerator of the finite-time exponent. Paper: 4.
    pub beta: f64,
    /// `gamma`, denominator of the finite-time exponent. Paper: 9.
    pub gamma: f64,
    /// `d_hat0`, metres: initial distance estimate. Paper: 3 m (Remark 4(3) asks for
    /// an upper bound of the true distance; see [`crate::laws::distance_estimate_rate_m_s`]).
    pub d_hat0_m: f64,
    /// Lower bound of the distance estimate, metres: keeps the law defined if
    /// `d_hat0 < d0` drives the estimate towards zero. Default 0.05 m.
    pub d_hat_min_m: f64,
    /// Boundary layer of the finite-time law, metres (see
    /// [`crate::laws::signed_power`]). Default `2e-5 m`: at a 200 Hz control rate the
    /// linear gain `g_2 e_lin^(-5/9)` stays below 0.2/period.
    pub boundary_layer_m: f64,
    /// `e_du` counts as zeroed below this, metres; from then on `v = 0` (Remark 3(ii)).
    /// Default `2e-5 m`: 2.5 mm of lateral offset at 5 m.
    pub e_du_tolerance_m: f64,
    /// Step 2 ends when `|e_au|` is below this, metres. Default `1e-4 m`: 0.14 degrees
    /// of heading.
    pub e_au_tolerance_m: f64,
    /// At the start of step 2, `|e_au|` below this (with `e_du` not yet zero) is the
    /// singular case of Remark 3(i). Default `2e-3 m` (about 3 degrees).
    pub singular_e_au_m: f64,
    /// `|e_au_tilde|`, metres: where the preliminary manoeuvre (eq. 31) moves `e_au`,
    /// with the sign of `e_du` (Remark 4(2)(ii): same signs keep `e_au` away from
    /// zero). Default `f tan(5 deg)` ~ `3.5e-3 m`.
    pub e_tilde_m: f64,
    /// Deceleration budget of the braking limit on `v`, as a fraction of
    /// `limits.accel_max_m_s2` (see [`crate::laws::braking_speed_limit_m_s`]). Default
    /// 0.3: the remaining travel is computed with `d_hat`, which overestimates it by
    /// `d_hat / d` when `d_hat > d` (Remark 4(3)); 0.3 leaves room for a factor of 3.
    /// 0 disables the limit.
    pub braking_fraction: f64,
    /// Time constant of the low-pass filters that decide the ends of step 1
    /// (`e_du - e_au`), of [`crate::Phase::ZeroEpipoles`] (`e_du`) and of step 2
    /// (`e_au`), seconds (see the controller).
    /// Default 0.5 s (15 frames).
    pub exit_filter_time_constant_s: f64,
    /// Where eq. (18)'s sign comes from. Default `cheirality`.
    pub cos_sign: CosSignSource,
}

impl Default for Step2Config {
    fn default() -> Self {
        Self {
            g_1: 0.6,
            g_2: 0.4,
            beta: 4.0,
            gamma: 9.0,
            d_hat0_m: 3.0,
            d_hat_min_m: 0.05,
            boundary_layer_m: 2e-5,
            e_du_tolerance_m: 2e-5,
            e_au_tolerance_m: 2e-5,
            singular_e_au_m: 2e-3,
            e_tilde_m: 0.04 * 5f64.to_radians().tan(),
            braking_fraction: 0.3,
            exit_filter_time_constant_s: 0.5,
            cos_sign: CosSignSource::Cheirality,
        }
    }
}

/// Step 3 (eq. 32).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step3Config {
    /// `g_t`, (m/s)/m^2 (eq. 32). Paper: 1000.
    pub g_t: f64,
    /// `g_i`, (m/s)/(m^2 s) (eq. 32). Paper: 10. The baseline uses 0.
    pub g_i: f64,
    /// Convergence: `|D| / sum ||p_d||^2` below this. Default `5e-4`: for features at
    /// depth `Z`, `D / sum ||p_d||^2 ~ 2 dy / Z`, about 4 mm at 17 m.
    pub relative_tolerance: f64,
    /// ... with the robot at rest, `|v|` below this, m/s. Default 0.01 m/s.
    pub settle_speed_m_s: f64,
    /// ... held for this long, seconds. Default 1 s (30 vision frames).
    pub settle_time_s: f64,
    /// How `D` is formed: `centred` (default) or the paper's `raw`; see
    /// [`crate::measurement::FeatureNorm`]. Read by the measurement side.
    pub feature_norm: crate::measurement::FeatureNorm,
    /// Time constant of the low-pass filter on `D` that the law acts on, seconds.
    /// Default 0.1 s (3 frames): the sign of the filtered `D` also decides when the
    /// goal was crossed, so its lag becomes overshoot (1.5 cm at 5 cm/s with 0.3 s).
    /// 0 gives the law as printed.
    pub law_filter_time_constant_s: f64,
    /// Anti-windup: `|g_i integral(D)|` is clamped to this, m/s. Default 0.03 m/s:
    /// enough to carry the robot through the actuator dead zone (0.005 m/s) and to
    /// speed up the slow tail of the approach, small enough that crossing the goal at
    /// that speed overshoots by millimetres.
    pub integral_limit_m_s: f64,
    /// Time constant of the low-pass filter on `D` used for the convergence test only
    /// (the law has its own, shorter filter), seconds. Default 2 s: with 0.5 px of
    /// pixel noise a single frame's `D` scatters by about 1% of `sum ||p_d||^2`, twenty
    /// times the tolerance; with 1 s, noise dips ended 0.7% of the noisy sweep runs
    /// 2 cm short of the goal (`cargo run --release -p vs-sim --example sweep_variants`).
    pub filter_time_constant_s: f64,
    /// Steer during the approach to remove the lateral offset and heading error left
    /// by step 2 ([`crate::laws::approach_steering`]). Departure from the paper, whose
    /// step 3 only translates. Default off: the paper's law, and the reproduction's.
    /// The pipeline's deployment (`configs/sim.toml`) turns it on.
    pub lateral_correction: bool,
    /// Steering stops when either epipole exceeds this, metres: near the goal the
    /// epipoles are singular. Default `f tan 5 deg`.
    pub lateral_max_epipole_m: f64,
    /// Steering stops when `d_hat` falls below this, metres: closer in, the measured
    /// epipoles scatter more than the heading left to correct (in the pipeline, from
    /// 1.2 m on they swung the heading by 2 degrees). Default 2 m.
    pub lateral_min_distance_m: f64,
    /// Closer than `lateral_min_distance_m`, the heading is held on the homography's
    /// heading error (Remark 1's measurement, accurate near the goal where the two
    /// views almost coincide) with this gain, 1/s; 0 drives straight. Default 1.
    pub heading_hold_gain_per_s: f64,
}

impl Default for Step3Config {
    fn default() -> Self {
        Self {
            g_t: 1000.0,
            g_i: 10.0,
            relative_tolerance: 5e-4,
            settle_speed_m_s: 0.01,
            settle_time_s: 1.0,
            law_filter_time_constant_s: 0.1,
            integral_limit_m_s: 0.03,
            feature_norm: crate::measurement::FeatureNorm::Centred,
            filter_time_constant_s: 2.0,
            lateral_correction: false,
            lateral_max_epipole_m: 0.04 * 5f64.to_radians().tan(),
            lateral_min_distance_m: 2.0,
            heading_hold_gain_per_s: 1.0,
        }
    }
}

/// Velocity and acceleration limits of the robot, and its actuator dead zone. The
/// controller shapes its commands with these; the simulator's actuator
/// (`vs_sim::ActuatorConfig`) is the same type, so by default plant and controller agree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// `|v|` limit, m/s. Default 0.5 m/s: an indoor differential-drive base.
    pub v_max_m_s: f64,
    /// `|omega|` limit, rad/s. Default 1.5 rad/s.
    pub omega_max_rad_s: f64,
    /// `|dv/dt|` limit, m/s^2. Default 1.0 m/s^2.
    pub accel_max_m_s2: f64,
    /// `|domega/dt|` limit, rad/s^2. Default 3.0 rad/s^2.
    pub angular_accel_max_rad_s2: f64,
    /// Linear dead zone of the actuators to pre-compensate, m/s: a non-zero command
    /// is raised by this much. Default 0.005 m/s.
    pub dead_zone_v_m_s: f64,
    /// Angular dead zone to pre-compensate, rad/s. Default 0.01 rad/s.
    pub dead_zone_omega_rad_s: f64,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        Self {
            v_max_m_s: 1.0,
            omega_max_rad_s: 2.0,
            accel_max_m_s2: 1.0,
            angular_accel_max_rad_s2: 3.0,
            dead_zone_v_m_s: 0.005,
            dead_zone_omega_rad_s: 0.01,
        }
    }
}

/// Everything the controller needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Which scheme runs.
    pub strategy: Strategy,
    /// `f`, metres: focal distance of the metric image plane in which epipoles and
    /// features are measured. Paper: 0.04 m.
    pub focal_length_m: f64,
    /// Step 1 and Remark 1.
    pub step1: Step1Config,
    /// Step 2 and Remarks 3-4.
    pub step2: Step2Config,
    /// Step 3.
    pub step3: Step3Config,
    /// Robot limits.
    pub limits: LimitsConfig,
    /// A measurement older than this stops the robot, seconds. Default 0.2 s (six
    /// vision frames).
    pub measurement_timeout_s: f64,
    /// Predict the epipoles between vision frames with eqs. (19)-(20). Default on:
    /// see [`crate::epipole_kinematics::predict`].
    pub predict_epipoles: bool,
    /// Weight of a new epipole measurement against the prediction, in `(0, 1]`:
    /// `e <- e_pred + k (e_meas - e_pred)` (a fixed-gain filter on the eq. 19-20 model).
    /// 1 takes each measurement as it is. Default 1: the phase exits have their own
    /// filters, and in the noisy sweep 0.3 (noise `sqrt(k / (2 - k))` ~ 0.4 of the raw,
    /// lag about three frames) did no better: 99.3% against 99.6% without it
    /// (`cargo run --release -p vs-sim --example sweep_variants`).
    pub measurement_gain: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            strategy: Strategy::ThreeStep,
            focal_length_m: 0.04,
            step1: Step1Config::default(),
            step2: Step2Config::default(),
            step3: Step3Config::default(),
            limits: LimitsConfig::default(),
            measurement_timeout_s: 0.2,
            predict_epipoles: true,
            measurement_gain: 1.0,
        }
    }
}

impl ControlConfig {
    /// The defaults with another strategy. The baseline's step 3 is proportional only.
    pub fn for_strategy(strategy: Strategy) -> Self {
        let mut c = Self {
            strategy,
            ..Self::default()
        };
        if strategy == Strategy::Baseline {
            c.step3.g_i = 0.0;
        }
        c
    }

    /// Checks every field; the error names the first bad key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive: [(&'static str, f64); 19] = [
            ("focal_length_m", self.focal_length_m),
            ("step1.g_x", self.step1.g_x),
            ("step1.tolerance_m", self.step1.tolerance_m),
            ("step1.max_epipole_m", self.step1.max_epipole_m),
            ("step1.g_r", self.step1.g_r),
            (
                "step1.homography_tolerance_rad",
                self.step1.homography_tolerance_rad,
            ),
            ("step2.g_1", self.step2.g_1),
            ("step2.g_2", self.step2.g_2),
            ("step2.d_hat0_m", self.step2.d_hat0_m),
            ("step2.d_hat_min_m", self.step2.d_hat_min_m),
            ("step2.e_du_tolerance_m", self.step2.e_du_tolerance_m),
            ("step2.e_au_tolerance_m", self.step2.e_au_tolerance_m),
            ("step3.g_t", self.step3.g_t),
            ("step3.relative_tolerance", self.step3.relative_tolerance),
            ("step3.settle_speed_m_s", self.step3.settle_speed_m_s),
            (
                "step3.lateral_max_epipole_m",
                self.step3.lateral_max_epipole_m,
            ),
            ("limits.v_max_m_s", self.limits.v_max_m_s),
            ("limits.omega_max_rad_s", self.limits.omega_max_rad_s),
            ("measurement_timeout_s", self.measurement_timeout_s),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError {
                    key,
                    reason: format!("must be finite and positive, got {v}"),
                });
            }
        }
        let non_negative: [(&'static str, f64); 15] = [
            (
                "step3.lateral_min_distance_m",
                self.step3.lateral_min_distance_m,
            ),
            (
                "step3.heading_hold_gain_per_s",
                self.step3.heading_hold_gain_per_s,
            ),
            ("step3.integral_limit_m_s", self.step3.integral_limit_m_s),
            (
                "step3.law_filter_time_constant_s",
                self.step3.law_filter_time_constant_s,
            ),
            (
                "step2.exit_filter_time_constant_s",
                self.step2.exit_filter_time_constant_s,
            ),
            ("step2.braking_fraction", self.step2.braking_fraction),
            ("step1.advance_speed_m_s", self.step1.advance_speed_m_s),
            ("step2.boundary_layer_m", self.step2.boundary_layer_m),
            ("step2.singular_e_au_m", self.step2.singular_e_au_m),
            ("step2.e_tilde_m", self.step2.e_tilde_m),
            ("step3.g_i", self.step3.g_i),
            ("step3.settle_time_s", self.step3.settle_time_s),
            (
                "step3.filter_time_constant_s",
                self.step3.filter_time_constant_s,
            ),
            ("limits.dead_zone_v_m_s", self.limits.dead_zone_v_m_s),
            (
                "limits.dead_zone_omega_rad_s",
                self.limits.dead_zone_omega_rad_s,
            ),
        ];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError {
                    key,
                    reason: format!("must be finite and non-negative, got {v}"),
                });
            }
        }
        for (key, v) in [
            ("limits.accel_max_m_s2", self.limits.accel_max_m_s2),
            (
                "limits.angular_accel_max_rad_s2",
                self.limits.angular_accel_max_rad_s2,
            ),
        ] {
            if !(v > 0.0) {
                return Err(ConfigError {
                    key,
                    reason: format!("must be positive (use a large value for no limit), got {v}"),
                });
            }
        }
        if !(self.measurement_gain > 0.0 && self.measurement_gain <= 1.0) {
            return Err(ConfigError {
                key: "measurement_gain",
                reason: format!("must lie in (0, 1], got {}", self.measurement_gain),
            });
        }
        let exponent = self.step2.beta / self.step2.gamma;
        if !(exponent.is_finite() && exponent > 0.0 && exponent < 1.0) {
            return Err(ConfigError {
                key: "step2.beta",
                reason: format!(
                    "beta/gamma must lie in (0, 1) for finite-time convergence, got {exponent}"
                ),
            });
        }
        if self.step2.e_tilde_m <= self.step2.singular_e_au_m {
            return Err(ConfigError { key: "step2.e_tilde_m", reason: "must exceed step2.singular_e_au_m, or the preliminary manoeuvre ends inside the singular band".into() });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_values_and_valid() {
        let c = ControlConfig::default();
        assert_eq!((c.step1.g_x, c.step2.g_1, c.step2.g_2), (30.0, 0.6, 0.4));
        assert_eq!(
            (c.step2.beta, c.step2.gamma, c.step2.d_hat0_m),
            (4.0, 9.0, 3.0)
        );
        assert_eq!(
            (c.step3.g_t, c.step3.g_i, c.focal_length_m),
            (1000.0, 10.0, 0.04)
        );
        c.validate().unwrap();
        assert_eq!(
            ControlConfig::for_strategy(Strategy::Baseline).step3.g_i,
            0.0
        );
    }

    #[test]
    fn a_bad_value_is_rejected_with_its_key() {
        let mut c = ControlConfig::default();
        c.step2.g_2 = -1.0;
        assert_eq!(c.validate().unwrap_err().key, "step2.g_2");
        let mut c = ControlConfig::default();
        c.step2.beta = 9.0;
        c.step2.gamma = 4.0;
        assert_eq!(c.validate().unwrap_err().key, "step2.beta");
    }
}
