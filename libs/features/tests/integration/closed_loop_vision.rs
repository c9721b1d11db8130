//! The simulator's closed loop with the epipoles, rotation and cheirality estimated
//! from noisy image points ([`vs_estimators::epipolar_measurement`]: the planar-motion
//! fundamental matrix, with the plane and pure-rotation cases detected), instead of
//! computed from the true pose.

use crate::sim_vision::{median_abs, EstimatedVision};
use vs_laws::Strategy;
use vs_sim::{deep_target_scene, simulate_with, Scenario, TABLE1_STARTS};

/// The vision issue's target: every Table 1 start within 2 cm and 0.5 degrees, with
/// 0.5 px of noise on the image points of the non-planar target. Measured (seeds 0-2):
/// 1.19, 1.37 and 0.69 cm, 0.12, 0.26 and 0.36 degrees. With the paper scene's ten
/// points alone the epipoles are too noisy for it (see [`deep_target_scene`]).
#[test]
fn table_1_starts_converge_on_epipoles_estimated_from_noisy_points() {
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    sc.scene = deep_target_scene(&sc.camera).unwrap();
    sc.sim.record = false;
    sc.sim.feature_noise_px = 0.5;
    for (i, start) in TABLE1_STARTS.iter().enumerate() {
        sc.sim.seed = i as u64;
        let mut vision = EstimatedVision::default();
        let r = simulate_with(&sc, *start, &mut vision).unwrap().summary;
        let (h_est, h_true) = vision.first_heading.unwrap();
        assert!(
            (h_est - h_true).abs() < 0.1,
            "heading sign or scale: estimated {h_est}, true {h_true}"
        );
        eprintln!(
            "{start:?}: position error {:.4} m, heading error {:.3} deg, FOV margin {:.1} deg, {:.1} s, models {:?}, median errors near the axis: e_au {:.2} px, e_du {:.2} px, heading {:.3} deg",
            r.position_error_m,
            r.heading_error_rad.to_degrees(),
            r.min_fov_margin_deg,
            r.time_s,
            vision.models,
            median_abs(vision.near_axis.iter().map(|e| e.e_au_px)),
            median_abs(vision.near_axis.iter().map(|e| e.e_du_px)),
            median_abs(vision.near_axis.iter().map(|e| e.heading_rad)).to_degrees(),
        );
        assert!(
            r.converged && r.min_fov_margin_deg >= 0.0,
            "{start:?}: {r:?}"
        );
        assert!(
            r.position_error_m <= 0.02 && r.heading_error_rad <= 0.5f64.to_radians(),
            "{start:?}: {r:?}"
        );
    }
}
