//! The controller's measurement from matched points of a non-planar target (markers,
//! ORB matches, the simulator's scene points): the fundamental-matrix path, with the
//! degenerate configurations detected and handled.
//!
//! Image 1 is the desired image, image 2 the current one, `X_cur = R X_des + t`.
//! 1. The planar-motion `F` ([`crate::planar_motion`]): RANSAC on its 3-point minimal
//!    solver, the pose with cheirality by triangulation, then the two-parameter
//!    refinement of [`crate::planar_motion_refine`]. A robust homography is fitted beside it.
//! 2. If the homography explains the points as well as their noise allows
//!    ([`EpipolarConfig::max_homography_excess`]), `F` is undetermined: the points are
//!    planar (the 8-point design matrix has rank 6) or there is no baseline. A plane
//!    and a pure rotation satisfy a whole family of `F`, so `F`'s residuals still
//!    measure the noise, which is what the homography's are compared with. A fixed
//!    pixel threshold instead (1.5 px) also caught the non-planar target at low
//!    parallax, and the decomposition's epipoles sent one closed-loop run 2.8 m off.
//!    - Between the homography and a pure rotation, Torr's GRIC decides (both map
//!      points to points; the rotation has 3 parameters, the homography 8). The pure
//!      rotation is Remark 1's case: `R`, no epipoles.
//!    - Otherwise the homography's decomposition, the solution whose plane normal is
//!      nearest the previous frame's (or [`EpipolarConfig::normal_prior`]).
//!
//! The epipoles come from the pose, so which side the other camera lies on
//! (`desired_centre_behind`) is cheirality, not the epipoles' signs.

use crate::homography::{
    decompose, refine as refine_homography, transfer_error_sq, HomographySolver,
};
use crate::no_measurement::NoMeasurement;
use crate::planar_motion::{planar_pose, PlanarMotionSolver};
use crate::planar_motion_refine::{angles_of, pose_of, refine_planar_angles};
use crate::plane_pose::choose_by_normal;
use crate::pure_rotation::rotation_only_fit;
use crate::robust::{estimate, gric, inliers_of as inliers, Method};
use nalgebra::{Matrix3, Point2, Vector3};
use serde::{Deserialize, Serialize};

/// Which model the measurement came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EpipolarModel {
    /// The planar-motion fundamental matrix (non-planar points, a baseline).
    Fundamental,
    /// A homography's decomposition (the points are planar).
    Homography,
    /// A pure rotation: no measurable baseline.
    PureRotation,
}

/// Tuning of [`EpipolarMeasurer`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpipolarConfig {
    /// Metric focal distance of the controller's image plane, metres. Default 0.04.
    pub focal_length_m: f64,
    /// RANSAC inlier threshold on `F`'s Sampson distance, pixels. Default 1.5: three
    /// standard deviations of 0.5 px noise.
    pub ransac_threshold_px: f64,
    /// RANSAC inlier threshold on the homography's transfer error, pixels. Default 3:
    /// the transfer error carries both images' noise in two dimensions, about twice
    /// the Sampson distance (with 1.5 px, a pure rotation under 0.5 px noise kept only
    /// 16-26 of 30 points).
    pub homography_threshold_px: f64,
    /// The points are degenerate for `F` (a plane, or no baseline) when the
    /// homography's mean squared residual in the joint image space is at most this
    /// many times the noise variance that `F`'s residuals give (and it keeps 90% of
    /// `F`'s inliers). Default 1.5: the ratio is 1 +- 0.2 for 30 points without
    /// parallax, and exceeds 1.5 once the parallax the homography cannot follow
    /// reaches the noise.
    pub max_homography_excess: f64,
    /// Floor of the noise estimate that scales GRIC's residuals, pixels. Default 0.05:
    /// below the sub-pixel accuracy of any detector here, so it only matters for
    /// noise-free synthetic points.
    pub min_noise_px: f64,
    /// Plane normal in the desired camera's frame, pointing away from it, used to pick
    /// the homography's decomposition before a previous one exists. Default
    /// `(0, 0, 1)`: a plane facing the camera.
    pub normal_prior: [f64; 3],
    /// RANSAC iteration cap. Default 500.
    pub max_iterations: usize,
    /// The frame is a pure rotation of the desired view (no measurable baseline,
    /// Remark 1) when one rotation maps every point to within this RMS, pixels.
    /// Default 0.5: the rendered markers' corners carry 0.2-0.3 px of bias that
    /// differs between views, which `F` fits (an arbitrary translation direction)
    /// better than a rotation, so the model comparison alone missed frames at the
    /// goal; 5 cm of forward motion moves corners 100 px off-centre by 0.4 px at 12 m.
    pub pure_rotation_rms_px: f64,
}

