//! The step state machine: which law runs, when it hands over, and how every unsafe
//! situation ends in a zero command.
//!
//! ```text
//! three-step:  OrientEpipolar <-> OrientHomography -> Advance
//!                    |                  |               |
//!                    +------------------+---------------+--> step-2 entry
//! baseline:    Start ----------------------------------------> step-2 entry
//! step-2 entry: Preliminary (e_au ~ 0) | ZeroEpipoles | AlignRotation (e_du ~ 0)
//!              Preliminary -> ZeroEpipoles -> AlignRotation -> Approach -> Done
//! ```

use crate::approach_filter::ApproachFilter;
use crate::config::{ConfigError, ControlConfig, CosSignSource, Strategy};
use crate::epipole_kinematics::predict;
use crate::laws::{self, ZeroEpipoleGains};
use crate::measurement::Measurement;
use crate::phase::{HoldReason, Phase};
use crate::reverse::{self, CrossingFit, ReversePlan};
use crate::shaped_laws::{self, BrakingCurve};
use crate::velocity_limiter::VelocityLimiter;
use crate::window_mean::WindowMean;
use serde::{Deserialize, Serialize};
use vs_geometry::Epipoles;
use vs_geometry::Twist;

/// What one control tick produced.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlOutput {
    /// The command to send to the drive (limited, dead zone pre-compensated).
    pub command: Twist,
    /// The command before dead-zone compensation: what the robot should do.
    pub intended: Twist,
    /// The phase after this tick.
    pub phase: Phase,
    /// Why the robot is held still, if it is (and not done).
    pub hold: Option<HoldReason>,
    /// The distance estimate `d_hat`, metres.
    pub d_hat_m: f64,
    /// The epipoles the law acted on (the newest measurement, predicted forward).
    pub epipoles: Option<Epipoles>,
}

/// The three-step controller (or the baseline of ref. [6]): pure, clock-free. Feed it
/// measurements with [`Controller::on_measurement`] and call [`Controller::tick`] at
/// the control rate with the elapsed time.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControlConfig,
    gains: ZeroEpipoleGains,
    phase: Phase,
    limiter: VelocityLimiter,
    d_hat_m: f64,
    latest: Option<Measurement>,
    estimate: Option<Epipoles>,
    age_s: f64,
    e_tilde_m: f64,
    integral_d_m2_s: f64,
    filtered_d_m2: Option<f64>,
    settled_s: f64,
    /// Low-passed `e_au` that decides the end of the pure rotation.
    align_e_au_filtered_m: Option<f64>,
    /// Low-passed `e_du` that decides the end of [`Phase::ZeroEpipoles`].
    zero_e_du_filtered_m: Option<f64>,
    /// The sign of `e_du` (median of three frames) when [`Phase::ZeroEpipoles`]
    /// began: `step2.exit_on_crossing` ends the phase when it turns.
    zero_start_sign: Option<f64>,
    /// Low-passed `D` that step 3's law acts on.
    law_d_m2: Option<f64>,
    /// Low-passed `e_du - e_au` that decides the end of step 1.
    step1_diff_filtered_m: Option<f64>,
    /// The windows that replace the three low-passes above with the tuned handovers
    /// (`step2.exit_window_s > 0`).
    step1_exit: WindowMean,
    zero_exit: WindowMean,
    align_exit: WindowMean,
    /// Tuned step 3: the distance filter, started at the handover from `d_hat`.
    approach_filter: Option<ApproachFilter>,
    /// A measurement arrived since step 3's filter last took one.
    fresh_features: bool,
    /// Tuned step 3: how long every command has been slower than `settle_speed_m_s`.
    slow_for_s: f64,
    /// `three-step-reverse`: the backing heading, the fit of where the line meets the
    /// axis, the travel so far (m), and whether a frame arrived since the fit took one.
    reverse_plan: Option<ReversePlan>,
    crossing: Option<CrossingFit>,
    reverse_travel_m: f64,
    fresh_for_fit: bool,
    reverse_exit: WindowMean,
    /// The last three measurements' epipoles and headings, newest last: step 3 steers
    /// on their median (`step3.median_of_three`).
    recent_epipoles: [Option<Epipoles>; 3],
    recent_headings: [Option<f64>; 3],
    /// The depth ratio at the start of the reversing step (heading `pi/2`, so it is
    /// `y_0 w`): with the fitted `y_0` it gives step 3's filter the scene's depth.
    reverse_start_ratio: Option<f64>,
}

/// First-order low-pass with time constant `tau_s` (0: no filtering); starts at the
/// first sample.
fn low_pass(state: &mut Option<f64>, x: f64, dt_s: f64, tau_s: f64) -> f64 {
    let alpha = if tau_s > 0.0 {
        (dt_s / tau_s).min(1.0)
    } else {
        1.0
    };
    let y = state.map_or(x, |p| p + alpha * (x - p));
    *state = Some(y);
    y
}

