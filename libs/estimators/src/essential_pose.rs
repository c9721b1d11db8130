//! Relative pose of two calibrated views from matched points in general position (no
//! planar-motion constraint): a stereo pair, two photographs. The robust 8-point `F`,
//! its essential matrix `E = K_2^T F K_1`, the one of `E`'s four poses that puts the
//! points in front of both cameras (cheirality), then a Levenberg-Marquardt refinement
//! of `(R, t)` on the Sampson distance of the inliers, in pixels.
//!
//! Convention: `X_2 = R X_1 + t`, `t` of unit length (OpenCV's stereo convention when
//! image 1 is the left one).

use crate::fundamental::{sampson_sq, FundamentalSolver};
use crate::no_measurement::NoMeasurement;
use crate::robust::{estimate, inliers_of, Method};
use nalgebra::{Matrix3, Point2, Rotation3, Vector3, SVD};

/// A two-view pose.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralPose {
    /// Rotation from camera 1 to camera 2.
    pub r: Matrix3<f64>,
    /// Unit translation, camera 2's frame.
    pub t: Vector3<f64>,
    /// Inlier flag per correspondence.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub inlier_count: usize,
    /// RMS Sampson distance over the inliers, pixels.
    pub rms_px: f64,
}

/// Fewest correspondences: the 8-point algorithm's sample.
pub const MIN_CORRESPONDENCES: usize = 8;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `F` of a pose: `K_2^-T [t]x R K_1^-1`.
fn fundamental_of(
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    k1_inv: &Matrix3<f64>,
    k2_inv: &Matrix3<f64>,
) -> Matrix3<f64> {
    k2_inv.transpose() * skew(t) * r * k1_inv
}

/// How many of the correspondences triangulate in front of both cameras.
fn in_front(r: &Matrix3<f64>, t: &Vector3<f64>, m1: &[Vector3<f64>], m2: &[Vector3<f64>]) -> usize {
    m1.iter()
        .zip(m2)
        .filter(|(a, b)| {
            // z2 b = z1 R a + t, least squares in (z1, z2).
            let ra = r * *a;
            let m = nalgebra::Matrix3x2::from_columns(&[ra, -**b]);
            (m.transpose() * m)
                .try_inverse()
                .map(|inv| inv * m.transpose() * (-t))
                .is_some_and(|z| z[0] > 0.0 && z[1] > 0.0)
        })
        .count()
}

/// The fundamental matrix of a pose, for pixels of cameras `k1` and `k2`.
pub fn fundamental_of_pose(
    pose: &GeneralPose,
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
) -> Matrix3<f64> {
    match (k1.try_inverse(), k2.try_inverse()) {
        (Some(a), Some(b)) => fundamental_of(&pose.r, &pose.t, &a, &b),
        _ => Matrix3::zeros(),
    }
}