impl Default for EpipolarConfig {
    fn default() -> Self {
        Self {
            focal_length_m: 0.04,
            ransac_threshold_px: 1.5,
            homography_threshold_px: 3.0,
            max_homography_excess: 1.5,
            min_noise_px: 0.05,
            normal_prior: [0.0, 0.0, 1.0],
            max_iterations: 500,
            pure_rotation_rms_px: 0.5,
        }
    }
}

/// One measurement from matched points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpipolarMeasurement {
    /// Which model gave it.
    pub model: EpipolarModel,
    /// `e_au`, metres on the metric image plane; `None` at infinity or without
    /// baseline.
    pub e_au_m: Option<f64>,
    /// `e_du`, metres.
    pub e_du_m: Option<f64>,
    /// Cheirality: the desired camera centre lies behind the current camera.
    pub desired_centre_behind: bool,
    /// Rotation from the desired to the current camera frame.
    pub rotation: Matrix3<f64>,
    /// Yaw of the current camera relative to the desired one, radians (Remark 1).
    pub heading_error_rad: f64,
    /// Correspondences consistent with the model.
    pub inliers: usize,
    /// Which correspondences those are, in the order given.
    pub inlier_mask: Vec<bool>,
    /// RMS residual over the inliers, pixels: Sampson distance for `F`, transfer error
    /// for the homography, reprojection error for the pure rotation.
    pub rms_px: f64,
}

/// Measures matched points against the desired image, keeping the previous plane
/// normal across frames.
#[derive(Debug, Clone)]
pub struct EpipolarMeasurer {
    k: Matrix3<f64>,
    cfg: EpipolarConfig,
    previous_normal: Option<Vector3<f64>>,
}

impl EpipolarMeasurer {
    /// A measurer for a camera with intrinsics `k` (pixels, zero skew: the planar-motion
    /// `F` is written in centred pixels).
    pub fn new(k: Matrix3<f64>, cfg: EpipolarConfig) -> Self {
        Self {
            k,
            cfg,
            previous_normal: None,
        }
    }

