//! Typed controller configuration.
//!
//! Two presets: [`ControlConfig::default`], the tuned laws of [`crate::shaped_laws`]
//! (the three-step scheme's structure and outputs, with gains chosen for a base with
//! velocity and acceleration limits), and [`ControlConfig::paper_gains`], the paper's
//! values (Section 4) where the paper gives one. Every other value is justified next
//! to its field.

use serde::{Deserialize, Serialize};
use thiserror::Error;
use vs_geometry::LimitsConfig;

/// Which control scheme runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// The paper's scheme: orientation (step 1), epipole zeroing (step 2), PI
    /// approach (step 3), with the tuned laws of [`crate::shaped_laws`]
    /// ([`ControlConfig::default`]).
    ThreeStep,
    /// The same scheme with the paper's own gains ([`ControlConfig::paper_gains`]):
    /// the reproduction's reference.
    ThreeStepPaperGains,
    /// Steps 1 and 3 tuned, step 2 replaced by a turn, a straight backing to the
    /// desired optical axis and a turn back ([`crate::reverse`]). Not in the paper.
    ThreeStepReverse,
    /// Ref. [6] (Mariottini, Oriolo, Prattichizzo, IEEE T-RO 2007) as the paper
    /// describes it: no orientation step, the epipole-zeroing law from the initial
    /// configuration, then a proportional feature law (`g_i = 0`).
    Baseline,
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Strategy::ThreeStep => "three-step",
            Strategy::ThreeStepPaperGains => "three-step-paper-gains",
            Strategy::ThreeStepReverse => "three-step-reverse",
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
    /// Step 1's rotation on the braking curve ([`crate::shaped_laws::step_one_braking`])
    /// plans with this fraction of `limits.angular_accel_max_rad_s2`; 0 runs eq. (7) as
    /// printed, with `g_x`. Tuned: 0.7 (the switch to the linear layer asks for twice
    /// this for a moment, which the acceleration limit clips); paper: 0.
    pub braking_fraction: f64,
    /// Gain of the braking curve's linear layer, 1/s. Tuned: 12 (0.4 of the error per
    /// 30 Hz frame). `configs/sim.toml` uses 4: its vision gives the occasional frame
    /// with a heading 1.5 degrees off near the goal axis, and 12 made the rotation
    /// ring.
    pub braking_gain_per_s: f64,
    /// Step 1 ends on the mean of `e_du - e_au` over this window, seconds; 0 uses the
    /// low-pass of `step2.exit_filter_time_constant_s`. Tuned: 0.1 s: step 1's residual
    /// only shifts where step 2 starts, and step 2 zeroes both epipoles; paper: 0.
    pub exit_window_s: f64,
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
            braking_fraction: 0.7,
            braking_gain_per_s: 12.0,
            exit_window_s: 0.1,
        }
    }
}

