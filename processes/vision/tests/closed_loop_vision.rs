//! The simulator's closed loop with the epipoles, rotation and cheirality estimated
//! from noisy image points through the planar-motion fundamental matrix, instead of
//! computed from the true pose.

use nalgebra::Point2;
use rand_chacha::ChaCha8Rng;
use vs_control::{Measurement, Strategy};
use vs_geometry::Epipoles;
use vs_sim::estimator::feature_error;
use vs_sim::{simulate_with, Estimator, Frame, NoMeasurement, Scenario, TABLE1_STARTS};
use vs_vision::planar_motion::{planar_pose, PlanarMotionSolver};
use vs_vision::robust::{estimate, Method};

/// Image 1 is the desired image, image 2 the current one: `X_cur = R X_des + t`.
struct PlanarVision {
    /// Heading errors seen (estimated, true), to check the sign convention.
    headings: Vec<(f64, f64)>,
}

impl Estimator for PlanarVision {
    fn estimate(
        &mut self,
        frame: &Frame<'_>,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Measurement, NoMeasurement> {
        let cam = frame.camera;
        let centred = |p: &[Point2<f64>]| {
            p.iter()
                .map(|q| Point2::new(q.x - cam.cx_px, q.y - cam.cy_px))
                .collect::<Vec<_>>()
        };
        let (x1, x2) = (centred(frame.desired_px), centred(frame.points_px));
        let features = feature_error(
            cam,
            frame.points_px,
            frame.desired_px,
            vs_control::FeatureNorm::Centred,
        );
        let method = Method::Ransac {
            threshold_px: 1.5,
            confidence: 0.999,
            max_iterations: 500,
        };
        let Some(fit) = estimate(&PlanarMotionSolver { x1: &x1, x2: &x2 }, method, 7) else {
            // No baseline (at the goal): step 3 needs only the features.
            return Ok(Measurement {
                epipoles: None,
                heading_error_rad: None,
                features,
            });
        };
        let Some((r, t)) = planar_pose(&fit.model, cam.fx_px, cam.fy_px, &x1, &x2) else {
            return Ok(Measurement {
                epipoles: None,
                heading_error_rad: None,
                features,
            });
        };
        let f = cam.focal_length_m;
        let current_in_desired = -(r.transpose() * t);
        let epipoles = (t.z.abs() > 1e-9 && current_in_desired.z.abs() > 1e-9).then(|| Epipoles {
            e_au_m: f * t.x / t.z,
            e_du_m: f * current_in_desired.x / current_in_desired.z,
            desired_centre_behind: t.z < 0.0,
        });
        // R = R_y(a): a robot turned left by delta sees the scene shifted right, a = delta.
        let heading = r[(0, 2)].atan2(r[(0, 0)]);
        self.headings
            .push((heading, frame.true_pose.heading_error_rad()));
        Ok(Measurement {
            epipoles,
            heading_error_rad: Some(heading),
            features,
        })
    }
}

/// Every Table 1 start converges with the features in view. Measured (seeds 0-2):
/// 3.9, 1.1 and 5.9 cm, 0.31, 0.59 and 0.86 degrees. The vision issue's target, 2 cm and
/// 0.5 degrees, is not met yet: the heading left by the noisier estimated `e_au` drifts
/// the robot sideways during step 3's straight drive. This test guards what is reached.
#[test]
fn table_1_starts_converge_on_epipoles_estimated_from_noisy_points() {
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    sc.sim.record = false;
    sc.sim.feature_noise_px = 0.5;
    for (i, start) in TABLE1_STARTS.iter().enumerate() {
        sc.sim.seed = i as u64;
        let mut est = PlanarVision { headings: vec![] };
        let r = simulate_with(&sc, *start, &mut est).unwrap().summary;
        let (h_est, h_true) = est.headings[0];
        assert!(
            (h_est - h_true).abs() < 0.1,
            "heading sign or scale: estimated {h_est}, true {h_true}"
        );
        eprintln!("{start:?}: position error {:.4} m, heading error {:.3} deg, FOV margin {:.1} deg, {:.1} s", r.position_error_m, r.heading_error_rad.to_degrees(), r.min_fov_margin_deg, r.time_s);
        assert!(
            r.converged && r.min_fov_margin_deg >= 0.0,
            "{start:?}: {r:?}"
        );
        assert!(
            r.position_error_m <= 0.07 && r.heading_error_rad <= 1f64.to_radians(),
            "{start:?}: {r:?}"
        );
    }
}
