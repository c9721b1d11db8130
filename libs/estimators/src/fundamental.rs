//! The fundamental matrix: Hartley's normalised 8-point algorithm, rank-2
//! enforcement, the Sampson distance, and the epipoles.

use crate::linear::{null_vector_8x9, null_vector_9};
use crate::normalize::{apply, hartley};
use nalgebra::{Matrix3, Point2, Vector3};

/// One correspondence's row of the design matrix: `x2^T F x1 = 0`.
pub fn design_row(a: &Point2<f64>, b: &Point2<f64>) -> [f64; 9] {
    [
        b.x * a.x,
        b.x * a.y,
        b.x,
        b.y * a.x,
        b.y * a.y,
        b.y,
        a.x,
        a.y,
        1.0,
    ]
}

/// Hartley's normalised 8-point algorithm on `n >= 8` correspondences `x2^T F x1 = 0`,
/// with rank 2 enforced by zeroing the smallest singular value. `F` is scaled to unit
/// Frobenius norm. `None` if the points are degenerate or fewer than 8.
pub fn eight_point(x1: &[Point2<f64>], x2: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    eight_point_with(x1, x2, true)
}

/// [`eight_point`], optionally without the rank-2 step: robust estimators score
/// minimal samples with the unconstrained fit (the Sampson distance is defined for
/// any `F`) and enforce rank 2 on the final refit, saving a 3x3 SVD per sample.
pub fn eight_point_with(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    rank_2: bool,
) -> Option<Matrix3<f64>> {
    if x1.len() < 8 || x1.len() != x2.len() {
        return None;
    }
    let (t1, t2) = (hartley(x1)?, hartley(x2)?);
    let rows = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| design_row(&apply(&t1, a), &apply(&t2, b)));
    let f = if x1.len() == 8 {
        let mut minimal = [[0.0; 9]; 8];
        for (dst, r) in minimal.iter_mut().zip(rows) {
            *dst = r;
        }
        null_vector_8x9(&minimal)?
    } else {
        null_vector_9(rows)?.0
    };
    let fn_ = Matrix3::new(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    let constrained = if rank_2 { enforce_rank_2(&fn_)? } else { fn_ };
    let f = t2.transpose() * constrained * t1;
    let norm = f.norm();
    (norm > 0.0 && norm.is_finite()).then(|| f / norm)
}

/// The closest rank-2 matrix in the Frobenius norm.
pub fn enforce_rank_2(f: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = f.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut s = svd.singular_values;
    s[2] = 0.0;
    Some(u * Matrix3::from_diagonal(&s) * vt)
}

/// Squared Sampson distance of a correspondence to `F`, px^2: the first-order
/// geometric error `(x2^T F x1)^2 / ((F x1)_1^2 + (F x1)_2^2 + (F^T x2)_1^2 + (F^T x2)_2^2)`.
pub fn sampson_sq(f: &Matrix3<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let x1 = Vector3::new(a.x, a.y, 1.0);
    let x2 = Vector3::new(b.x, b.y, 1.0);
    let fx1 = f * x1;
    let ftx2 = f.transpose() * x2;
    let num = x2.dot(&fx1);
    let den = fx1.x * fx1.x + fx1.y * fx1.y + ftx2.x * ftx2.x + ftx2.y * ftx2.y;
    if den > 0.0 {
        num * num / den
    } else {
        f64::INFINITY
    }
}

/// The epipoles of `F` as homogeneous unit vectors: `e1` with `F e1 = 0` (image 1,
/// where camera 2's centre projects) and `e2` with `F^T e2 = 0` (image 2).
pub fn epipoles(f: &Matrix3<f64>) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let svd = f.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let smallest =
        (0..3).min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]))?;
    Some((
        vt.row(smallest).transpose().normalize(),
        u.column(smallest).normalize(),
    ))
}

/// The 8-point algorithm as a robust [`crate::robust::Solver`], scored by the Sampson
/// distance.
pub struct FundamentalSolver<'a> {
    /// Points in image 1, pixels.
    pub x1: &'a [Point2<f64>],
    /// Points in image 2, pixels.
    pub x2: &'a [Point2<f64>],
}

impl crate::robust::Solver for FundamentalSolver<'_> {
    type Model = Matrix3<f64>;
    const SAMPLE: usize = 8;

    fn count(&self) -> usize {
        self.x1.len().min(self.x2.len())
    }

    fn fit(&self, idx: &[usize]) -> Option<Matrix3<f64>> {
        if let Ok(minimal) = <[usize; 8]>::try_from(idx) {
            // No allocation on the per-sample path.
            let a = minimal.map(|i| self.x1[i]);
            let b = minimal.map(|i| self.x2[i]);
            return eight_point_with(&a, &b, false);
        }
        let (a, b) = crate::robust::gather(self.x1, self.x2, idx);
        eight_point(&a, &b)
    }

    fn residual_sq(&self, f: &Matrix3<f64>, i: usize) -> f64 {
        sampson_sq(f, &self.x1[i], &self.x2[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::{random_scene, StereoScene};
    use approx::assert_relative_eq;

    #[test]
    fn eight_point_recovers_an_exact_fundamental_matrix() {
        let StereoScene { x1, x2, f_true, .. } = random_scene(40, 0.0, 0.0, 7);
        let f = eight_point(&x1, &x2).unwrap();
        let sign = if (f.component_mul(&f_true)).sum() < 0.0 {
            -1.0
        } else {
            1.0
        };
        assert_relative_eq!(f * sign, f_true / f_true.norm(), epsilon = 1e-8);
        assert!(f.determinant().abs() < 1e-12);
        for (a, b) in x1.iter().zip(&x2) {
            assert!(sampson_sq(&f, a, b) < 1e-16);
        }
    }

    #[test]
    fn epipoles_are_the_projections_of_the_other_centre() {
        let s = random_scene(20, 0.0, 0.0, 3);
        let (e1, e2) = epipoles(&s.f_true).unwrap();
        let (p1, p2) = (e1 / e1.z, e2 / e2.z);
        assert_relative_eq!(p1, s.epipole1 / s.epipole1.z, max_relative = 1e-8);
        assert_relative_eq!(p2, s.epipole2 / s.epipole2.z, max_relative = 1e-8);
    }

    #[test]
    fn too_few_or_mismatched_points_give_none() {
        let s = random_scene(20, 0.0, 0.0, 3);
        assert!(eight_point(&s.x1[..7], &s.x2[..7]).is_none());
        assert!(eight_point(&s.x1, &s.x2[..10]).is_none());
    }
}
