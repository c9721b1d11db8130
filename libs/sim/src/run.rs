//! The closed loop: camera, estimator, controller, actuator and unicycle, each at its
//! own rate, on one deterministic timeline.

use crate::estimator::{add_pixel_noise, Estimator, Frame, GeometricEstimator, NoMeasurement};
use crate::record::{FrameRecord, Outcome, RunResult, RunSummary, Sample};
use crate::scenario::Scenario;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use thiserror::Error;
use vs_geometry::Actuator;
use vs_geometry::Twist;
use vs_geometry::{epipoles, wrap_angle, Pose2, DESIRED_POSE};
use vs_laws::{ConfigError, Controller, HoldReason, Measurement, Phase};

/// Why a run could not start.
#[derive(Debug, Error)]
pub enum SimError {
    /// The controller rejected its configuration.
    #[error(transparent)]
    Control(#[from] ConfigError),
    /// A rate or duration is not a positive number, or the rates are inconsistent.
    #[error("invalid simulation timing: {0}")]
    Timing(String),
    /// A scene point is not visible from the desired pose, so no desired image exists.
    #[error("scene point {0} is not visible from the desired pose")]
    DesiredNotVisible(usize),
    /// The initial pose has a non-finite coordinate.
    #[error("initial pose must be finite")]
    BadInitialPose,
}

/// Runs one closed loop from `initial` with the exact-geometry estimator.
pub fn simulate(scenario: &Scenario, initial: Pose2) -> Result<RunResult, SimError> {
    let mut est = GeometricEstimator {
        epipole_noise_px: scenario.sim.epipole_noise_px,
        feature_norm: scenario.control.step3.feature_norm,
    };
    simulate_with(scenario, initial, &mut est)
}

/// The control period as a whole number of physics steps: the controller's `dt` must
/// match the time the simulated robot actually moves between two ticks.
fn control_ticks(control_dt_s: f64, physics_dt_s: f64) -> Result<u64, SimError> {
    if !(control_dt_s.is_finite() && control_dt_s > 0.0) {
        return Err(SimError::Timing(
            "control_dt_s must be finite and positive".into(),
        ));
    }
    let n = (control_dt_s / physics_dt_s).round();
    if n < 1.0 || (n * physics_dt_s - control_dt_s).abs() > 1e-9 {
        return Err(SimError::Timing(format!("control_dt_s ({control_dt_s} s) must be a whole multiple of physics_dt_s ({physics_dt_s} s)")));
    }
    Ok(n as u64)
}

/// Runs one closed loop from `initial`, with `estimator` turning frames into
/// measurements (the hook where vision replaces the exact geometry).
pub fn simulate_with(
    scenario: &Scenario,
    initial: Pose2,
    estimator: &mut dyn Estimator,
) -> Result<RunResult, SimError> {
    let sim = &scenario.sim;
    let cam = &scenario.camera;
    if !(initial.x_m.is_finite() && initial.y_m.is_finite() && initial.theta_rad.is_finite()) {
        return Err(SimError::BadInitialPose);
    }
    let dt = sim.physics_dt_s;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SimError::Timing(
            "physics_dt_s must be finite and positive".into(),
        ));
    }
    let control_every = control_ticks(sim.control_dt_s, dt)?;
    if !(sim.camera_dt_s.is_finite() && sim.camera_dt_s >= dt) {
        return Err(SimError::Timing(
            "camera_dt_s must be at least physics_dt_s".into(),
        ));
    }
    if !(sim.latency_s.is_finite()
        && sim.latency_s >= 0.0
        && sim.max_time_s.is_finite()
        && sim.max_time_s > 0.0)
    {
        return Err(SimError::Timing(
            "latency_s must be >= 0 and max_time_s > 0".into(),
        ));
    }
    let control_dt = control_every as f64 * dt;
    let desired_px: Vec<_> = scenario
        .scene
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            cam.project_px(&DESIRED_POSE.camera_from_world(p))
                .filter(|q| cam.in_image(q))
                .ok_or(SimError::DesiredNotVisible(i))
        })
        .collect::<Result<_, _>>()?;

    let mut controller = Controller::new(scenario.control)?;
    let mut actuator = Actuator::new(scenario.actuator);
    let mut rng = ChaCha8Rng::seed_from_u64(sim.seed);
    let mut pose = initial;
    let mut command = Twist::ZERO;
    let mut applied = Twist::ZERO;
    let mut pending: VecDeque<(f64, Result<Measurement, NoMeasurement>)> = VecDeque::new();
    let mut next_capture_s = 0.0;
    let mut latest_d_m2 = None;
    let mut trajectory = Vec::new();
    let mut frames = Vec::new();
    let mut path_m = 0.0;
    let mut min_margin_deg = f64::INFINITY;
    let mut step_durations = [0.0; 3];
    let mut sic_distance_m = None;
    let mut held_s = 0.0;
    let mut last_hold = None;
    let mut features_lost = false;
    let mut outcome = Outcome::TimedOut;
    let mut end_time_s = sim.max_time_s;
    let mut points_px = Vec::with_capacity(desired_px.len());

    let max_steps = (sim.max_time_s / dt).ceil() as u64;
    for k in 0..=max_steps {
        let t = k as f64 * dt;
        if t + 1e-12 >= next_capture_s {
            next_capture_s += sim.camera_dt_s;
            points_px.clear();
            let mut all_visible = true;
            for p in &scenario.scene.points {
                let pc = pose.camera_from_world(p);
                min_margin_deg = min_margin_deg.min(cam.fov_margin_deg(&pc));
                match cam.project_px(&pc) {
                    Some(q) if cam.in_image(&q) || !sim.enforce_fov => points_px.push(q),
                    Some(q) => {
                        all_visible = false;
                        points_px.push(q);
                    }
                    None => all_visible = false,
                }
            }
            if sim.record {
                frames.push(FrameRecord {
                    t_s: t,
                    step: controller.phase().step(),
                    points_px: points_px.iter().map(|q| [q.x, q.y]).collect(),
                });
            }
            let result = if all_visible {
                add_pixel_noise(&mut points_px, sim.feature_noise_px, &mut rng);
                let frame = Frame {
                    t_s: t,
                    points_px: &points_px,
                    desired_px: &desired_px,
                    camera: cam,
                    true_pose: pose,
                };
                estimator.estimate(&frame, &mut rng)
            } else {
                features_lost = true;
                Err(NoMeasurement::FeaturesOutOfView)
            };
            pending.push_back((t + sim.latency_s, result));
        }
        while pending.front().is_some_and(|(due, _)| *due <= t + 1e-12) {
            if let Some((_, result)) = pending.pop_front() {
                match result {
                    Ok(m) => {
                        latest_d_m2 = m.features.map(|f| f.d_m2);
                        controller.on_measurement(m);
                    }
                    Err(_) => controller.on_invalid_measurement(),
                }
            }
        }
        if k % control_every == 0 {
            let out = controller.tick(control_dt);
            command = out.command;
            let step = out.phase.step();
            if (1..=3).contains(&step) {
                step_durations[usize::from(step - 1)] += control_dt;
            }
            if step == 3 && sic_distance_m.is_none() {
                sic_distance_m = Some(pose.distance_to_origin_m());
            }
            match out.hold {
                Some(reason) => {
                    held_s += control_dt;
                    last_hold = Some(reason);
                }
                None => held_s = 0.0,
            }
            if sim.record {
                trajectory.push(Sample {
                    t_s: t,
                    pose,
                    phase: out.phase,
                    command,
                    applied,
                    epipoles_true: epipoles::by_projection(&pose, cam.focal_length_m).ok(),
                    epipoles_used: out.epipoles,
                    d_m2: latest_d_m2,
                    d_hat_m: out.d_hat_m,
                    hold: out.hold,
                });
            }
            if out.phase == Phase::Done {
                outcome = Outcome::Converged;
                end_time_s = t;
                break;
            }
            if held_s > sim.max_hold_s && held_s > 0.0 && k > 0 {
                outcome = if features_lost || last_hold == Some(HoldReason::NoMeasurement) {
                    Outcome::FeaturesLost
                } else {
                    Outcome::Held
                };
                end_time_s = t;
                break;
            }
        }
        applied = actuator.step(command, dt);
        path_m += applied.v_m_s.abs() * dt;
        pose = vs_geometry::unicycle::step(&pose, applied.v_m_s, applied.omega_rad_s, dt);
    }
    // Let the drive come to rest under the zero command, so the final pose is where
    // the robot actually stops.
    for _ in 0..(2.0 / dt) as u64 {
        applied = actuator.step(Twist::ZERO, dt);
        if applied == Twist::ZERO {
            break;
        }
        path_m += applied.v_m_s.abs() * dt;
        pose = vs_geometry::unicycle::step(&pose, applied.v_m_s, applied.omega_rad_s, dt);
    }

    let summary = RunSummary {
        strategy: scenario.control.strategy,
        initial: [initial.x_m, initial.y_m, initial.theta_rad],
        r#final: [pose.x_m, pose.y_m, pose.theta_rad],
        time_s: end_time_s,
        converged: outcome == Outcome::Converged,
        outcome,
        position_error_m: pose.distance_to_origin_m(),
        heading_error_rad: wrap_angle(pose.theta_rad - DESIRED_POSE.theta_rad).abs(),
        path_length_m: path_m,
        min_fov_margin_deg: min_margin_deg,
        step_durations_s: step_durations,
        sic_distance_m,
    };
    Ok(RunResult {
        summary,
        trajectory,
        frames,
    })
}
