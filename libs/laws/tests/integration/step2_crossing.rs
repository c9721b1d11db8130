//! `step2.exit_on_crossing`: the epipole-zeroing phase ends when the sign of `e_du`
//! (median of three frames) has turned, however large the readings on either side;
//! without it, readings that jump across the axis keep the phase going.

use vs_geometry::FeatureError;
use vs_geometry::{epipoles, Pose2};
use vs_laws::{ControlConfig, Controller, Measurement, Phase};

const DT: f64 = 0.005;

fn measurement(pose: &Pose2, e_du_m: Option<f64>) -> Measurement {
    let mut e = epipoles::by_projection(pose, 0.04).unwrap();
    if let Some(v) = e_du_m {
        e.e_du_m = v;
    }
    Measurement {
        epipoles: Some(e),
        heading_error_rad: Some(pose.heading_error_rad()),
        features: Some(FeatureError {
            d_m2: 1e-4,
            desired_norm_sq_m2: 1e-2,
        }),
        feature_u_range_m: None,
        image_u_range_m: None,
    }
}

/// Feeds a frame every 33 ms for `frames` frames, ticking the controller between.
fn feed(c: &mut Controller, m: &Measurement, frames: usize) {
    for _ in 0..frames {
        c.on_measurement(*m);
        for _ in 0..7 {
            c.tick(DT);
        }
    }
}

/// Phase after frames reading 1.3 mm on the start's side, then two on the other.
fn phase_after_a_jump_across(exit_on_crossing: bool) -> Phase {
    let mut cfg = ControlConfig::default();
    cfg.step2.exit_on_crossing = exit_on_crossing;
    let mut c = Controller::new(cfg).unwrap();
    // Already facing the goal direction: step 1 ends at once, step 2 starts zeroing.
    let pose = Pose2::new(1.0, 3.0, std::f64::consts::FRAC_PI_2);
    let side = epipoles::by_projection(&pose, 0.04)
        .unwrap()
        .e_du_m
        .signum();
    feed(&mut c, &measurement(&pose, None), 30);
    assert_eq!(c.phase(), Phase::ZeroEpipoles);
    feed(&mut c, &measurement(&pose, Some(side * 1.3e-3)), 10);
    assert_eq!(c.phase(), Phase::ZeroEpipoles);
    feed(&mut c, &measurement(&pose, Some(-side * 1.3e-3)), 2);
    c.phase()
}

#[test]
fn a_turned_sign_ends_the_zeroing_however_large_the_readings() {
    assert_eq!(phase_after_a_jump_across(true), Phase::AlignRotation);
}

#[test]
fn without_the_crossing_rule_the_readings_keep_it_zeroing() {
    assert_eq!(phase_after_a_jump_across(false), Phase::ZeroEpipoles);
}