    /// Measures `current` (image 2) against `desired` (image 1): undistorted pixels,
    /// matched by index.
    pub fn measure(
        &mut self,
        desired: &[Point2<f64>],
        current: &[Point2<f64>],
    ) -> Result<EpipolarMeasurement, NoMeasurement> {
        if desired.len() != current.len() {
            return Err(NoMeasurement::BadFrame(format!(
                "{} desired points against {} current ones",
                desired.len(),
                current.len()
            )));
        }
        let finite = |p: &Point2<f64>| p.x.is_finite() && p.y.is_finite();
        if desired.iter().chain(current).any(|p| !finite(p)) {
            return Err(NoMeasurement::BadFrame("non-finite point".into()));
        }
        if desired.len() < 8 {
            return Err(NoMeasurement::TooFewMatches(desired.len()));
        }
        // No baseline: one rotation explains the points.
        if let Some((r, rms_px)) = rotation_only_fit(&self.k, desired, current) {
            if rms_px <= self.cfg.pure_rotation_rms_px {
                return Ok(pure_rotation(r, vec![true; desired.len()], rms_px));
            }
        }
        let method = Method::Ransac {
            threshold_px: self.cfg.ransac_threshold_px,
            confidence: 0.999,
            max_iterations: self.cfg.max_iterations,
        };
        let (cx, cy) = (self.k[(0, 2)], self.k[(1, 2)]);
        let centre = |p: &[Point2<f64>]| -> Vec<Point2<f64>> {
            p.iter().map(|q| Point2::new(q.x - cx, q.y - cy)).collect()
        };
        let (c1, c2) = (centre(desired), centre(current));
        let f_fit = estimate(&PlanarMotionSolver { x1: &c1, x2: &c2 }, method, 7);
        let h_method = Method::Ransac {
            threshold_px: self.cfg.homography_threshold_px,
            confidence: 0.999,
            max_iterations: self.cfg.max_iterations,
        };
        let h_fit = estimate(
            &HomographySolver {
                x1: desired,
                x2: current,
            },
            h_method,
            1,
        );
        let (fx, fy) = (self.k[(0, 0)], self.k[(1, 1)]);
        let fundamental = f_fit.as_ref().and_then(|f| {
            let (r, t) = planar_pose(&f.model, fx, fy, &c1, &c2)?;
            let (in1, in2) = inliers(&c1, &c2, &f.inliers);
            refine_planar_angles(angles_of(&r, &t), fx, fy, &in1, &in2)
        });
        // Degenerate for F (a plane, or no baseline) when one homography explains the
        // points as well as their noise allows: its mean squared distance in the joint
        // image space, over twice F's (a 2-dimensional residual against F's one), is
        // near 1 there and grows with the parallax the homography cannot follow.
        let h_excess = match (&h_fit, fundamental) {
            (Some(h), Some(f)) => {
                let sigma_sq = f.rms_px.max(self.cfg.min_noise_px).powi(2);
                // The solver's residual is half the symmetric transfer error (about
                // 4 sigma^2); the joint-space distance is half of that.
                (h.rms_px * h.rms_px / 2.0) / (2.0 * sigma_sq)
            }
            _ => f64::INFINITY,
        };
        if let (Some(fit), Some(f)) = (fundamental, &f_fit) {
            let h_keeps_points = h_fit
                .as_ref()
                .is_some_and(|h| 10 * h.inlier_count >= 9 * f.inlier_count);
            if !(h_excess <= self.cfg.max_homography_excess && h_keeps_points) {
                let (r, t) = pose_of(fit.a_rad, fit.psi_rad);
                return Ok(self.measurement_of_pose(
                    EpipolarModel::Fundamental,
                    r,
                    t,
                    f.inliers.clone(),
                    fit.rms_px,
                ));
            }
        }
        // F leaves the translation undetermined: a plane, or no baseline.
        let h = h_fit.ok_or_else(|| {
            NoMeasurement::Degenerate("translation undetermined and no homography".into())
        })?;
        let (in1, in2) = inliers(desired, current, &h.inliers);
        let h_px = refine_homography(&h.model.h, &in1, &in2);
        let h_inv = h_px
            .try_inverse()
            .ok_or_else(|| NoMeasurement::Degenerate("singular homography".into()))?;
        let rotation = rotation_only_fit(&self.k, &in1, &in2);
        // The pure-rotation test above, again on the homography's inliers: descriptor
        // mismatches (natural features) raise the RMS over all points past the
        // threshold where the views show no baseline, and the homography's
        // decomposition then finds no physically valid solution (measured: 1.7 cm from
        // the goal on configs/sim-natural-facades.toml, most frames `Degenerate`, and
        // step 3 never ended).
        if let Some((r, rms_px)) = rotation {
            if rms_px <= self.cfg.pure_rotation_rms_px {
                return Ok(pure_rotation(r, h.inliers.clone(), rms_px));
            }
        }
        // The noise, from F's residuals where F fits (a plane and a pure rotation satisfy
        // every F of the family); else from the homography's transfer error, which
        // carries both images' noise (about 2 sigma).
        let sigma_px = fundamental
            .map_or(h.rms_px / 2.0, |f| f.rms_px)
            .max(self.cfg.min_noise_px);
        let n = desired.len();
        // Squared distances to each model's variety in the joint image space, px^2.
        let gric_h = gric(
            desired
                .iter()
                .zip(current)
                .map(|(p, q)| 0.25 * transfer_error_sq(&h_px, &h_inv, p, q)),
            sigma_px,
            n,
            2,
            8,
        );
        if let Some((r, rms_px)) = rotation {
            let k_inv = self.k.try_inverse().unwrap_or_else(Matrix3::identity);
            let h_rot = self.k * r * k_inv;
            let gric_r = gric(
                desired.iter().zip(current).map(|(p, q)| {
                    let v = h_rot * Vector3::new(p.x, p.y, 1.0);
                    0.5 * (Point2::new(v.x / v.z, v.y / v.z) - q).norm_squared()
                }),
                sigma_px,
                n,
                2,
                3,
            );
            if gric_r <= gric_h {
                return Ok(pure_rotation(r, h.inliers.clone(), rms_px));
            }
        }
        self.homography_path(&h_px, &in1, h.inliers.clone(), h.rms_px)
    }