/// The value a handover tests: the window's mean when the tuned handovers are on
/// (`None` until the window is full), else the low-pass.
fn exit_value(
    low_passed: &mut Option<f64>,
    window: &mut WindowMean,
    x: f64,
    dt_s: f64,
    low_pass_time_constant_s: f64,
) -> Option<f64> {
    if window.window_s() > 0.0 {
        window.push(x, dt_s)
    } else {
        Some(low_pass(low_passed, x, dt_s, low_pass_time_constant_s))
    }
}

/// The median of three values; `None` unless all three are present.
fn median3(v: &[Option<f64>; 3]) -> Option<f64> {
    let [Some(a), Some(b), Some(c)] = *v else {
        return None;
    };
    Some(a.max(b).min(a.min(b).max(c)))
}

/// Each epipole's median over three measurements with the same cheirality; `None`
/// otherwise.
fn median_epipoles(v: &[Option<Epipoles>; 3]) -> Option<Epipoles> {
    let [Some(a), Some(b), Some(c)] = *v else {
        return None;
    };
    if a.desired_centre_behind != b.desired_centre_behind
        || b.desired_centre_behind != c.desired_centre_behind
    {
        return None;
    }
    Some(Epipoles {
        e_au_m: median3(&[Some(a.e_au_m), Some(b.e_au_m), Some(c.e_au_m)])?,
        e_du_m: median3(&[Some(a.e_du_m), Some(b.e_du_m), Some(c.e_du_m)])?,
        desired_centre_behind: c.desired_centre_behind,
    })
}

/// Maximum phase changes in one tick; each handover is immediate, so a measurement
/// that satisfies several exit conditions at once does not cost a tick per step.
const MAX_HANDOVERS_PER_TICK: usize = 8;

