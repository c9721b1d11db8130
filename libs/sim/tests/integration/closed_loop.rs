//! Closed-loop properties along simulated trajectories: the error dynamics the paper
//! derives, the accuracy of Table 1, the shape of Table 2, and the singular cases.

use vs_geometry::Pose2;
use vs_laws::laws::signed_power;
use vs_laws::{Phase, Strategy};
use vs_sim::{simulate, RunResult, Scenario, TABLE1_STARTS};

/// A scenario whose loop is as close to continuous time as the simulator gets: camera,
/// control and physics at 1 kHz, no limits, no dead zone, no braking, no filtering,
/// so that the paper's error equations can be checked along the trajectory.
fn continuous(strategy: Strategy) -> Scenario {
    let mut sc = Scenario::paper(strategy).unwrap();
    sc.sim.camera_dt_s = 1e-3;
    sc.sim.control_dt_s = 1e-3;
    sc.sim.enforce_fov = false;
    let l = &mut sc.control.limits;
    l.v_max_m_s = 1e3;
    l.omega_max_rad_s = 1e3;
    l.accel_max_m_s2 = 1e9;
    l.angular_accel_max_rad_s2 = 1e9;
    l.dead_zone_v_m_s = 0.0;
    l.dead_zone_omega_rad_s = 0.0;
    sc.actuator.v_max_m_s = 1e3;
    sc.actuator.omega_max_rad_s = 1e3;
    sc.actuator.accel_max_m_s2 = 1e9;
    sc.actuator.angular_accel_max_rad_s2 = 1e9;
    sc.actuator.dead_zone_v_m_s = 0.0;
    sc.actuator.dead_zone_omega_rad_s = 0.0;
    sc.control.step2.braking_fraction = 0.0;
    sc.control.measurement_gain = 1.0;
    sc.control.predict_epipoles = false;
    sc
}

fn paper_mode(strategy: Strategy) -> Scenario {
    let mut sc = Scenario::paper(strategy).unwrap();
    sc.sim.enforce_fov = false;
    sc.sim.max_time_s = 300.0;
    sc
}

/// Consecutive samples of one phase, with their true epipoles.
fn pairs(
    run: &RunResult,
    phase: Phase,
) -> impl Iterator<Item = (&vs_sim::Sample, &vs_sim::Sample)> {
    run.trajectory
        .windows(2)
        .filter(move |w| w[0].phase == phase && w[1].phase == phase && w[0].hold.is_none())
        .map(|w| (&w[0], &w[1]))
}

#[test]
fn step_one_error_decays_as_eq_10() {
    let sc = continuous(Strategy::ThreeStepPaperGains);
    let f = sc.control.focal_length_m;
    let g_x = sc.control.step1.g_x;
    let run = simulate(&sc, TABLE1_STARTS[1]).unwrap();
    let mut checked = 0;
    for (a, b) in pairs(&run, Phase::OrientEpipolar) {
        let (ea, eb) = (a.epipoles_true.unwrap(), b.epipoles_true.unwrap());
        let err = ea.e_du_m - ea.e_au_m;
        let rate = ((eb.e_du_m - eb.e_au_m) - err) / (b.t_s - a.t_s);
        // Eq. (11): g = g_x f / cos^2(phi - theta) = g_x (e_au^2 + f^2) / f.
        let g = g_x * (ea.e_au_m * ea.e_au_m + f * f) / f;
        assert!(
            (rate + g * err).abs() <= 0.02 * (g * err).abs() + 1e-9,
            "t = {}: rate {rate}, eq. 10 {}",
            a.t_s,
            -g * err
        );
        checked += 1;
    }
    assert!(checked > 100, "only {checked} step-1 samples");
}

