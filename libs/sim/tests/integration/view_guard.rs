//! Step 2's view guard (`vs_laws::view_guard`) against the starts where eq. (30)
//! lost the target: with a 120-degree camera enforced, the tuned three-step now
//! converges with every feature in view; with the guard off, the same starts lose a
//! feature in step 2.

use vs_geometry::Pose2;
use vs_laws::view_guard::ViewGuardConfig;
use vs_laws::Strategy;
use vs_sim::{simulate, Outcome, Scenario};

/// `configs/sim.toml`'s board, 14 m ahead of the goal.
fn board_scenario() -> Scenario {
    let mut sc = Scenario::paper(Strategy::ThreeStep).expect("default scene");
    sc.scene = vs_sim::default_board_scene();
    sc
}

/// (scenario, start): the noisy sweep's two three-step failures (`vservo sweep --runs
/// 1000 --seed 1`, paper scene) and the 30-minute soak's two (the board).
fn corner_starts() -> Vec<(&'static str, Scenario, Pose2)> {
    let paper = Scenario::paper(Strategy::ThreeStep).expect("default scene");
    vec![
        (
            "paper scene",
            paper.clone(),
            Pose2::new(2.492, 0.911, 90.3f64.to_radians()),
        ),
        (
            "paper scene",
            paper,
            Pose2::new(2.441, 0.545, 102.7f64.to_radians()),
        ),
        (
            "board",
            board_scenario(),
            Pose2::new(-2.46, 0.66, 52.7f64.to_radians()),
        ),
        (
            "board",
            board_scenario(),
            Pose2::new(2.50, 1.18, 71.5f64.to_radians()),
        ),
    ]
}

#[test]
fn the_guard_keeps_every_feature_in_view_from_the_corner_starts() {
    for (scene, sc, start) in corner_starts() {
        assert!(sc.sim.enforce_fov, "the test needs a real camera");
        let run = simulate(&sc, start).expect("run");
        let s = &run.summary;
        assert_eq!(
            s.outcome,
            Outcome::Converged,
            "{scene} from {start:?}: {s:?}"
        );
        assert!(s.position_error_m < 0.01, "{scene} from {start:?}: {s:?}");
        assert!(s.min_fov_margin_deg > 0.0, "{scene} from {start:?}: {s:?}");
    }
}

#[test]
fn without_the_guard_the_same_starts_lose_a_feature_in_step_two() {
    for (scene, mut sc, start) in corner_starts() {
        sc.control.step2.view_guard = ViewGuardConfig::OFF;
        let run = simulate(&sc, start).expect("run");
        assert_eq!(
            run.summary.outcome,
            Outcome::FeaturesLost,
            "{scene} from {start:?}: {:?}",
            run.summary
        );
    }
}
