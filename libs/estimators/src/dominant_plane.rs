//! The plane that most matches lie on, and whether it explains the matches as well
//! as a fundamental matrix does (Torr's GRIC). Points on one plane leave `F`
//! undetermined (Hartley and Zisserman 11.9): the homography is then the model, and
//! its decomposition the pose (the paper's Remark 1 takes the homography path for
//! this singular case).

use crate::fundamental::sampson_sq;
use crate::homography::{decompose, refine, transfer_error_sq, HomographySolver, PlanarMotion};
use crate::robust::{estimate, gric, inliers_of, Method};
use nalgebra::{Matrix3, Point2, Vector3};

/// A homography fitted robustly to matches.
#[derive(Debug, Clone)]
pub struct PlaneFit {
    /// `x2 ~ H x1`, pixels, refined on the inliers.
    pub h_px: Matrix3<f64>,
    /// Inlier flag per correspondence.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub inlier_count: usize,
    /// RMS per-image transfer error over the inliers, pixels.
    pub rms_px: f64,
}

/// The two models' GRIC, over the correspondences that at least one of them explains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelScores {
    /// GRIC of the homography.
    pub homography: f64,
    /// GRIC of `F`.
    pub fundamental: f64,
    /// Correspondences scored.
    pub scored: usize,
}

impl ModelScores {
    /// Whether the homography is the model: it explains the matches at least as well
    /// as `F`, counting the parameters and dimension of each.
    pub fn plane_wins(&self) -> bool {
        self.homography <= self.fundamental
    }
}

/// RANSAC's threshold on the per-image transfer error, pixels.
pub const PLANE_THRESHOLD_PX: f64 = 2.0;

/// The refit's threshold, pixels.
pub const REFIT_THRESHOLD_PX: f64 = 1.0;

/// Samples at most. A plane holding 17% of the matches (the least seen on the real
/// chessboard pairs) is drawn clean with probability 0.999 in about 8,000 samples.
pub const PLANE_MAX_SAMPLES: usize = 10_000;

/// The dominant plane of the correspondences, refined on its inliers.
pub fn fit_plane(x1: &[Point2<f64>], x2: &[Point2<f64>]) -> Option<PlaneFit> {
    let fit = estimate(
        &HomographySolver { x1, x2 },
        Method::Ransac {
            threshold_px: PLANE_THRESHOLD_PX,
            confidence: 0.999,
            max_iterations: PLANE_MAX_SAMPLES,
        },
        5,
    )?;
    let (in1, in2) = inliers_of(x1, x2, &fit.inliers);
    let h0 = refine(&fit.model.h, &in1, &in2);
    // Refit on the matches within the tighter threshold of the refined homography.
    let h0_inv = h0.try_inverse()?;
    let tight: Vec<bool> = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| {
            0.5 * transfer_error_sq(&h0, &h0_inv, a, b) <= REFIT_THRESHOLD_PX * REFIT_THRESHOLD_PX
        })
        .collect();
    let (t1, t2) = inliers_of(x1, x2, &tight);
    let h_px = if t1.len() >= 8 {
        refine(&h0, &t1, &t2)
    } else {
        h0
    };
    let h_inv = h_px.try_inverse()?;
    let rms_px = (in1
        .iter()
        .zip(&in2)
        .map(|(a, b)| 0.5 * transfer_error_sq(&h_px, &h_inv, a, b))
        .sum::<f64>()
        / in1.len().max(1) as f64)
        .sqrt();
    Some(PlaneFit {
        h_px,
        inliers: fit.inliers,
        inlier_count: fit.inlier_count,
        rms_px,
    })
}

/// GRIC of the plane and of `F` (pixels, with its inlier flags), noise `sigma_px`.
///
/// Scored over the correspondences that `F` or the plane holds as inliers: one that
/// neither explains says nothing about which model is right, yet GRIC's cap on the
/// residual charges it 4 under the homography and 2 under `F`, so a third of
/// mismatches among the matches would make `F` win on any plane.
pub fn model_scores(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    f: &Matrix3<f64>,
    f_inliers: &[bool],
    plane: &PlaneFit,
    sigma_px: f64,
) -> Option<ModelScores> {
    let h_inv = plane.h_px.try_inverse()?;
    let (mut e_f, mut e_h) = (vec![], vec![]);
    for (i, (a, b)) in x1.iter().zip(x2).enumerate() {
        if f_inliers.get(i) == Some(&true) || plane.inliers.get(i) == Some(&true) {
            e_f.push(sampson_sq(f, a, b));
            // The squared distance to the homography's variety in the joint image
            // space: a quarter of the symmetric transfer error, to first order.
            e_h.push(0.25 * transfer_error_sq(&plane.h_px, &h_inv, a, b));
        }
    }
    let n = e_f.len();
    (n > 0).then(|| ModelScores {
        homography: gric(e_h.into_iter(), sigma_px, n, 2, 8),
        fundamental: gric(e_f.into_iter(), sigma_px, n, 3, 7),
        scored: n,
    })
}

/// The plane's pose: of the physically valid decompositions (typically two, which
/// two views of a plane cannot tell apart), the one whose plane faces camera 1 most
/// directly, its normal closest to the mean viewing ray of the inliers. A plane seen
/// edge-on shows its texture foreshortened to nothing, so the features that were
/// matched on it favour the facing one. `k1`, `k2`: intrinsics.
pub fn plane_pose(
    plane: &PlaneFit,
    x1: &[Point2<f64>],
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
) -> Option<PlanarMotion> {
    let k1_inv = k1.try_inverse()?;
    let on_plane: Vec<Point2<f64>> = x1
        .iter()
        .zip(&plane.inliers)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    let mean_ray = on_plane
        .iter()
        .map(|p| (k1_inv * Vector3::new(p.x, p.y, 1.0)).normalize())
        .sum::<Vector3<f64>>();
    let candidates = decompose(&plane.h_px, k1, k2, &on_plane);
    crate::plane_pose::choose_by_normal(&candidates, &mean_ray.normalize())
}