#[test]
fn step_two_error_dynamics_follow_eqs_28_and_29() {
    let sc = continuous(Strategy::ThreeStepPaperGains);
    let f = sc.control.focal_length_m;
    let c = sc.control.step2;
    let alpha = c.beta / c.gamma;
    let run = simulate(&sc, TABLE1_STARTS[1]).unwrap();
    let mut checked = 0;
    for (a, b) in pairs(&run, Phase::ZeroEpipoles) {
        let (ea, eb) = (a.epipoles_true.unwrap(), b.epipoles_true.unwrap());
        let dt = b.t_s - a.t_s;
        let r = a.d_hat_m / a.pose.distance_to_origin_m();
        let sig = signed_power(ea.e_du_m, alpha, c.boundary_layer_m);
        let eq29 = -r * c.g_2 * sig;
        let eq28 = -c.g_1 * ea.e_au_m
            - (r - 1.0) * (ea.e_au_m.powi(2) + f * f) / (ea.e_du_m.powi(2) + f * f) * c.g_2 * sig;
        let rate_du = (eb.e_du_m - ea.e_du_m) / dt;
        let rate_au = (eb.e_au_m - ea.e_au_m) / dt;
        assert!(
            (rate_du - eq29).abs() <= 0.02 * eq29.abs() + 1e-6,
            "t = {}: de_du {rate_du}, eq. 29 {eq29}",
            a.t_s
        );
        assert!(
            (rate_au - eq28).abs() <= 0.02 * eq28.abs() + 1e-6,
            "t = {}: de_au {rate_au}, eq. 28 {eq28}",
            a.t_s
        );
        checked += 1;
    }
    assert!(checked > 100, "only {checked} step-2 samples");
}

#[test]
fn three_step_meets_the_table_1_accuracy_from_every_start_with_a_real_camera() {
    for (strategy, enforce_fov) in [
        (Strategy::ThreeStepPaperGains, false),
        (Strategy::ThreeStepPaperGains, true),
        (Strategy::ThreeStep, true),
    ] {
        let mut sc = paper_mode(strategy);
        sc.sim.record = false;
        sc.sim.enforce_fov = enforce_fov;
        for start in TABLE1_STARTS {
            let r = simulate(&sc, start).unwrap().summary;
            assert!(r.converged, "{start:?}: {r:?}");
            assert!(
                r.position_error_m <= 0.01,
                "{start:?}: {} m",
                r.position_error_m
            );
            assert!(
                r.heading_error_rad <= 0.3f64.to_radians(),
                "{start:?}: {} rad",
                r.heading_error_rad
            );
            assert!(
                r.min_fov_margin_deg > 0.0,
                "{start:?}: margin {}",
                r.min_fov_margin_deg
            );
        }
    }
}

#[test]
fn baseline_converges_only_from_the_start_facing_beyond_ninety_degrees() {
    let mut sc = paper_mode(Strategy::Baseline);
    sc.sim.record = false;
    let runs: Vec<_> = TABLE1_STARTS
        .iter()
        .map(|s| simulate(&sc, *s).unwrap().summary)
        .collect();
    assert!(
        runs[0].converged && runs[0].position_error_m < 0.02,
        "{:?}",
        runs[0]
    );
    for r in &runs[1..] {
        assert!(!r.converged && r.position_error_m > 1.0, "{r:?}");
    }
}