/// Step 2 (eqs. 23-30), Remarks 3 and 4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step2Config {
    /// `g_1`, 1/s (eq. 26). Paper: 0.6. Tuned: 6.
    ///
    /// The tuned `g_1` and `g_2` are the paper's times ten, so their ratio, and with it
    /// the path, is the paper's: the limiter and the braking limit scale `v` and
    /// `omega` by one factor ([`crate::velocity_limiter::VelocityLimiter::apply`]), which only
    /// changes the speed along the path. With the paper's gains eq. (30) asks for
    /// less than the limits over most of step 2; ten times as much, it runs at the
    /// speed limit or on the braking curve. The SIC (Table 2) is unchanged.
    pub g_1: f64,
    /// `g_2`, m^(5/9)/s (eq. 26). Paper: 0.4. Tuned: 4 (see `g_1`).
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
    /// `limits.accel_max_m_s2` (see [`crate::laws::braking_speed_limit_m_s`]). Paper
    /// preset: 0.3: the remaining travel is computed with `d_hat`, which overestimates
    /// it by `d_hat / d` when `d_hat > d` (Remark 4(3)); 0.3 leaves room for a factor
    /// of 3. Tuned: 0.4 (0.5 lost a feature in 7 of 1000 noisy sweep runs, at the
    /// edge of the start region, where the margin is a fraction of a degree).
    /// 0 disables the limit.
    pub braking_fraction: f64,
    /// Time constant of the low-pass filters that decide the ends of step 1
    /// (`e_du - e_au`), of [`crate::Phase::ZeroEpipoles`] (`e_du`) and of step 2
    /// (`e_au`), seconds (see the controller).
    /// Default 0.5 s (15 frames).
    pub exit_filter_time_constant_s: f64,
    /// Where eq. (18)'s sign comes from. Default `cheirality`.
    pub cos_sign: CosSignSource,
    /// Remark 3(ii)'s rotation on the braking curve
    /// ([`crate::shaped_laws::align_rotation_braking`]) plans with this fraction of
    /// `limits.angular_accel_max_rad_s2`; 0 runs the paper's `de_au/dt = -g_1 e_au`.
    /// Tuned: 0.7; paper: 0.
    pub align_braking_fraction: f64,
    /// Gain of that curve's linear layer, 1/s. Tuned: 12 (`configs/sim.toml`: 4, as
    /// `step1.braking_gain_per_s`).
    pub align_braking_gain_per_s: f64,
    /// The handovers of steps 1 and 2 decide on the mean over this window, seconds
    /// ([`crate::window_mean::WindowMean`]); 0 uses the low-pass of
    /// `exit_filter_time_constant_s`. Tuned: 0.3 s (9 frames: a lag of 0.3 s where
    /// the low-pass took 3.7 s to forget a 0.035 m start); paper: 0.
    pub exit_window_s: f64,
    /// The same for the end of Remark 3(ii)'s rotation (`e_au`), seconds. Tuned: 0.1 s:
    /// what heading error the noise leaves, step 3's steering removes.
    pub align_exit_window_s: f64,
    /// [`crate::Phase::ZeroEpipoles`] also ends when the sign of `e_du` (the median of
    /// the last three frames) has turned since the phase began: the axis has been
    /// crossed. Default off (the simulator's figures are without it); on in
    /// `configs/sim.toml`, where the homography's `e_du` reads about 1.3 mm on either
    /// side of the axis.
    pub exit_on_crossing: bool,
    /// The bound on eq. (30)'s turn rate that keeps every feature in view
    /// ([`crate::view_guard`]). Tuned: an 8-degree margin; the paper's and the
    /// baseline's presets: off.
    pub view_guard: crate::view_guard::ViewGuardConfig,
}