impl Controller {
    /// A controller at rest, in the first phase of its strategy.
    pub fn new(cfg: ControlConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let gains = ZeroEpipoleGains {
            g_1: cfg.step2.g_1,
            g_2: cfg.step2.g_2,
            exponent: cfg.step2.beta / cfg.step2.gamma,
            boundary_layer_m: cfg.step2.boundary_layer_m,
        };
        Ok(Self {
            cfg,
            gains,
            phase: Phase::Start,
            limiter: VelocityLimiter::new(cfg.limits),
            d_hat_m: cfg.step2.d_hat0_m,
            latest: None,
            estimate: None,
            age_s: 0.0,
            e_tilde_m: 0.0,
            integral_d_m2_s: 0.0,
            filtered_d_m2: None,
            settled_s: 0.0,
            align_e_au_filtered_m: None,
            zero_e_du_filtered_m: None,
            law_d_m2: None,
            step1_diff_filtered_m: None,
            step1_exit: WindowMean::new(cfg.step1.exit_window_s),
            zero_exit: WindowMean::new(cfg.step2.exit_window_s),
            zero_start_sign: None,
            align_exit: WindowMean::new(cfg.step2.align_exit_window_s),
            approach_filter: None,
            fresh_features: false,
            reverse_plan: None,
            crossing: None,
            reverse_travel_m: 0.0,
            fresh_for_fit: false,
            reverse_exit: WindowMean::new(cfg.step2.align_exit_window_s),
            reverse_start_ratio: None,
            recent_epipoles: [None; 3],
            recent_headings: [None; 3],
            slow_for_s: 0.0,
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &ControlConfig {
        &self.cfg
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The distance estimate `d_hat`, metres.
    pub fn d_hat_m(&self) -> f64 {
        self.d_hat_m
    }

    /// A new valid measurement (one camera frame).
    pub fn on_measurement(&mut self, m: Measurement) {
        let finite = m
            .epipoles
            .is_none_or(|e| e.e_au_m.is_finite() && e.e_du_m.is_finite())
            && m.heading_error_rad.is_none_or(f64::is_finite)
            && m.features
                .is_none_or(|f| f.d_m2.is_finite() && f.desired_norm_sq_m2.is_finite());
        if !finite {
            self.on_invalid_measurement();
            return;
        }
        let k = self.cfg.measurement_gain;
        self.estimate = match (self.estimate, m.epipoles) {
            (Some(pred), Some(meas))
                if self.cfg.predict_epipoles
                    && pred.desired_centre_behind == meas.desired_centre_behind =>
            {
                Some(Epipoles {
                    e_au_m: pred.e_au_m + k * (meas.e_au_m - pred.e_au_m),
                    e_du_m: pred.e_du_m + k * (meas.e_du_m - pred.e_du_m),
                    desired_centre_behind: meas.desired_centre_behind,
                })
            }
            (_, meas) => meas,
        };
        self.recent_epipoles.rotate_left(1);
        self.recent_epipoles[2] = m.epipoles;
        self.recent_headings.rotate_left(1);
        self.recent_headings[2] = m.heading_error_rad;
        self.latest = Some(m);
        self.fresh_features = true;
        self.fresh_for_fit = true;
        self.age_s = 0.0;
    }

    /// Vision reported that this frame has no measurement: the robot stops until a
    /// valid one arrives.
    pub fn on_invalid_measurement(&mut self) {
        self.latest = None;
        self.estimate = None;
        self.recent_epipoles = [None; 3];
        self.recent_headings = [None; 3];
    }

    /// One control period of `dt_s` seconds. The newest measurement's age is counted
    /// in ticks: right for the simulator, whose ticks are its clock. A process whose
    /// ticks can be late (a stalled or frozen process) uses
    /// [`Controller::tick_with_measurement_age`].
    pub fn tick(&mut self, dt_s: f64) -> ControlOutput {
        let age_s = self.age_s + dt_s;
        self.tick_with_measurement_age(dt_s, age_s)
    }

    /// One control period of `dt_s` seconds, with the newest measurement's age, s,
    /// as the caller's clock measures it from the frame's capture stamp. A measurement
    /// older than `measurement_timeout_s`, or an age that is not a finite,
    /// non-negative number, holds the robot, however few ticks have passed: after
    /// the process was frozen for a second, the measurement it still holds is a
    /// second old, not one tick.
    pub fn tick_with_measurement_age(&mut self, dt_s: f64, age_s: f64) -> ControlOutput {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return self.hold(HoldReason::NonFinite);
        }
        self.age_s = if age_s.is_finite() && age_s >= 0.0 {
            age_s
        } else {
            f64::INFINITY
        };
        let Some(m) = self.latest else {
            return self.hold(HoldReason::NoMeasurement);
        };
        if self.age_s > self.cfg.measurement_timeout_s {
            return self.hold(HoldReason::StaleMeasurement);
        }
        let raw = match self.law(&m, dt_s) {
            Ok(raw) => raw,
            Err(reason) => return self.hold(reason),
        };
        if !raw.is_finite() {
            return self.hold(HoldReason::NonFinite);
        }
        let intended = self.limiter.apply(raw, dt_s);
        let acted_on = self.estimate;
        if let Some(e) = self.estimate {
            let f = self.cfg.focal_length_m;
            self.d_hat_m = (self.d_hat_m
                + dt_s * laws::distance_estimate_rate_m_s(&e, intended.v_m_s, f))
            .max(self.cfg.step2.d_hat_min_m);
            if self.cfg.predict_epipoles {
                self.estimate = Some(predict(
                    &e,
                    self.d_hat_m,
                    intended.v_m_s,
                    intended.omega_rad_s,
                    f,
                    dt_s,
                ));
            }
        }
        ControlOutput {
            command: self.limiter.compensate_dead_zone(intended),
            intended,
            phase: self.phase,
            hold: None,
            d_hat_m: self.d_hat_m,
            epipoles: acted_on,
        }
    }

    /// Holds the robot for a reason outside the controller (the drive reports a
    /// fault): a zero command, as for any hold, and the acceleration limit restarts
    /// from rest.
    pub fn hold_for(&mut self, reason: HoldReason) -> ControlOutput {
        self.hold(reason)
    }

    fn hold(&mut self, reason: HoldReason) -> ControlOutput {
        self.limiter.reset();
        ControlOutput {
            command: Twist::ZERO,
            intended: Twist::ZERO,
            phase: self.phase,
            hold: if self.phase == Phase::Done {
                None
            } else {
                Some(reason)
            },
            d_hat_m: self.d_hat_m,
            epipoles: self.estimate,
        }
    }

    /// Epipoles the epipolar laws can use: defined, finite, not near infinity, and
    /// with the desired camera behind (the branch of eq. 7 that settles at pi/2).
    fn usable_epipoles(&self) -> Option<Epipoles> {
        self.estimate.filter(|e| {
            let max = self.cfg.step1.max_epipole_m;
            e.desired_centre_behind && e.e_au_m.abs() < max && e.e_du_m.abs() < max
        })
    }

    /// The braking curve of a tuned rotation, `None` (the paper's exponential) when
    /// its fraction is 0.
    fn rotation_curve(&self, braking_fraction: f64, gain_per_s: f64) -> Option<BrakingCurve> {
        (braking_fraction > 0.0).then_some(BrakingCurve {
            rate_max: self.cfg.limits.omega_max_rad_s,
            decel: braking_fraction * self.cfg.limits.angular_accel_max_rad_s2,
            gain_per_s,
        })
    }

    fn enter_step2(
        &mut self,
        e: &Epipoles,
        u_range: Option<[f64; 2]>,
        features: Option<vs_geometry::FeatureError>,
    ) {
        self.zero_e_du_filtered_m = None;
        self.zero_exit.clear();
        self.zero_start_sign = None;
        self.align_exit.clear();
        if self.cfg.strategy == Strategy::ThreeStepReverse {
            let f = self.cfg.focal_length_m;
            if let Some(plan) = ReversePlan::new(e.e_du_m, u_range, f, &self.cfg.reverse) {
                // Prior on y_0: d_hat along the bearing e_du gives.
                let phi = (f / e.e_du_m.abs()).atan();
                let psi = std::f64::consts::FRAC_PI_2 + plan.heading_error_rad;
                let mut fit = CrossingFit::new(
                    psi,
                    self.d_hat_m * phi.sin(),
                    self.cfg.step3.distance_filter.initial_distance_rel_std,
                    self.cfg.reverse.e_du_noise_m / f,
                );
                fit.add(e.e_du_m, 0.0, f);
                self.reverse_plan = Some(plan);
                self.crossing = Some(fit);
                self.reverse_travel_m = 0.0;
                self.reverse_exit.clear();
                self.reverse_start_ratio = features
                    .map(|fe| shaped_laws::depth_ratio(&fe))
                    .filter(|r| r.is_finite() && *r > 0.0);
                self.phase = Phase::ReverseTurn;
                return;
            }
        }
        let c = &self.cfg.step2;
        self.phase = if e.e_du_m.abs() < c.e_du_tolerance_m {
            Phase::AlignRotation
        } else if e.e_au_m.abs() < c.singular_e_au_m {
            self.e_tilde_m = c.e_tilde_m.copysign(e.e_du_m);
            Phase::Preliminary
        } else {
            Phase::ZeroEpipoles
        };
    }

    /// The epipoles as eq. (30) sees them: with the cheirality bit, or, to reproduce
    /// the paper's baseline, with eq. (18)'s `sign(e_au e_du)` in its place. Only the
    /// law takes the printed sign; the phase logic and the predictor keep the true one.
    fn law_sign(&self, e: Epipoles) -> Epipoles {
        match self.cfg.step2.cos_sign {
            CosSignSource::Cheirality => e,
            CosSignSource::EpipoleProduct => Epipoles {
                desired_centre_behind: e.e_au_m * e.e_du_m >= 0.0,
                ..e
            },
        }
    }

    fn enter_step3(&mut self) {
        self.phase = Phase::Approach;
        self.integral_d_m2_s = 0.0;
        self.filtered_d_m2 = None;
        self.law_d_m2 = None;
        self.settled_s = 0.0;
        self.approach_filter = None;
        self.slow_for_s = 0.0;
    }

    /// Runs the current phase's law, handing over to the next phase as its exit
    /// condition is met. The command of the current phase, after at most [`MAX_HANDOVERS_PER_TICK`]
    /// handovers: each phase's method returns its command, or `None` once it has
    /// handed over to the next phase within this tick.
    fn law(&mut self, m: &Measurement, dt_s: f64) -> Result<Twist, HoldReason> {
        for _ in 0..MAX_HANDOVERS_PER_TICK {
            let command = match self.phase {
                Phase::Start => self.start(m)?,
                Phase::OrientEpipolar => self.orient_epipolar(m, dt_s)?,
                Phase::OrientHomography => self.orient_homography(m)?,
                Phase::Advance => self.advance(m)?,
                Phase::Preliminary => self.preliminary()?,
                Phase::ZeroEpipoles => self.zero_epipoles(m, dt_s)?,
                Phase::AlignRotation => self.align_rotation(dt_s)?,
                Phase::ReverseTurn | Phase::ReverseBack | Phase::ReverseAlign => {
                    self.reverse_step(m, dt_s)?
                }
                Phase::Approach => Some(self.approach(m, dt_s)?),
                Phase::Done => Some(Twist::ZERO),
            };
            if let Some(command) = command {
                return Ok(command);
            }
        }
        Err(HoldReason::PhaseLoop)
    }

    /// The start: step 1 for the three-step strategies, step 2 at once for the
    /// baseline (ref. [6] has no step 1). Always hands over.
    fn start(&mut self, m: &Measurement) -> Result<Option<Twist>, HoldReason> {
        match self.cfg.strategy {
            Strategy::ThreeStep | Strategy::ThreeStepPaperGains | Strategy::ThreeStepReverse => {
                self.phase = Phase::OrientEpipolar
            }
            Strategy::Baseline => {
                let e = self.usable_epipoles().ok_or(HoldReason::MissingEpipoles)?;
                self.enter_step2(&e, m.feature_u_range_m, m.features);
            }
        }
        Ok(None)
    }

    /// Step 1, eq. (7) (or its braking curve): rotate until the epipoles agree; where
    /// they are undefined but the homography's heading is known, Remark 1.
    fn orient_epipolar(&mut self, m: &Measurement, dt_s: f64) -> Result<Option<Twist>, HoldReason> {
        let f = self.cfg.focal_length_m;
        let Some(e) = self.usable_epipoles() else {
            if m.heading_error_rad.is_none() {
                return Err(HoldReason::MissingEpipoles);
            }
            self.phase = Phase::OrientHomography;
            return Ok(None);
        };
        // The exit is decided on a low-passed difference, as in step 2: with 0.5 px of
        // noise a single frame rarely falls inside 2e-5 m.
        let diff = exit_value(
            &mut self.step1_diff_filtered_m,
            &mut self.step1_exit,
            e.e_du_m - e.e_au_m,
            dt_s,
            self.cfg.step2.exit_filter_time_constant_s,
        );
        if diff.is_some_and(|d| d.abs() < self.cfg.step1.tolerance_m) {
            self.enter_step2(&e, m.feature_u_range_m, m.features);
            return Ok(None);
        }
        Ok(Some(
            match self.rotation_curve(
                self.cfg.step1.braking_fraction,
                self.cfg.step1.braking_gain_per_s,
            ) {
                Some(curve) => shaped_laws::step_one_braking(&e, &curve, f),
                None => laws::step_one_orientation(&e, self.cfg.step1.g_x),
            },
        ))
    }

    /// Remark 1: rotate on the homography's heading while the epipoles are undefined
    /// (on `y = 0`), then advance.
    fn orient_homography(&mut self, m: &Measurement) -> Result<Option<Twist>, HoldReason> {
        if self.usable_epipoles().is_some() {
            self.phase = Phase::OrientEpipolar;
            return Ok(None);
        }
        let h = m.heading_error_rad.ok_or(HoldReason::MissingRotation)?;
        if h.abs() < self.cfg.step1.homography_tolerance_rad {
            self.phase = Phase::Advance;
            return Ok(None);
        }
        Ok(Some(laws::homography_rotation(h, self.cfg.step1.g_r)))
    }

    /// Leave `y = 0`, where the epipoles are undefined, at the advance speed while
    /// holding the heading; step 2 once they are defined.
    fn advance(&mut self, m: &Measurement) -> Result<Option<Twist>, HoldReason> {
        if let Some(e) = self.usable_epipoles() {
            self.enter_step2(&e, m.feature_u_range_m, m.features);
            return Ok(None);
        }
        let h = m.heading_error_rad.ok_or(HoldReason::MissingRotation)?;
        let hold_heading = laws::homography_rotation(h, self.cfg.step1.g_r);
        Ok(Some(Twist::new(
            self.cfg.step1.advance_speed_m_s,
            hold_heading.omega_rad_s,
        )))
    }

    /// Remark 3's preliminary manoeuvre, eq. (31): displace `e_au` from the singular
    /// zero to `e_tilde`, then step 2.
    fn preliminary(&mut self) -> Result<Option<Twist>, HoldReason> {
        let e = self.estimate.ok_or(HoldReason::MissingEpipoles)?;
        if (e.e_au_m - self.e_tilde_m).abs() < 0.1 * self.e_tilde_m.abs() {
            self.phase = Phase::ZeroEpipoles;
            return Ok(None);
        }
        let f = self.cfg.focal_length_m;
        Ok(Some(laws::preliminary_manoeuvre(
            &e,
            self.e_tilde_m,
            self.cfg.step2.g_1,
            f,
        )))
    }

    /// Step 2, eqs. (23)-(30): zero both epipoles by the finite-time law with the
    /// adaptive distance `d_hat`, under the braking limit and the view guard; the
    /// final rotation once `e_du` is zero (or crossed).
    fn zero_epipoles(&mut self, m: &Measurement, dt_s: f64) -> Result<Option<Twist>, HoldReason> {
        let f = self.cfg.focal_length_m;
        let e = self.estimate.ok_or(HoldReason::MissingEpipoles)?;
        // As for the end of the pure rotation: one noisy frame below the tolerance must
        // not end the phase (measured: 1.8 cm of lateral offset left at 0.5 px of noise).
        let filtered = exit_value(
            &mut self.zero_e_du_filtered_m,
            &mut self.zero_exit,
            e.e_du_m,
            dt_s,
            self.cfg.step2.exit_filter_time_constant_s,
        );
        // The law drives e_du to zero from one side, so a sign that turned (in the
        // median of three frames) says it has been crossed, however large the readings:
        // near the end of step 2 the homography's two decompositions meet and the
        // readings jump from -1.3 to +1.3 mm where the truth crosses from -0.17 to
        // +0.07 mm, and the window mean, which needs 9 frames to cross, left the robot
        // 7 cm past the axis (pipeline, from (-2.25, 2.19, 0.47 pi)).
        let median_sign = median_epipoles(&self.recent_epipoles)
            .map(|m| m.e_du_m.signum())
            .filter(|s| *s != 0.0);
        if self.zero_start_sign.is_none() {
            self.zero_start_sign = median_sign;
        }
        let crossed = self.cfg.step2.exit_on_crossing
            && matches!((self.zero_start_sign, median_sign), (Some(a), Some(b)) if a != b);
        if crossed || filtered.is_some_and(|d| d.abs() < self.cfg.step2.e_du_tolerance_m) {
            self.phase = Phase::AlignRotation;
            self.align_e_au_filtered_m = None;
            self.align_exit.clear();
            return Ok(None);
        }
        if e.e_au_m == 0.0 {
            // Exactly singular (Remark 3): displace e_au first.
            self.e_tilde_m = self.cfg.step2.e_tilde_m.copysign(e.e_du_m);
            self.phase = Phase::Preliminary;
            return Ok(None);
        }
        let mut law = laws::zero_epipoles(&self.law_sign(e), self.d_hat_m, &self.gains, f);
        let braking = self.cfg.step2.braking_fraction * self.cfg.limits.accel_max_m_s2;
        if braking > 0.0 {
            law = laws::scale_to_speed(
                law,
                laws::braking_speed_limit_m_s(&e, self.d_hat_m, braking, f),
            );
        }
        Ok(Some(self.cfg.step2.view_guard.apply(
            law,
            m.feature_u_range_m,
            m.image_u_range_m,
            f,
        )))
    }

    /// Remark 3(ii): the final rotation that zeroes `e_au` (or its braking curve),
    /// then step 3.
    fn align_rotation(&mut self, dt_s: f64) -> Result<Option<Twist>, HoldReason> {
        let f = self.cfg.focal_length_m;
        let e = self.estimate.ok_or(HoldReason::MissingEpipoles)?;
        // Decide the end on a low-passed e_au: e_au decays from one side, so the first
        // noisy frame below the tolerance comes early and leaves a one-sided heading bias
        // (0.1 degrees at 0.5 px of noise), which step 3's straight drive turns into a
        // lateral error. The filter's lag errs on the safe side.
        let filtered = exit_value(
            &mut self.align_e_au_filtered_m,
            &mut self.align_exit,
            e.e_au_m,
            dt_s,
            self.cfg.step2.exit_filter_time_constant_s,
        );
        if filtered.is_some_and(|a| a.abs() < self.cfg.step2.e_au_tolerance_m) {
            self.enter_step3();
            return Ok(None);
        }
        Ok(Some(
            match self.rotation_curve(
                self.cfg.step2.align_braking_fraction,
                self.cfg.step2.align_braking_gain_per_s,
            ) {
                Some(curve) => shaped_laws::align_rotation_braking(&e, &curve, f),
                None => laws::align_rotation(&e, self.cfg.step2.g_1, f),
            },
        ))
    }

    /// The reversing step 2 ([`crate::reverse`]): the command, or `None` after a
    /// handover (the caller runs the next phase in the same tick).
    fn reverse_step(&mut self, m: &Measurement, dt_s: f64) -> Result<Option<Twist>, HoldReason> {
        let f = self.cfg.focal_length_m;
        let rc = self.cfg.reverse;
        let plan = self.reverse_plan.ok_or(HoldReason::PhaseLoop)?;
        // The heading: the homography's (Remark 1: defined where the epipoles are not,
        // as when the line passes y = 0 beside the goal), else the epipoles'.
        let h = m
            .heading_error_rad
            .or_else(|| m.epipoles.map(|e| shaped_laws::heading_error_rad(&e, f)))
            .ok_or(HoldReason::MissingRotation)?;
        let fresh = std::mem::take(&mut self.fresh_for_fit);
        if let (true, Some(fit), Some(e)) = (fresh, self.crossing.as_mut(), m.epipoles) {
            if e.e_du_m.abs() < self.cfg.step1.max_epipole_m && self.phase != Phase::ReverseAlign {
                // During the turn e_du does not change (it is the desired view's).
                let travel = if self.phase == Phase::ReverseTurn {
                    0.0
                } else {
                    self.reverse_travel_m
                };
                fit.add(e.e_du_m, travel, f);
            }
        }
        let rotation = |fraction: f64, gain: f64| BrakingCurve {
            rate_max: self.cfg.limits.omega_max_rad_s,
            decel: fraction * self.cfg.limits.angular_accel_max_rad_s2,
            gain_per_s: gain,
        };
        match self.phase {
            Phase::ReverseTurn => {
                let err = h - plan.heading_error_rad;
                let mean = self.reverse_exit.push(err, dt_s);
                if mean.is_some_and(|x| x.abs() < rc.heading_tolerance_rad) {
                    self.phase = Phase::ReverseBack;
                    self.reverse_travel_m = 0.0;
                    return Ok(None);
                }
                let c = rotation(
                    self.cfg.step1.braking_fraction,
                    self.cfg.step1.braking_gain_per_s,
                );
                Ok(Some(Twist::new(0.0, -c.rate(err))))
            }
            Phase::ReverseBack => {
                let last_v = self.limiter.last().v_m_s;
                self.reverse_travel_m += -last_v * dt_s;
                let (s_star, _) = self
                    .crossing
                    .as_ref()
                    .map(CrossingFit::crossing)
                    .ok_or(HoldReason::PhaseLoop)?;
                let left = s_star - self.reverse_travel_m;
                if left < rc.travel_tolerance_m && last_v.abs() < self.cfg.step3.settle_speed_m_s {
                    self.phase = Phase::ReverseAlign;
                    self.reverse_exit.clear();
                    return Ok(None);
                }
                let curve = BrakingCurve {
                    rate_max: self.cfg.limits.v_max_m_s,
                    decel: rc.braking_fraction * self.cfg.limits.accel_max_m_s2,
                    gain_per_s: rc.braking_gain_per_s,
                };
                Ok(Some(reverse::backing(left, h, &plan, &curve, &rc)))
            }
            _ => {
                let mean = self.reverse_exit.push(h, dt_s);
                if mean.is_some_and(|x| x.abs() < rc.heading_tolerance_rad) {
                    let (_, y_star) = self
                        .crossing
                        .as_ref()
                        .map(CrossingFit::crossing)
                        .ok_or(HoldReason::PhaseLoop)?;
                    // Step 3's filter starts from the distance the fit gives, and the
                    // scene depth from the ratio measured where the fit started.
                    self.d_hat_m = y_star.abs().max(self.cfg.step2.d_hat_min_m);
                    self.enter_step3();
                    let (_, y0) = self
                        .crossing
                        .as_ref()
                        .map(CrossingFit::start_m)
                        .ok_or(HoldReason::PhaseLoop)?;
                    if let Some(r0) = self.reverse_start_ratio.filter(|_| y0 > 0.0) {
                        self.approach_filter = ApproachFilter::start_at(
                            y_star,
                            r0 / y0,
                            self.cfg.step3.distance_filter,
                        );
                        self.fresh_features = true;
                    }
                    return Ok(None);
                }
                let c = rotation(
                    self.cfg.step2.align_braking_fraction,
                    self.cfg.step2.align_braking_gain_per_s,
                );
                Ok(Some(Twist::new(0.0, -c.rate(h))))
            }
        }
    }

    /// Step 3 with anti-windup: the integral restarts when `D` changes sign (the goal
    /// was crossed), is frozen while the command saturates, and its contribution
    /// `g_i integral(D)` is clamped to `integral_limit_m_s`. Without these the paper's
    /// `g_i / g_t = 0.01` leaves a slow pole at `-g_i/g_t` s^-1 whose overshoot
    /// (about `g_i / (g_t^2 dD/dy)` of the travel) decays over ~100 s, the likely
    /// source of the 2-4 cm final errors in the paper's Table 1; unclamped, the
    /// integral built up over a 40 s approach carried the robot 2.5 cm past the goal.
    ///
    /// The law acts on `D` low-passed over `law_filter_time_constant_s`: near the goal
    /// the command is a few mm/s, and frame-to-frame noise on `D` flips its sign,
    /// which the actuator dead zone turns into lost motion (measured: runs stalled
    /// 2 cm short at 0.5 px of noise) and which resets the integral every frame.
    fn approach(&mut self, m: &Measurement, dt_s: f64) -> Result<Twist, HoldReason> {
        let fe = m.features.ok_or(HoldReason::MissingFeatures)?;
        let v = if self.cfg.step3.depth_normalised {
            self.approach_speed_depth_normalised(&fe, dt_s)?
        } else {
            self.approach_speed_paper(&fe, dt_s)
        };
        let Some(v) = v else {
            self.phase = Phase::Done;
            return Ok(Twist::ZERO);
        };
        let c = self.cfg.step3;
        // The distance the steering scales with: the tuned step 3's filter where it
        // runs (measured from D), else d_hat, which keeps step 2's bias d_hat0 - d0.
        let distance_m = self
            .approach_filter
            .map_or(self.d_hat_m, |f| f.distance_m().abs());
        let (steer_epipoles, hold_heading) = if c.median_of_three {
            (
                median_epipoles(&self.recent_epipoles),
                median3(&self.recent_headings),
            )
        } else {
            (self.estimate, m.heading_error_rad)
        };
        let hold = || hold_heading.map_or(0.0, |h| -c.heading_hold_gain_per_s * h);
        // Where the epipoles cannot steer (either past `lateral_max_epipole_m`: step 2
        // left the robot off the axis, or its heading off), the heading is held, not
        // left as it is: with 0 here, a run on the photographs (configs/
        // sim-natural-facades.toml from (2, 4, 0.7 pi)) left step 2 9.4 m out with the
        // heading 15.6 deg off and drove on straight with it, although vision measured
        // it 14-18 deg off (at (0.9, 6.3)), and ended 2.4 m to the side ("converged"
        // 2.46 m off).
        let omega = if !c.lateral_correction {
            0.0
        } else if distance_m >= c.lateral_min_distance_m {
            steer_epipoles
                .and_then(|e| {
                    laws::approach_steering(
                        &e,
                        v,
                        distance_m,
                        self.cfg.focal_length_m,
                        c.lateral_max_epipole_m,
                    )
                })
                .unwrap_or_else(hold)
        } else {
            hold()
        };
        Ok(Twist::new(v, omega))
    }

    /// Step 3's speed with the tuned law ([`shaped_laws::approach_braking`]); `None`
    /// once converged: the filtered distance and its standard deviation within
    /// `position_tolerance_m`, and every command for `settle_time_s` slower than
    /// `settle_speed_m_s` and `settle_rate_rad_s` (the heading hold has settled too).
    fn approach_speed_depth_normalised(
        &mut self,
        fe: &vs_geometry::FeatureError,
        dt_s: f64,
    ) -> Result<Option<f64>, HoldReason> {
        let c = self.cfg.step3;
        let ratio = shaped_laws::depth_ratio(fe);
        if !ratio.is_finite() {
            return Err(HoldReason::MissingFeatures);
        }
        let last_v = self.limiter.last().v_m_s;
        let filter = match self.approach_filter.as_mut() {
            Some(filter) => {
                filter.predict(last_v, dt_s);
                if self.fresh_features {
                    filter.update(ratio);
                }
                filter
            }
            None => self.approach_filter.insert(
                ApproachFilter::start(self.d_hat_m, ratio, c.distance_filter)
                    .ok_or(HoldReason::NonFinite)?,
            ),
        };
        self.fresh_features = false;
        let y_hat = filter.distance_m();
        let settled_estimate = y_hat.abs() < c.position_tolerance_m
            && filter.distance_std_m() < c.position_tolerance_m;
        if (self.integral_d_m2_s > 0.0) != (y_hat > 0.0) {
            self.integral_d_m2_s = 0.0;
        }
        if last_v.abs() < 0.999 * self.cfg.limits.v_max_m_s {
            self.integral_d_m2_s += y_hat * dt_s;
        }
        if c.integral_gain_per_s2 > 0.0 {
            let bound = c.integral_limit_m_s / c.integral_gain_per_s2;
            self.integral_d_m2_s = self.integral_d_m2_s.clamp(-bound, bound);
        }
        let last_omega = self.limiter.last().omega_rad_s;
        self.slow_for_s =
            if last_v.abs() < c.settle_speed_m_s && last_omega.abs() < c.settle_rate_rad_s {
                self.slow_for_s + dt_s
            } else {
                0.0
            };
        if self.slow_for_s >= c.settle_time_s && settled_estimate {
            return Ok(None);
        }
        let curve = BrakingCurve {
            rate_max: self.cfg.limits.v_max_m_s,
            decel: c.braking_fraction * self.cfg.limits.accel_max_m_s2,
            gain_per_s: c.braking_gain_per_s,
        };
        Ok(Some(
            shaped_laws::approach_braking(
                y_hat,
                self.integral_d_m2_s,
                &curve,
                c.integral_gain_per_s2,
            )
            .v_m_s,
        ))
    }

    /// Step 3's speed with eq. (32) and the paper's gains; `None` once converged.
    fn approach_speed_paper(&mut self, fe: &vs_geometry::FeatureError, dt_s: f64) -> Option<f64> {
        let c = self.cfg.step3;
        let previous_law_d = self.law_d_m2;
        let d = low_pass(
            &mut self.law_d_m2,
            fe.d_m2,
            dt_s,
            c.law_filter_time_constant_s,
        );
        let last_v = self.limiter.last().v_m_s;
        if previous_law_d.is_some_and(|p| p.signum() != d.signum()) {
            self.integral_d_m2_s = 0.0;
        } else if last_v.abs() < 0.999 * self.cfg.limits.v_max_m_s {
            self.integral_d_m2_s += d * dt_s;
        }
        if c.g_i > 0.0 {
            let bound = c.integral_limit_m_s / c.g_i;
            self.integral_d_m2_s = self.integral_d_m2_s.clamp(-bound, bound);
        }
        let filtered = low_pass(
            &mut self.filtered_d_m2,
            fe.d_m2,
            dt_s,
            c.filter_time_constant_s,
        );
        // At rest as well as close: with pixel noise the filtered D can dip below the
        // tolerance for a moment while the robot still rolls in at the integral's
        // clamped speed (measured: stops 2 cm short in 0.8% of noisy sweep runs).
        if filtered.abs() < c.relative_tolerance * fe.desired_norm_sq_m2
            && last_v.abs() < c.settle_speed_m_s
        {
            self.settled_s += dt_s;
            if self.settled_s >= c.settle_time_s {
                return None;
            }
        } else {
            self.settled_s = 0.0;
        }
        Some(laws::approach(d, self.integral_d_m2_s, c.g_t, c.g_i).v_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_geometry::{epipoles, FeatureError, Pose2};

    /// Step 3, 6 m out, 0.9 m off the axis with the heading 15.6 deg off: the
    /// epipoles (0.014 m) are past the steering's 5 degrees, so the heading is held
    /// (turning back towards the axis's direction), not left as it is.
    #[test]
    fn where_the_epipoles_cannot_steer_step_3_holds_the_heading() {
        let pose = Pose2::new(0.9, 6.3, 0.5867 * std::f64::consts::PI);
        let e = epipoles::by_projection(&pose, 0.04).unwrap();
        let cfg = ControlConfig::default();
        assert!(e.e_au_m.abs() > cfg.step3.lateral_max_epipole_m, "{e:?}");
        let mut c = Controller::new(cfg).unwrap();
        c.enter_step3();
        c.d_hat_m = 6.4;
        let m = Measurement {
            epipoles: Some(e),
            heading_error_rad: Some(pose.heading_error_rad()),
            features: Some(FeatureError {
                d_m2: 0.9,
                desired_norm_sq_m2: 1.0,
            }),
            feature_u_range_m: None,
            image_u_range_m: None,
        };
        let mut omega = 0.0;
        for _ in 0..40 {
            c.on_measurement(m);
            let out = c.tick(0.005);
            assert_eq!(out.phase, Phase::Approach);
            assert!(out.hold.is_none(), "{out:?}");
            omega = out.intended.omega_rad_s;
        }
        assert!(pose.heading_error_rad() > 0.2);
        assert!(omega < -0.05, "turning back: {omega} rad/s");
    }
}
