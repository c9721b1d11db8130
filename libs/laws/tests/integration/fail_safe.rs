//! Every path that can move the robot fails safe: no measurement, a stale one, an
//! invalid one, a NaN, or a missing input for the current step all give zero velocity.

use std::f64::consts::PI;
use vs_geometry::{epipoles, Pose2};
use vs_geometry::{FeatureError, Twist};
use vs_laws::{ControlConfig, Controller, HoldReason, Measurement, Phase};

const DT: f64 = 0.005;

fn measurement(pose: &Pose2) -> Measurement {
    Measurement {
        epipoles: epipoles::by_projection(pose, 0.04).ok(),
        heading_error_rad: Some(pose.heading_error_rad()),
        features: Some(FeatureError {
            d_m2: 1e-4,
            desired_norm_sq_m2: 1e-2,
        }),
        feature_u_range_m: None,
        image_u_range_m: None,
    }
}

fn controller() -> Controller {
    Controller::new(ControlConfig::default()).unwrap()
}

#[test]
fn no_measurement_yet_means_no_motion() {
    let out = controller().tick(DT);
    assert_eq!(out.command, Twist::ZERO);
    assert_eq!(out.hold, Some(HoldReason::NoMeasurement));
}

#[test]
fn a_measurement_older_than_the_timeout_stops_the_robot() {
    let mut c = controller();
    c.on_measurement(measurement(&Pose2::new(2.0, 1.0, 0.3 * PI)));
    assert_ne!(c.tick(DT).command, Twist::ZERO);
    let mut out = c.tick(DT);
    for _ in 0..((0.2 / DT) as usize) {
        out = c.tick(DT);
    }
    assert_eq!(out.command, Twist::ZERO);
    assert_eq!(out.hold, Some(HoldReason::StaleMeasurement));
}

/// Regression (issue 16, defect 3): the process passed the nominal period to `tick`,
/// so after a freeze of a second the measurement it held counted as one tick old and
/// drove the robot for 140 ms. The age measured by the clock holds it at once,
/// however few ticks have run, and a fresh measurement moves it again.
#[test]
fn a_measurement_aged_by_the_clock_past_the_timeout_holds_on_the_first_tick() {
    let mut c = controller();
    let pose = Pose2::new(2.0, 1.0, 0.3 * PI);
    c.on_measurement(measurement(&pose));
    assert_ne!(c.tick_with_measurement_age(DT, 0.03).command, Twist::ZERO);
    let out = c.tick_with_measurement_age(DT, 1.049);
    assert_eq!(out.command, Twist::ZERO);
    assert_eq!(out.hold, Some(HoldReason::StaleMeasurement));
    // No stamp, or one from another clock: never fresh.
    for age in [f64::INFINITY, f64::NAN, -0.01] {
        assert_eq!(
            c.tick_with_measurement_age(DT, age).hold,
            Some(HoldReason::StaleMeasurement)
        );
    }
    c.on_measurement(measurement(&pose));
    assert_ne!(c.tick_with_measurement_age(DT, 0.02).command, Twist::ZERO);
    assert_eq!(vs_laws::measurement_age_s(0, 5), f64::INFINITY);
    assert_eq!(vs_laws::measurement_age_s(6, 5), f64::INFINITY);
    assert_eq!(
        vs_laws::measurement_age_s(1_000_000_000, 1_250_000_000),
        0.25
    );
}

/// A drive that reports a board fault: control holds, whatever the measurements say.
#[test]
fn a_hold_for_a_drive_fault_is_a_zero_command_with_its_reason() {
    let mut c = controller();
    c.on_measurement(measurement(&Pose2::new(2.0, 1.0, 0.3 * PI)));
    assert_ne!(c.tick_with_measurement_age(DT, 0.01).command, Twist::ZERO);
    let out = c.hold_for(HoldReason::DriveFault);
    assert_eq!(
        (out.command, out.hold),
        (Twist::ZERO, Some(HoldReason::DriveFault))
    );
}

#[test]
fn an_invalid_frame_stops_the_robot_until_a_valid_one_arrives() {
    let mut c = controller();
    let pose = Pose2::new(2.0, 1.0, 0.3 * PI);
    c.on_measurement(measurement(&pose));
    assert_ne!(c.tick(DT).command, Twist::ZERO);
    c.on_invalid_measurement();
    assert_eq!(c.tick(DT).command, Twist::ZERO);
    c.on_measurement(measurement(&pose));
    assert_ne!(c.tick(DT).command, Twist::ZERO);
}

#[test]
fn nan_in_any_input_stops_the_robot() {
    let pose = Pose2::new(2.0, 1.0, 0.3 * PI);
    let mut bad = [measurement(&pose), measurement(&pose), measurement(&pose)];
    bad[0].epipoles.as_mut().unwrap().e_au_m = f64::NAN;
    bad[1].heading_error_rad = Some(f64::INFINITY);
    bad[2].features.as_mut().unwrap().d_m2 = f64::NAN;
    for m in bad {
        let mut c = controller();
        c.on_measurement(measurement(&pose));
        c.tick(DT);
        c.on_measurement(m);
        assert_eq!(c.tick(DT).command, Twist::ZERO);
    }
    let mut c = controller();
    c.on_measurement(measurement(&pose));
    assert_eq!(c.tick(f64::NAN).hold, Some(HoldReason::NonFinite));
}

#[test]
fn facing_away_does_not_settle_where_the_epipole_difference_vanishes() {
    // At theta = -pi/2 eq. (7)'s error e_du - e_au is zero; the homography rotation of
    // Remark 1 must take over and turn the robot round.
    let pose = Pose2::new(1.0, 3.0, -PI / 2.0);
    let e = epipoles::by_projection(&pose, 0.04).unwrap();
    assert!((e.e_du_m - e.e_au_m).abs() < 1e-12 && !e.desired_centre_behind);
    let mut c = controller();
    c.on_measurement(measurement(&pose));
    let out = c.tick(DT);
    assert_eq!(out.phase, Phase::OrientHomography);
    assert!(out.command.omega_rad_s.abs() > 0.0 && out.command.v_m_s == 0.0);
}

#[test]
fn a_missing_rotation_where_the_epipoles_are_undefined_holds_the_robot() {
    let mut c = controller();
    c.on_measurement(Measurement {
        epipoles: None,
        heading_error_rad: None,
        features: None,
        feature_u_range_m: None,
        image_u_range_m: None,
    });
    let out = c.tick(DT);
    assert_eq!(
        (out.command, out.hold),
        (Twist::ZERO, Some(HoldReason::MissingEpipoles))
    );
}

#[test]
fn commands_respect_the_limits_even_when_a_law_asks_for_more() {
    let cfg = ControlConfig::default();
    let mut c = Controller::new(cfg).unwrap();
    // e_du - e_au is large: eq. (7) asks for far more than omega_max.
    let pose = Pose2::new(2.0, 0.3, 0.05 * PI);
    for _ in 0..2000 {
        c.on_measurement(measurement(&pose));
        let out = c.tick(DT);
        assert!(out.intended.omega_rad_s.abs() <= cfg.limits.omega_max_rad_s + 1e-12);
        assert!(out.intended.v_m_s.abs() <= cfg.limits.v_max_m_s + 1e-12);
    }
}

#[test]
fn an_invalid_config_is_rejected_with_the_key() {
    let cfg = ControlConfig {
        measurement_gain: 0.0,
        ..ControlConfig::default()
    };
    assert_eq!(Controller::new(cfg).unwrap_err().key, "measurement_gain");
}