#[test]
fn halving_the_integration_step_changes_the_final_error_by_less_than_a_millimetre() {
    let mut coarse = Scenario::paper(Strategy::ThreeStep).unwrap();
    coarse.sim.record = false;
    let mut fine = coarse.clone();
    fine.sim.physics_dt_s = 0.5e-3;
    for start in TABLE1_STARTS {
        let a = simulate(&coarse, start).unwrap().summary;
        let b = simulate(&fine, start).unwrap().summary;
        let moved =
            ((a.r#final[0] - b.r#final[0]).powi(2) + (a.r#final[1] - b.r#final[1]).powi(2)).sqrt();
        assert!(
            moved < 1e-3,
            "{start:?}: final poses {:?} and {:?} differ by {moved} m",
            a.r#final,
            b.r#final
        );
    }
}

/// The tuned laws against the paper's times (Table 1) under the reproduction's
/// limits, exact features: at most 30, 15 and 13 s, 1 cm and 0.3 degrees, every
/// feature in view. Simulated time, deterministic: not a wall-clock measurement.
#[test]
fn the_tuned_three_step_reaches_the_goal_within_its_table_1_times() {
    assert_table_1_times(Strategy::ThreeStep, [30.0, 15.0, 13.0]);
}

/// Every Table 1 start converges within `limits_s`, 1 cm and 0.3 degrees, with every
/// feature in view.
fn assert_table_1_times(strategy: Strategy, limits_s: [f64; 3]) {
    let mut sc = paper_mode(strategy);
    sc.sim.record = false;
    sc.sim.enforce_fov = true;
    for (start, limit_s) in TABLE1_STARTS.into_iter().zip(limits_s) {
        let r = simulate(&sc, start).unwrap().summary;
        assert!(r.converged && r.time_s <= limit_s, "{start:?}: {r:?}");
        assert!(
            r.position_error_m <= 0.01 && r.heading_error_rad <= 0.3f64.to_radians(),
            "{r:?}"
        );
        assert!(r.min_fov_margin_deg > 0.0, "{r:?}");
        if strategy == Strategy::ThreeStepReverse {
            assert!(r.sic_distance_m.is_none_or(|d| d < 1.5), "{r:?}");
        }
    }
}

/// The reversing step 2 against the paper's own times (Table 1: 11.9, 12.2 and 9.7 s)
/// under the reproduction's limits, exact features, every feature in view, 1 cm and
/// 0.3 degrees. Simulated time.
#[test]
fn the_reversing_strategy_beats_the_papers_table_1_times() {
    assert_table_1_times(Strategy::ThreeStepReverse, [11.9, 12.2, 9.7]);
}

/// Table 2's start is `(1, 1, theta)` (every start in the paper's simulation section
/// is at `(1, 1)`): the SIC distance is within 5% of the paper's 4.1498 m for every
/// heading from 55 to 120 degrees, with the paper's gains and with the tuned laws
/// (which keep eq. 30's path: only the speed along it changes).
#[test]
fn three_step_sic_distance_is_the_papers_from_one_one_whatever_the_heading() {
    for strategy in [Strategy::ThreeStepPaperGains, Strategy::ThreeStep] {
        let mut sc = paper_mode(strategy);
        sc.sim.record = false;
        for i in 0..14 {
            let theta_deg = 120.0 - 5.0 * f64::from(i);
            let sic = simulate(&sc, Pose2::new(1.0, 1.0, theta_deg.to_radians()))
                .unwrap()
                .summary
                .sic_distance_m
                .unwrap();
            assert!(
                (sic / 4.1498 - 1.0).abs() <= 0.05,
                "{strategy} at {theta_deg} degrees: SIC {sic} m"
            );
        }
    }
}

#[test]
fn three_step_sic_distance_does_not_depend_on_the_initial_heading() {
    let mut sc = paper_mode(Strategy::ThreeStepPaperGains);
    sc.sim.record = false;
    let sic: Vec<f64> = (0..14)
        .map(|i| {
            simulate(
                &sc,
                Pose2::new(1.0, 4.0, (120.0 - 5.0 * f64::from(i)).to_radians()),
            )
            .unwrap()
            .summary
            .sic_distance_m
            .unwrap()
        })
        .collect();
    let (lo, hi) = sic.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| {
        (lo.min(d), hi.max(d))
    });
    assert!(hi / lo < 1.01, "SIC distances {sic:?}");
    let mut base = paper_mode(Strategy::Baseline);
    base.sim.record = false;
    let at = |deg: f64| {
        simulate(&base, Pose2::new(1.0, 4.0, deg.to_radians()))
            .unwrap()
            .summary
            .sic_distance_m
            .unwrap_or(f64::INFINITY)
    };
    assert!(
        at(85.0) > 1.2 * at(95.0),
        "baseline SIC should grow below 90 degrees"
    );
}

#[test]
fn runs_are_deterministic_for_a_seed() {
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    sc.sim.record = false;
    sc.sim.feature_noise_px = 0.5;
    sc.sim.epipole_noise_px = 0.5;
    sc.sim.seed = 42;
    let a = simulate(&sc, TABLE1_STARTS[0]).unwrap().summary;
    let b = simulate(&sc, TABLE1_STARTS[0]).unwrap().summary;
    assert_eq!(a, b);
    sc.sim.seed = 43;
    assert_ne!(a, simulate(&sc, TABLE1_STARTS[0]).unwrap().summary);
}