    fn homography_path(
        &mut self,
        h: &Matrix3<f64>,
        in1: &[Point2<f64>],
        inlier_mask: Vec<bool>,
        rms_px: f64,
    ) -> Result<EpipolarMeasurement, NoMeasurement> {
        let prior = self
            .previous_normal
            .unwrap_or_else(|| Vector3::from(self.cfg.normal_prior));
        let motion = choose_by_normal(&decompose(h, &self.k, &self.k, in1), &prior)
            .ok_or_else(|| NoMeasurement::Degenerate("no physically valid decomposition".into()))?;
        self.previous_normal = Some(motion.n);
        Ok(self.measurement_of_pose(
            EpipolarModel::Homography,
            motion.r,
            motion.t_over_d,
            inlier_mask,
            rms_px,
        ))
    }

    fn measurement_of_pose(
        &self,
        model: EpipolarModel,
        r: Matrix3<f64>,
        t: Vector3<f64>,
        inlier_mask: Vec<bool>,
        rms_px: f64,
    ) -> EpipolarMeasurement {
        let f = self.cfg.focal_length_m;
        let project = |v: &Vector3<f64>| {
            (v.norm() > 1e-12 && v.z.abs() > 1e-9 * v.norm()).then(|| f * v.x / v.z)
        };
        let current_in_desired = -(r.transpose() * t);
        EpipolarMeasurement {
            model,
            e_au_m: project(&t),
            e_du_m: project(&current_in_desired),
            desired_centre_behind: t.z < 0.0,
            rotation: r,
            heading_error_rad: yaw_rad(&r),
            inliers: inlier_mask.iter().filter(|k| **k).count(),
            inlier_mask,
            rms_px,
        }
    }
}

/// Yaw of a rotation about the camera's vertical axis, radians (Remark 1).
fn yaw_rad(r: &Matrix3<f64>) -> f64 {
    r[(0, 2)].atan2(r[(0, 0)])
}