/// The four poses of an essential matrix.
fn poses_of(e: &Matrix3<f64>) -> Option<[(Matrix3<f64>, Vector3<f64>); 4]> {
    let svd = SVD::new(*e, true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    if u.determinant() < 0.0 {
        u = -u;
    }
    if v_t.determinant() < 0.0 {
        v_t = -v_t;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let (r1, r2) = (u * w * v_t, u * w.transpose() * v_t);
    let t = u.column(2).into_owned();
    Some([(r1, t), (r1, -t), (r2, t), (r2, -t)])
}

/// Sampson distances, squared, of every correspondence under a pose.
fn residuals_sq(
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    k1_inv: &Matrix3<f64>,
    k2_inv: &Matrix3<f64>,
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
) -> Vec<f64> {
    let f = fundamental_of(r, t, k1_inv, k2_inv);
    x1.iter()
        .zip(x2)
        .map(|(a, b)| sampson_sq(&f, a, b))
        .collect()
}

/// Levenberg-Marquardt on `(R, t)` over the inliers: `R exp([w]x)`, `t` moved in its
/// tangent plane and renormalised; numeric Jacobian of the Sampson distances, weighted
/// by Cauchy's M-estimator of scale `scale_px` (iteratively reweighted), so that the
/// inliers near RANSAC's threshold do not pull the pose as much as least squares
/// would let them.
fn refine(
    r0: Matrix3<f64>,
    t0: Vector3<f64>,
    k1_inv: &Matrix3<f64>,
    k2_inv: &Matrix3<f64>,
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    scale_px: f64,
) -> (Matrix3<f64>, Vector3<f64>) {
    let c2 = scale_px * scale_px;
    let robust_cost = |res: &[f64]| -> f64 { res.iter().map(|e| c2 * (e * e / c2).ln_1p()).sum() };
    let apply = |r: &Matrix3<f64>, t: &Vector3<f64>, d: &[f64; 5]| {
        let rot = Rotation3::new(Vector3::new(d[0], d[1], d[2])).into_inner();
        // Tangent basis of the unit sphere at t.
        let a = if t.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let b1 = t.cross(&a).normalize();
        let b2 = t.cross(&b1);
        (r * rot, (t + b1 * d[3] + b2 * d[4]).normalize())
    };
    let signed = |r: &Matrix3<f64>, t: &Vector3<f64>| -> Vec<f64> {
        let f = fundamental_of(r, t, k1_inv, k2_inv);
        x1.iter()
            .zip(x2)
            .map(|(a, b)| {
                let p = Vector3::new(a.x, a.y, 1.0);
                let q = Vector3::new(b.x, b.y, 1.0);
                let fp = f * p;
                let ftq = f.transpose() * q;
                let den = (fp.x * fp.x + fp.y * fp.y + ftq.x * ftq.x + ftq.y * ftq.y).sqrt();
                if den > 0.0 {
                    q.dot(&fp) / den
                } else {
                    0.0
                }
            })
            .collect()
    };
    let (mut r, mut t) = (r0, t0);
    let mut res = signed(&r, &t);
    let mut cost = robust_cost(&res);
    let mut lambda = 1e-3;
    for _ in 0..50 {
        let n = res.len();
        let mut j = nalgebra::DMatrix::<f64>::zeros(n, 5);
        let h = 1e-7;
        for k in 0..5 {
            let mut d = [0.0; 5];
            d[k] = h;
            let (rp, tp) = apply(&r, &t, &d);
            let rp_res = signed(&rp, &tp);
            for i in 0..n {
                j[(i, k)] = (rp_res[i] - res[i]) / h;
            }
        }
        // IRLS weights of Cauchy's estimator at the current residuals.
        let w = nalgebra::DVector::from_iterator(n, res.iter().map(|e| 1.0 / (1.0 + e * e / c2)));
        let e = nalgebra::DVector::from_vec(res.clone());
        let wj = nalgebra::DMatrix::from_fn(n, 5, |i, k| w[i] * j[(i, k)]);
        let jtj = j.transpose() * &wj;
        let jte = wj.transpose() * e;
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for k in 0..5 {
                a[(k, k)] *= 1.0 + lambda;
            }
            let Some(step) = a.lu().solve(&(-&jte)) else {
                lambda *= 10.0;
                continue;
            };
            let d = [step[0], step[1], step[2], step[3], step[4]];
            let (rn, tn) = apply(&r, &t, &d);
            let rn_res = signed(&rn, &tn);
            let c = robust_cost(&rn_res);
            if c < cost {
                (r, t, res) = (rn, tn, rn_res);
                let gain = cost - c;
                cost = c;
                lambda = (lambda / 10.0).max(1e-12);
                improved = gain > 1e-12 * cost.max(1e-30);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (r, t)
}

/// The pose of view 2 relative to view 1 from undistorted pixel correspondences,
/// with intrinsics `k1`, `k2`. RANSAC's threshold is on the Sampson distance, pixels.
pub fn general_pose(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    threshold_px: f64,
) -> Result<GeneralPose, NoMeasurement> {
    general_pose_with(x1, x2, k1, k2, threshold_px, true)
}

/// [`general_pose`], with the final refinement optional (`refine_pose = false` stops
/// at RANSAC's `F`: for measuring what the refinement adds).
pub fn general_pose_with(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    threshold_px: f64,
    refine_pose: bool,
) -> Result<GeneralPose, NoMeasurement> {
    if x1.len() != x2.len() {
        return Err(NoMeasurement::BadFrame(format!(
            "{} points against {}",
            x1.len(),
            x2.len()
        )));
    }
    if x1.len() < MIN_CORRESPONDENCES {
        return Err(NoMeasurement::TooFewMatches(x1.len()));
    }
    let (Some(k1_inv), Some(k2_inv)) = (k1.try_inverse(), k2.try_inverse()) else {
        return Err(NoMeasurement::BadFrame("singular intrinsics".into()));
    };
    let method = Method::Ransac {
        threshold_px,
        confidence: 0.9999,
        max_iterations: 5000,
    };
    let fit = estimate(&FundamentalSolver { x1, x2 }, method, 11)
        .ok_or_else(|| NoMeasurement::Degenerate("no fundamental matrix".into()))?;
    let e = k2.transpose() * fit.model * k1;
    let candidates =
        poses_of(&e).ok_or_else(|| NoMeasurement::Degenerate("essential matrix SVD".into()))?;
    let inl = |flags: &[bool]| inliers_of(x1, x2, flags);
    let normalised = |pts: &[Point2<f64>], k_inv: &Matrix3<f64>| -> Vec<Vector3<f64>> {
        pts.iter()
            .map(|p| k_inv * Vector3::new(p.x, p.y, 1.0))
            .collect()
    };
    let (i1, i2) = inl(&fit.inliers);
    let (m1, m2) = (normalised(&i1, &k1_inv), normalised(&i2, &k2_inv));
    let (r0, t0) = candidates
        .iter()
        .max_by_key(|(r, t)| in_front(r, t, &m1, &m2))
        .copied()
        .ok_or_else(|| NoMeasurement::Degenerate("no pose".into()))?;
    if !refine_pose {
        let res = residuals_sq(&r0, &t0, &k1_inv, &k2_inv, x1, x2);
        let rms = (res
            .iter()
            .zip(&fit.inliers)
            .filter(|(_, k)| **k)
            .map(|(e, _)| e)
            .sum::<f64>()
            / fit.inlier_count.max(1) as f64)
            .sqrt();
        return Ok(GeneralPose {
            r: r0,
            t: t0,
            inliers: fit.inliers.clone(),
            inlier_count: fit.inlier_count,
            rms_px: rms,
        });
    }
    let (mut r, mut t) = refine(r0, t0, &k1_inv, &k2_inv, &i1, &i2, threshold_px / 3.0);
    // Re-judge the inliers under the refined pose, and refine once more on them.
    let thr_sq = threshold_px * threshold_px;
    let mut flags: Vec<bool> = residuals_sq(&r, &t, &k1_inv, &k2_inv, x1, x2)
        .iter()
        .map(|e| *e <= thr_sq)
        .collect();
    let (j1, j2) = inl(&flags);
    if j1.len() >= MIN_CORRESPONDENCES {
        (r, t) = refine(r, t, &k1_inv, &k2_inv, &j1, &j2, threshold_px / 3.0);
        flags = residuals_sq(&r, &t, &k1_inv, &k2_inv, x1, x2)
            .iter()
            .map(|e| *e <= thr_sq)
            .collect();
    }
    let res = residuals_sq(&r, &t, &k1_inv, &k2_inv, x1, x2);
    let (sum, count) = res
        .iter()
        .zip(&flags)
        .filter(|(_, k)| **k)
        .fold((0.0, 0usize), |(s, n), (e, _)| (s + e, n + 1));
    if count < MIN_CORRESPONDENCES {
        return Err(NoMeasurement::TooFewMatches(count));
    }
    Ok(GeneralPose {
        r,
        t,
        inliers: flags,
        inlier_count: count,
        rms_px: (sum / count as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_general_motion_is_recovered_from_noisy_points_with_outliers() {
        let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0);
        let r_true = Rotation3::from_euler_angles(0.05, -0.2, 0.03).into_inner();
        let t_true = Vector3::new(-1.0, 0.1, 0.2).normalize();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut x1, mut x2) = (vec![], vec![]);
        for i in 0..200 {
            let p = Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(4.0..12.0),
            );
            let q = r_true * p + t_true;
            let proj = |v: Vector3<f64>| {
                let h = k * v;
                Point2::new(h.x / h.z, h.y / h.z)
            };
            let noise = |rng: &mut rand_chacha::ChaCha8Rng| {
                nalgebra::Vector2::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5))
            };
            x1.push(proj(p) + noise(&mut rng));
            // One in five is a mismatch.
            x2.push(if i % 5 == 0 {
                Point2::new(rng.random_range(0.0..640.0), rng.random_range(0.0..480.0))
            } else {
                proj(q) + noise(&mut rng)
            });
        }
        let pose = general_pose(&x1, &x2, &k, &k, 1.0).unwrap();
        let rot_err = crate::pose_error::rotation_error_deg(&pose.r, &r_true);
        let dir_err = crate::pose_error::direction_error_deg(&pose.t, &t_true);
        assert!(rot_err < 0.2 && dir_err < 1.0, "{rot_err} {dir_err}");
        assert!(pose.inlier_count >= 150 && pose.rms_px < 0.5, "{pose:?}");
        assert!(matches!(
            general_pose(&x1[..5], &x2[..5], &k, &k, 1.0),
            Err(NoMeasurement::TooFewMatches(5))
        ));
    }
}