impl Default for Step2Config {
    fn default() -> Self {
        Self {
            g_1: 6.0,
            g_2: 4.0,
            beta: 4.0,
            gamma: 9.0,
            d_hat0_m: 3.0,
            d_hat_min_m: 0.05,
            boundary_layer_m: 2e-5,
            e_du_tolerance_m: 2e-5,
            e_au_tolerance_m: 2e-5,
            singular_e_au_m: 2e-3,
            e_tilde_m: 0.04 * 5f64.to_radians().tan(),
            braking_fraction: 0.4,
            exit_filter_time_constant_s: 0.5,
            cos_sign: CosSignSource::Cheirality,
            align_braking_fraction: 0.7,
            align_braking_gain_per_s: 12.0,
            exit_window_s: 0.3,
            align_exit_window_s: 0.1,
            exit_on_crossing: false,
            view_guard: crate::view_guard::ViewGuardConfig::default(),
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
    /// The tuned step 3 also waits for `|omega|` below this, rad/s: the heading hold
    /// (gain `heading_hold_gain_per_s`) has brought the heading within about 0.3
    /// degrees. Default 0.005 rad/s. Without it the robot stopped as soon as the
    /// distance was known, and with epipoles from noisy image points it stopped
    /// 1.1 degrees off from (1, 1, 0.3 pi) (`closed_loop_vision`).
    pub settle_rate_rad_s: f64,
    /// ... held for this long, seconds. Paper preset: 1 s (30 vision frames). Tuned:
    /// 0.5 s (the distance filter's standard deviation does the averaging).
    pub settle_time_s: f64,
    /// How `D` is formed: `centred` (default) or the paper's `raw`; see
    /// [`vs_geometry::FeatureNorm`]. Read by the measurement side.
    pub feature_norm: vs_geometry::FeatureNorm,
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
    /// step 3 only translates. Tuned: on (without it, 5 of 300 noisy sweep runs ended
    /// 2.1-2.8 cm off sideways); paper: off.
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
    /// Run the tuned step 3 ([`crate::shaped_laws::approach_braking`]): the braking
    /// curve on the distance that `D` gives once made linear and scaled by step 2's
    /// `d_hat`. Off: eq. (32) with `g_t`, `g_i`. Tuned: on; paper: off.
    pub depth_normalised: bool,
    /// The tuned step 3 plans with this fraction of `limits.accel_max_m_s2`. Tuned:
    /// 0.8: the distance filter has learnt the depth scale within the first metre, so
    /// the planned deceleration is the one the robot sees (with 0.45, planned for
    /// `d_hat` left 37% high from `(1, 1)`, the braking took 2.2 s).
    pub braking_fraction: f64,
    /// Gain of the tuned step 3's linear layer, 1/s. Tuned: 6 (1.5 left an
    /// exponential tail of 3 s; the filtered distance is smooth enough for 6).
    pub braking_gain_per_s: f64,
    /// Integral gain of the tuned step 3, 1/s^2 (its `g_i`, on the distance in
    /// metres); the contribution is clamped to `integral_limit_m_s`. Tuned: 0.5.
    pub integral_gain_per_s2: f64,
    /// The tuned step 3 converges when the filtered distance and its standard
    /// deviation are both below this, metres, and every command for `settle_time_s`
    /// has been slower than `settle_speed_m_s`. Tuned: 0.0065 m: the robot holds the
    /// estimate at zero, so the error is the estimate's, below 2 cm with 99.8%
    /// confidence (3.1 standard deviations).
    pub position_tolerance_m: f64,
    /// Steer (and hold the heading) on the median of the last three measurements
    /// rather than on the newest. Tuned: on: in the pipeline, single frames with the
    /// epipoles or the heading 1.5 degrees off turned the robot by 0.7 degrees at
    /// 1 m/s, which the rest of the approach carried 2.9 cm sideways. Paper: off.
    pub median_of_three: bool,
    /// The noise model of the tuned step 3's distance filter
    /// ([`crate::approach_filter::ApproachFilter`]).
    pub distance_filter: crate::approach_filter::ApproachNoise,
}

impl Default for Step3Config {
    fn default() -> Self {
        Self {
            g_t: 1000.0,
            g_i: 10.0,
            relative_tolerance: 5e-4,
            settle_speed_m_s: 0.01,
            settle_rate_rad_s: 0.005,
            settle_time_s: 0.3,
            law_filter_time_constant_s: 0.1,
            integral_limit_m_s: 0.03,
            feature_norm: vs_geometry::FeatureNorm::Centred,
            filter_time_constant_s: 2.0,
            lateral_correction: true,
            lateral_max_epipole_m: 0.04 * 5f64.to_radians().tan(),
            lateral_min_distance_m: 2.0,
            heading_hold_gain_per_s: 1.0,
            depth_normalised: true,
            braking_fraction: 0.8,
            braking_gain_per_s: 6.0,
            integral_gain_per_s2: 0.5,
            position_tolerance_m: 0.005,
            median_of_three: true,
            distance_filter: crate::approach_filter::ApproachNoise::default(),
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
    /// The reversing step 2 of `three-step-reverse`.
    pub reverse: crate::reverse::ReverseConfig,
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
            reverse: crate::reverse::ReverseConfig::default(),
            measurement_timeout_s: 0.2,
            predict_epipoles: true,
            measurement_gain: 1.0,
        }
    }
}

impl ControlConfig {
    /// The preset of a strategy: the tuned laws for [`Strategy::ThreeStep`], the
    /// paper's gains for the others. The baseline is ref. [6] as published: the
    /// paper's gains, and a proportional step 3 (`g_i = 0`).
    pub fn for_strategy(strategy: Strategy) -> Self {
        match strategy {
            Strategy::ThreeStep => Self::default(),
            Strategy::ThreeStepPaperGains => Self::paper_gains(),
            Strategy::ThreeStepReverse => {
                let mut c = Self {
                    strategy,
                    ..Self::default()
                };
                // Its target is 99% of the noisy sweep where the three-step's is 99.5%:
                // at 6.5 mm, 993/1000 and a median of 14.5 s; at the three-step's 5 mm,
                // 997/1000 and 18.6 s (`vservo sweep`, `tune_laws`).
                c.step3.position_tolerance_m = 0.0065;
                c
            }
            Strategy::Baseline => {
                let mut c = Self {
                    strategy,
                    ..Self::paper_gains()
                };
                c.step3.g_i = 0.0;
                c
            }
        }
    }

    /// The three-step scheme with the paper's gains (Section 4: `g_x = 30`,
    /// `g_1 = 0.6`, `g_2 = 0.4`, `g_t = 1000`, `g_i = 10`) and the exponential laws
    /// as printed, with the corrections that are not a matter of gain (eq. 30's
    /// denominator, the cheirality sign, the anti-windup) kept.
    pub fn paper_gains() -> Self {
        let mut c = Self {
            strategy: Strategy::ThreeStepPaperGains,
            ..Self::default()
        };
        c.step1.braking_fraction = 0.0;
        c.step1.exit_window_s = 0.0;
        c.step2.g_1 = 0.6;
        c.step2.g_2 = 0.4;
        c.step2.braking_fraction = 0.3;
        c.step2.align_braking_fraction = 0.0;
        c.step2.exit_window_s = 0.0;
        c.step2.align_exit_window_s = 0.0;
        c.step2.view_guard = crate::view_guard::ViewGuardConfig::OFF;
        c.step3.depth_normalised = false;
        c.step3.lateral_correction = false;
        c.step3.settle_time_s = 1.0;
        c.step3.median_of_three = false;
        c
    }

    /// Checks every field; the error names the first bad key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive: [(&'static str, f64); 20] = [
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
            ("step3.settle_rate_rad_s", self.step3.settle_rate_rad_s),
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
        let non_negative: [(&'static str, f64); 26] = [
            ("step1.braking_fraction", self.step1.braking_fraction),
            ("step1.braking_gain_per_s", self.step1.braking_gain_per_s),
            ("step1.exit_window_s", self.step1.exit_window_s),
            (
                "step2.align_braking_fraction",
                self.step2.align_braking_fraction,
            ),
            (
                "step2.align_braking_gain_per_s",
                self.step2.align_braking_gain_per_s,
            ),
            ("step2.exit_window_s", self.step2.exit_window_s),
            ("step2.align_exit_window_s", self.step2.align_exit_window_s),
            ("step3.braking_fraction", self.step3.braking_fraction),
            ("step3.braking_gain_per_s", self.step3.braking_gain_per_s),
            (
                "step3.integral_gain_per_s2",
                self.step3.integral_gain_per_s2,
            ),
            (
                "step3.position_tolerance_m",
                self.step3.position_tolerance_m,
            ),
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
        let guard = self.step2.view_guard;
        if !(guard.margin_deg.is_finite() && (0.0..45.0).contains(&guard.margin_deg)) {
            return Err(ConfigError {
                key: "step2.view_guard.margin_deg",
                reason: format!("must be in [0, 45) degrees, got {}", guard.margin_deg),
            });
        }
        if !(guard.gain_per_s.is_finite() && guard.gain_per_s > 0.0) {
            return Err(ConfigError {
                key: "step2.view_guard.gain_per_s",
                reason: format!("must be finite and positive, got {}", guard.gain_per_s),
            });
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
    fn the_paper_preset_has_the_papers_values_and_both_are_valid() {
        ControlConfig::default().validate().unwrap();
        let c = ControlConfig::paper_gains();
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
