//! The relative pose of two views of a plane: the homography fitted robustly,
//! refined, decomposed, and the decomposition chosen by a normal prior.

use crate::homography::{decompose, refine, HomographySolver, PlanarMotion};
use crate::robust::{estimate, Method};
use nalgebra::{Matrix3, Point2, Vector3};

/// Picks, among the physically valid decompositions, the one whose plane normal is
/// closest to `prior` (the board normal seen by the left camera alone).
pub fn choose_by_normal(candidates: &[PlanarMotion], prior: &Vector3<f64>) -> Option<PlanarMotion> {
    candidates
        .iter()
        .copied()
        .max_by(|a, b| a.n.dot(prior).total_cmp(&b.n.dot(prior)))
}

/// The relative pose of two views of a plane, with the fit's quality.
#[derive(Debug, Clone, Copy)]
pub struct HomographyPose {
    /// The chosen decomposition.
    pub motion: PlanarMotion,
    /// Correspondences consistent with the model (`method`).
    pub inliers: usize,
    /// RMS residual over the inliers, pixels: transfer error for the homography,
    /// Sampson distance for `F`.
    pub rms_px: f64,
    /// The refined homography, `x2 ~ H x1`, undistorted pixels.
    pub h_px: Matrix3<f64>,
}

/// Homography path, shared by the stereo-pair command and the per-frame API: RANSAC
/// on undistorted pixels (`x2 ~ H x1`), Levenberg-Marquardt refinement on the inliers,
/// decomposition with the intrinsics, and the physically valid solution whose plane
/// normal is closest to `normal_prior` (the plane normal seen from view 1 alone).
pub fn homography_pose(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    normal_prior: &Vector3<f64>,
    max_iterations: usize,
) -> Result<HomographyPose, String> {
    let method = Method::Ransac {
        threshold_px: 1.0,
        confidence: 0.999,
        max_iterations,
    };
    let fit = estimate(&HomographySolver { x1, x2 }, method, 1).ok_or("no homography")?;
    let (in1, in2): (Vec<_>, Vec<_>) = x1
        .iter()
        .zip(x2)
        .zip(&fit.inliers)
        .filter(|(_, &k)| k)
        .map(|((a, b), _)| (*a, *b))
        .unzip();
    let h = refine(&fit.model.h, &in1, &in2);
    let candidates = decompose(&h, k1, k2, &in1);
    let motion = choose_by_normal(&candidates, normal_prior).ok_or_else(|| {
        format!(
            "no physically valid decomposition ({} candidates)",
            candidates.len()
        )
    })?;
    Ok(HomographyPose {
        motion,
        inliers: fit.inlier_count,
        rms_px: fit.rms_px,
        h_px: h,
    })
}