/// Remark 1's case: a rotation, no baseline, no epipoles.
fn pure_rotation(r: Matrix3<f64>, inlier_mask: Vec<bool>, rms_px: f64) -> EpipolarMeasurement {
    EpipolarMeasurement {
        model: EpipolarModel::PureRotation,
        e_au_m: None,
        e_du_m: None,
        desired_centre_behind: false,
        rotation: r,
        heading_error_rad: yaw_rad(&r),
        inliers: inlier_mask.iter().filter(|k| **k).count(),
        inlier_mask,
        rms_px,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar_motion_refine::pose_of;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    const K: Matrix3<f64> = Matrix3::new(185.0, 0.0, 320.0, 0.0, 185.0, 240.0, 0.0, 0.0, 1.0);

    /// Views of `points` from the desired camera and from one at `R_y(a)`, `t(psi)`
    /// scaled by `baseline_m`, with noise.
    fn views(
        points: &[Vector3<f64>],
        a: f64,
        psi: f64,
        baseline_m: f64,
        noise_px: f64,
        seed: u64,
    ) -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
        let (r, t) = pose_of(a, psi);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise_px.max(1e-300)).unwrap();
        let mut px = |p: Vector3<f64>| {
            let q = K * p;
            let j = if noise_px > 0.0 {
                (n.sample(&mut rng), n.sample(&mut rng))
            } else {
                (0.0, 0.0)
            };
            Point2::new(q.x / q.z + j.0, q.y / q.z + j.1)
        };
        let x1 = points.iter().map(|p| px(*p)).collect();
        let x2 = points.iter().map(|p| px(r * p + t * baseline_m)).collect();
        (x1, x2)
    }

    fn cloud(seed: u64, planar: bool) -> Vec<Vector3<f64>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..30)
            .map(|_| {
                let (x, y) = (rng.random_range(-2.0..2.0), rng.random_range(-1.5..1.5));
                let z = if planar {
                    6.0 + 0.3 * x
                } else {
                    rng.random_range(4.0..12.0)
                };
                Vector3::new(x, y, z)
            })
            .collect()
    }

    #[test]
    fn a_point_cloud_with_a_baseline_takes_the_fundamental_path() {
        let (a, psi) = (0.15, -0.4);
        let (r, t) = pose_of(a, psi);
        let c = -(r.transpose() * t);
        let (e_au, e_du) = (0.04 * t.x / t.z, 0.04 * c.x / c.z);
        let mut m = EpipolarMeasurer::new(K, EpipolarConfig::default());
        let (x1, x2) = views(&cloud(1, false), a, psi, 1.0, 0.0, 2);
        let out = m.measure(&x1, &x2).unwrap();
        assert_eq!(out.model, EpipolarModel::Fundamental);
        assert!((out.heading_error_rad - a).abs() < 1e-9, "{out:?}");
        assert!(
            (out.e_au_m.unwrap() - e_au).abs() < 1e-9,
            "{out:?} against {e_au}"
        );
        assert!(
            (out.e_du_m.unwrap() - e_du).abs() < 1e-9,
            "{out:?} against {e_du}"
        );
        assert!(!out.desired_centre_behind);
        // With 0.5 px of noise on a 185 px lens, rotation and sideways translation
        // trade against each other: measured over four seeds, up to 0.017 rad of
        // heading and 3.7e-3 m (17 px) of e_au, errors of the same sign.
        let (x1, x2) = views(&cloud(1, false), a, psi, 1.0, 0.5, 2);
        let out = m.measure(&x1, &x2).unwrap();
        assert_eq!(out.model, EpipolarModel::Fundamental);
        assert!((out.heading_error_rad - a).abs() < 0.03, "{out:?}");
        assert!(
            (out.e_au_m.unwrap() - e_au).abs() < 6e-3,
            "{out:?} against {e_au}"
        );
    }

    #[test]
    fn cheirality_tells_a_camera_behind_from_one_ahead() {
        // The desired centre sits at `t` in the current frame: a negative baseline
        // moves the current camera forward, past it.
        let points = cloud(3, false);
        let mut m = EpipolarMeasurer::new(K, EpipolarConfig::default());
        let (x1, x2) = views(&points, 0.05, 0.2, -1.0, 0.0, 4);
        assert!(m.measure(&x1, &x2).unwrap().desired_centre_behind);
        let (x1, x2) = views(&points, 0.05, 0.2, 1.0, 0.0, 4);
        assert!(!m.measure(&x1, &x2).unwrap().desired_centre_behind);
    }

    #[test]
    fn a_planar_point_set_takes_the_homography_path() {
        let (x1, x2) = views(&cloud(5, true), 0.1, 0.6, 1.0, 0.3, 6);
        let mut m = EpipolarMeasurer::new(K, EpipolarConfig::default());
        let out = m.measure(&x1, &x2).unwrap();
        assert_eq!(out.model, EpipolarModel::Homography);
        assert!((out.heading_error_rad - 0.1).abs() < 0.02, "{out:?}");
    }

    #[test]
    fn no_baseline_is_a_pure_rotation_with_its_rotation_and_no_epipoles() {
        let (x1, x2) = views(&cloud(7, false), 0.12, 0.0, 0.0, 0.5, 8);
        let mut m = EpipolarMeasurer::new(K, EpipolarConfig::default());
        let out = m.measure(&x1, &x2).unwrap();
        assert_eq!(out.model, EpipolarModel::PureRotation);
        assert!((out.heading_error_rad - 0.12).abs() < 2e-3, "{out:?}");
        assert!(out.e_au_m.is_none() && out.e_du_m.is_none());
    }

    /// Near the goal: 400 points 12-19 m away, 2 cm of forward motion (0.1-0.4 px of
    /// zoom that a homography follows and a rotation does not), 0.2 px of noise and 4
    /// descriptor mismatches. The mismatches fail the all-point rotation test (6 px);
    /// on the homography's inliers the rotation leaves 0.43 px, under the threshold, so
    /// the frame shows no measurable baseline. Without the second test the homography
    /// won and was decomposed (on the photographs, 1.7 cm from the goal, most frames
    /// found no physically valid decomposition: `Degenerate`, and step 3 never ended).
    #[test]
    fn a_baseline_under_the_noise_with_mismatches_is_still_a_pure_rotation() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let points: Vec<Vector3<f64>> = (0..400)
            .map(|_| {
                let z = rng.random_range(12.0..19.2);
                let (x, y) = (rng.random_range(-0.9..0.9), rng.random_range(-0.6..0.6));
                Vector3::new(x * z, y * z, z)
            })
            .collect();
        let (x1, mut x2) = views(&points, 0.12, 0.0, 0.02, 0.2, 8);
        for (i, q) in x2.iter_mut().enumerate().take(4) {
            q.x += 40.0 + 10.0 * i as f64;
            q.y -= 25.0;
        }
        let all = rotation_only_fit(&K, &x1, &x2).unwrap().1;
        assert!(
            all > 0.5,
            "the mismatches' RMS {all} px must fail the first test"
        );
        let out = EpipolarMeasurer::new(K, EpipolarConfig::default())
            .measure(&x1, &x2)
            .unwrap();
        assert_eq!(out.model, EpipolarModel::PureRotation, "{out:?}");
        assert!((out.heading_error_rad - 0.12).abs() < 2e-3, "{out:?}");
        assert!(out.e_au_m.is_none() && out.e_du_m.is_none());
        assert_eq!(out.inliers, 396, "{out:?}");
    }

    #[test]
    fn mismatched_nan_or_too_few_points_are_typed_reasons() {
        let (x1, mut x2) = views(&cloud(9, false), 0.1, 0.3, 1.0, 0.0, 1);
        let mut m = EpipolarMeasurer::new(K, EpipolarConfig::default());
        assert!(matches!(
            m.measure(&x1, &x2[..29]),
            Err(NoMeasurement::BadFrame(_))
        ));
        assert!(matches!(
            m.measure(&x1[..5], &x2[..5]),
            Err(NoMeasurement::TooFewMatches(5))
        ));
        x2[4].y = f64::NAN;
        assert!(matches!(
            m.measure(&x1, &x2),
            Err(NoMeasurement::BadFrame(_))
        ));
        // Collinear points: a reason, or (if some model fits) finite numbers.
        let line: Vec<Point2<f64>> = (0..20)
            .map(|i| Point2::new(f64::from(i), 2.0 * f64::from(i)))
            .collect();
        let shifted: Vec<Point2<f64>> = line
            .iter()
            .map(|p| p + nalgebra::Vector2::new(3.0, 1.0))
            .collect();
        if let Ok(out) = m.measure(&line, &shifted) {
            assert!(
                out.heading_error_rad.is_finite() && out.rms_px.is_finite(),
                "{out:?}"
            );
            assert!(out.e_au_m.is_none_or(f64::is_finite) && out.e_du_m.is_none_or(f64::is_finite));
        }
    }
}
