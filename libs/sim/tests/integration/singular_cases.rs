//! Each singular configuration of the paper is handled without NaN and without a
//! command beyond the robot's limits.

use std::f64::consts::PI;
use vs_geometry::Pose2;
use vs_laws::{Phase, Strategy};
use vs_sim::{simulate, RunResult, Scenario};

fn run(strategy: Strategy, start: Pose2, tweak: impl FnOnce(&mut Scenario)) -> RunResult {
    let mut sc = Scenario::paper(strategy).unwrap();
    sc.sim.enforce_fov = false;
    sc.sim.max_time_s = 200.0;
    tweak(&mut sc);
    simulate(&sc, start).unwrap()
}

fn assert_safe(r: &RunResult, sc_limits: (f64, f64)) {
    for s in &r.trajectory {
        assert!(
            s.command.is_finite(),
            "non-finite command at t = {}: {:?}",
            s.t_s,
            s.command
        );
        // Limits plus the dead-zone pre-compensation.
        assert!(
            s.command.v_m_s.abs() <= sc_limits.0 + 0.01
                && s.command.omega_rad_s.abs() <= sc_limits.1 + 0.02,
            "{:?}",
            s.command
        );
        assert!(s.d_hat_m.is_finite() && s.d_hat_m > 0.0);
    }
}

fn limits() -> (f64, f64) {
    let c = vs_laws::ControlConfig::default().limits;
    (c.v_max_m_s, c.omega_max_rad_s)
}

#[test]
fn y_zero_is_left_by_the_homography_rotation_and_a_forward_advance() {
    // e_du is at infinity on y = 0 (Remark 1).
    let r = run(Strategy::ThreeStep, Pose2::new(1.0, 0.0, 0.4 * PI), |_| {});
    assert_safe(&r, limits());
    let phases: Vec<Phase> = r.trajectory.iter().map(|s| s.phase).collect();
    assert!(
        phases.contains(&Phase::OrientHomography) && phases.contains(&Phase::Advance),
        "{:?}",
        r.summary
    );
    assert!(
        r.summary.converged && r.summary.position_error_m < 0.01,
        "{:?}",
        r.summary
    );
}

#[test]
fn the_papers_r_o3_on_the_step_one_singularity_converges() {
    // r_o3 = (1, 1, 3pi/4) lies on phi - theta = -pi/2: e_au is at infinity.
    let r = run(Strategy::ThreeStep, Pose2::new(1.0, 1.0, 0.75 * PI), |_| {});
    assert_safe(&r, limits());
    assert_eq!(r.trajectory[1].phase, Phase::OrientHomography);
    assert!(
        r.summary.converged && r.summary.position_error_m < 0.01,
        "{:?}",
        r.summary
    );
}

#[test]
fn a_zero_current_epipole_at_the_start_of_step_two_triggers_the_preliminary_manoeuvre() {
    // The baseline starts step 2 directly; theta = phi makes e_au = 0 (Remark 3(i)).
    let start = Pose2::new(1.0, 3.0, 3f64.atan2(1.0));
    let r = run(Strategy::Baseline, start, |_| {});
    assert_safe(&r, limits());
    assert_eq!(r.trajectory[1].phase, Phase::Preliminary);
    assert!(r.trajectory.iter().any(|s| s.phase == Phase::ZeroEpipoles));
}

#[test]
fn a_robot_already_on_the_axis_skips_straight_to_the_pure_rotation() {
    // x = 0: after step 1, e_au = e_du = 0; eq. (30) would divide by zero.
    let r = run(Strategy::ThreeStep, Pose2::new(0.0, 3.0, 0.4 * PI), |_| {});
    assert_safe(&r, limits());
    assert!(!r.trajectory.iter().any(|s| s.phase == Phase::ZeroEpipoles));
    assert!(
        r.summary.converged && r.summary.position_error_m < 0.01,
        "{:?}",
        r.summary
    );
}

#[test]
fn an_initial_distance_estimate_below_the_true_distance_stays_safe() {
    // Remark 4(3) asks for d_hat0 > d0; the paper itself uses 3 m from d0 = 4.47 m.
    for d_hat0 in [3.0, 0.5] {
        let r = run(Strategy::ThreeStep, Pose2::new(2.0, 4.0, 0.7 * PI), |sc| {
            sc.control.step2.d_hat0_m = d_hat0
        });
        assert_safe(&r, limits());
    }
}

#[test]
fn inconsistent_timing_is_rejected_with_the_reason() {
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    sc.sim.control_dt_s = 0.0033;
    let err = vs_sim::simulate(&sc, Pose2::new(2.0, 1.0, 1.0))
        .unwrap_err()
        .to_string();
    assert!(err.contains("whole multiple"), "{err}");
    sc.sim.control_dt_s = f64::NAN;
    assert!(vs_sim::simulate(&sc, Pose2::new(2.0, 1.0, 1.0)).is_err());
    let sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    assert!(vs_sim::simulate(&sc, Pose2::new(f64::NAN, 1.0, 1.0)).is_err());
}
