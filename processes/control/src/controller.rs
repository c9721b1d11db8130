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

use crate::config::{ConfigError, ControlConfig, CosSignSource, Strategy};
use crate::epipole_kinematics::predict;
use crate::laws::{self, ZeroEpipoleGains};
use crate::limits::VelocityLimiter;
use crate::measurement::Measurement;
use crate::phase::{HoldReason, Phase};
use crate::twist::Twist;
use serde::{Deserialize, Serialize};
use vs_geometry::Epipoles;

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
    /// Sum and count of the `e_du` measured during [`Phase::AlignRotation`].
    align_e_du_sum_m: f64,
    align_frames: u32,
    /// Low-passed `|e_au|` that decides the end of the pure rotation.
    align_e_au_filtered_m: Option<f64>,
    reentries: u32,
}

/// Frames of pure rotation needed before the averaged `e_du` is trusted.
const MIN_ALIGN_FRAMES: u32 = 10;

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
            align_e_du_sum_m: 0.0,
            align_frames: 0,
            align_e_au_filtered_m: None,
            reentries: 0,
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
        let finite = m.epipoles.is_none_or(|e| e.e_au_m.is_finite() && e.e_du_m.is_finite())
            && m.heading_error_rad.is_none_or(f64::is_finite)
            && m.features.is_none_or(|f| f.d_m2.is_finite() && f.desired_norm_sq_m2.is_finite());
        if !finite {
            self.on_invalid_measurement();
            return;
        }
        let k = self.cfg.measurement_gain;
        self.estimate = match (self.estimate, m.epipoles) {
            (Some(pred), Some(meas)) if self.cfg.predict_epipoles && pred.desired_centre_behind == meas.desired_centre_behind => Some(Epipoles {
                e_au_m: pred.e_au_m + k * (meas.e_au_m - pred.e_au_m),
                e_du_m: pred.e_du_m + k * (meas.e_du_m - pred.e_du_m),
                desired_centre_behind: meas.desired_centre_behind,
            }),
            (_, meas) => meas,
        };
        if let (Phase::AlignRotation, Some(meas)) = (self.phase, m.epipoles) {
            self.align_e_du_sum_m += meas.e_du_m;
            self.align_frames += 1;
        }
        self.latest = Some(m);
        self.age_s = 0.0;
    }

    /// Vision reported that this frame has no measurement: the robot stops until a
    /// valid one arrives.
    pub fn on_invalid_measurement(&mut self) {
        self.latest = None;
        self.estimate = None;
    }

    /// One control period of `dt_s` seconds.
    pub fn tick(&mut self, dt_s: f64) -> ControlOutput {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return self.hold(HoldReason::NonFinite);
        }
        self.age_s += dt_s;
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
            self.d_hat_m = (self.d_hat_m + dt_s * laws::distance_estimate_rate_m_s(&e, intended.v_m_s, f))
                .max(self.cfg.step2.d_hat_min_m);
            if self.cfg.predict_epipoles {
                self.estimate = Some(predict(&e, self.d_hat_m, intended.v_m_s, intended.omega_rad_s, f, dt_s));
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

    fn hold(&mut self, reason: HoldReason) -> ControlOutput {
        self.limiter.reset();
        ControlOutput {
            command: Twist::ZERO,
            intended: Twist::ZERO,
            phase: self.phase,
            hold: if self.phase == Phase::Done { None } else { Some(reason) },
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

    fn enter_step2(&mut self, e: &Epipoles) {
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

    /// The mean `e_du` measured during the pure rotation, if enough frames were seen
    /// and it is off by more than twice the tolerance.
    ///
    /// A pure rotation does not move the camera centre, so the true `e_du` is
    /// constant during [`Phase::AlignRotation`], and its mean over the phase is a far
    /// better estimate than the single noisy frame that ended
    /// [`Phase::ZeroEpipoles`]. Not in the paper, which has no noise model.
    fn misaligned_e_du(&self) -> Option<f64> {
        if self.align_frames < MIN_ALIGN_FRAMES || self.reentries >= self.cfg.step2.max_reentries {
            return None;
        }
        let mean = self.align_e_du_sum_m / f64::from(self.align_frames);
        (mean.abs() > 2.0 * self.cfg.step2.e_du_tolerance_m).then_some(mean)
    }

    /// Goes back to step 2 to remove a residual `e_du`: `e_au` is zero by now, the
    /// singular case of Remark 3(i), so through the preliminary manoeuvre.
    fn reenter_step2(&mut self, mean_e_du_m: f64) {
        self.reentries += 1;
        self.align_e_du_sum_m = 0.0;
        self.align_frames = 0;
        if let Some(e) = self.estimate.as_mut() {
            e.e_du_m = mean_e_du_m;
        }
        self.e_tilde_m = self.cfg.step2.e_tilde_m.copysign(mean_e_du_m);
        self.phase = Phase::Preliminary;
    }

    fn enter_step3(&mut self) {
        self.phase = Phase::Approach;
        self.integral_d_m2_s = 0.0;
        self.filtered_d_m2 = None;
        self.settled_s = 0.0;
    }

    /// Runs the current phase's law, handing over to the next phase as its exit
    /// condition is met.
    fn law(&mut self, m: &Measurement, dt_s: f64) -> Result<Twist, HoldReason> {
        let f = self.cfg.focal_length_m;
        if self.cfg.step2.cos_sign == CosSignSource::EpipoleProduct {
            if let Some(e) = self.estimate.as_mut() {
                e.desired_centre_behind = e.e_au_m * e.e_du_m >= 0.0;
            }
        }
        for _ in 0..MAX_HANDOVERS_PER_TICK {
            match self.phase {
                Phase::Start => match self.cfg.strategy {
                    Strategy::ThreeStep => self.phase = Phase::OrientEpipolar,
                    Strategy::Baseline => {
                        let e = self.usable_epipoles().ok_or(HoldReason::MissingEpipoles)?;
                        self.enter_step2(&e);
                    }
                },
                Phase::OrientEpipolar => match self.usable_epipoles() {
                    None if m.heading_error_rad.is_some() => self.phase = Phase::OrientHomography,
                    None => return Err(HoldReason::MissingEpipoles),
                    Some(e) if (e.e_du_m - e.e_au_m).abs() < self.cfg.step1.tolerance_m => self.enter_step2(&e),
                    Some(e) => return Ok(laws::step_one_orientation(&e, self.cfg.step1.g_x)),
                },
                Phase::OrientHomography => {
                    if self.usable_epipoles().is_some() {
                        self.phase = Phase::OrientEpipolar;
                        continue;
                    }
                    let h = m.heading_error_rad.ok_or(HoldReason::MissingRotation)?;
                    if h.abs() < self.cfg.step1.homography_tolerance_rad {
                        self.phase = Phase::Advance;
                        continue;
                    }
                    return Ok(laws::homography_rotation(h, self.cfg.step1.g_r));
                }
                Phase::Advance => {
                    if let Some(e) = self.usable_epipoles() {
                        self.enter_step2(&e);
                        continue;
                    }
                    let h = m.heading_error_rad.ok_or(HoldReason::MissingRotation)?;
                    let hold_heading = laws::homography_rotation(h, self.cfg.step1.g_r);
                    return Ok(Twist::new(self.cfg.step1.advance_speed_m_s, hold_heading.omega_rad_s));
                }
                Phase::Preliminary => {
                    let e = self.estimate.ok_or(HoldReason::MissingEpipoles)?;
                    if (e.e_au_m - self.e_tilde_m).abs() < 0.1 * self.e_tilde_m.abs() {
                        self.phase = Phase::ZeroEpipoles;
                        continue;
                    }
                    return Ok(laws::preliminary_manoeuvre(&e, self.e_tilde_m, self.cfg.step2.g_1, f));
                }
                Phase::ZeroEpipoles => {
                    let e = self.estimate.ok_or(HoldReason::MissingEpipoles)?;
                    if e.e_du_m.abs() < self.cfg.step2.e_du_tolerance_m {
                        self.phase = Phase::AlignRotation;
                        self.align_e_du_sum_m = 0.0;
                        self.align_frames = 0;
                        self.align_e_au_filtered_m = None;
                        continue;
                    }
                    if e.e_au_m == 0.0 {
                        // Exactly singular (Remark 3): displace e_au first.
                        self.e_tilde_m = self.cfg.step2.e_tilde_m.copysign(e.e_du_m);
                        self.phase = Phase::Preliminary;
                        continue;
                    }
                    let law = laws::zero_epipoles(&e, self.d_hat_m, &self.gains, f);
                    let braking = self.cfg.step2.braking_fraction * self.cfg.limits.accel_max_m_s2;
                    if braking > 0.0 {
                        return Ok(laws::scale_to_speed(law, laws::braking_speed_limit_m_s(&e, self.d_hat_m, braking, f)));
                    }
                    return Ok(law);
                }
                Phase::AlignRotation => {
                    let e = self.estimate.ok_or(HoldReason::MissingEpipoles)?;
                    // Decide the end on a low-passed e_au: e_au decays from one side, so
                    // the first noisy frame below the tolerance comes early and leaves a
                    // one-sided heading bias (0.1 degrees at 0.5 px of noise), which step
                    // 3's straight drive turns into a lateral error. The filter's lag errs
                    // on the safe side.
                    let alpha = (dt_s / self.cfg.step2.exit_filter_time_constant_s.max(dt_s)).min(1.0);
                    let filtered = self.align_e_au_filtered_m.map_or(e.e_au_m, |p| p + alpha * (e.e_au_m - p));
                    self.align_e_au_filtered_m = Some(filtered);
                    if filtered.abs() < self.cfg.step2.e_au_tolerance_m {
                        if let Some(mean) = self.misaligned_e_du() {
                            self.reenter_step2(mean);
                        } else {
                            self.enter_step3();
                        }
                        continue;
                    }
                    return Ok(laws::align_rotation(&e, self.cfg.step2.g_1, f));
                }
                Phase::Approach => return self.approach(m, dt_s),
                Phase::Done => return Ok(Twist::ZERO),
            }
        }
        Err(HoldReason::NonFinite)
    }

    /// Step 3 with anti-windup: the integral restarts when `D` changes sign (the goal
    /// was crossed) and is frozen while the command saturates. Without it the paper's
    /// `g_i / g_t = 0.01` leaves a slow pole at `-g_i/g_t` s^-1 whose overshoot
    /// (about `g_i / (g_t^2 dD/dy)` of the travel) decays over ~100 s: the 2-4 cm final
    /// errors of the paper's Table 1.
    fn approach(&mut self, m: &Measurement, dt_s: f64) -> Result<Twist, HoldReason> {
        let fe = m.features.ok_or(HoldReason::MissingFeatures)?;
        let c = &self.cfg.step3;
        let d = fe.d_m2;
        let last_v = self.limiter.last().v_m_s;
        let previous = self.filtered_d_m2.unwrap_or(d);
        if d.signum() != previous.signum() {
            self.integral_d_m2_s = 0.0;
        } else if last_v.abs() < 0.999 * self.cfg.limits.v_max_m_s {
            self.integral_d_m2_s += d * dt_s;
        }
        let alpha = if c.filter_time_constant_s > 0.0 { (dt_s / c.filter_time_constant_s).min(1.0) } else { 1.0 };
        let filtered = previous + alpha * (d - previous);
        self.filtered_d_m2 = Some(filtered);
        if filtered.abs() < c.relative_tolerance * fe.desired_norm_sq_m2 {
            self.settled_s += dt_s;
            if self.settled_s >= c.settle_time_s {
                self.phase = Phase::Done;
                return Ok(Twist::ZERO);
            }
        } else {
            self.settled_s = 0.0;
        }
        Ok(laws::approach(d, self.integral_d_m2_s, c.g_t, c.g_i))
    }
}
