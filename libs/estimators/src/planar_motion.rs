//! The fundamental matrix under planar motion: the camera's optical axis is parallel
//! to the floor and the robot moves in the floor plane, so the relative rotation is
//! about the camera's vertical axis and the translation is horizontal.
//!
//! With `R = R_y(a)`, `t = (t_x, 0, t_z)`, the essential matrix `[t]x R` has four
//! non-zero entries, and so has `F` in centred pixel coordinates
//! (`u' = u - c_x`, `v' = v - c_y`):
//!
//! ```text
//! F = [ 0  p  0 ]     x2^T F x1 = p u2 v1 + q v2 u1 + r v2 + s v1 = 0
//!     [ q  0  r ]
//!     [ 0  s  0 ]
//! ```
//!
//! Three correspondences fix `(p, q, r, s)` up to scale: the minimal sample of
//! [`PlanarMotionSolver`]. Both epipoles lie on the horizon row `v' = 0`.

use crate::fundamental::sampson_sq;
use nalgebra::{Matrix3, Matrix4, Point2, Vector3, Vector4};

/// Row of the linear system for one centred correspondence.
fn row(a: &Point2<f64>, b: &Point2<f64>) -> [f64; 4] {
    [b.x * a.y, b.y * a.x, b.y, a.y]
}

fn to_f(x: &Vector4<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, x[0], 0.0, x[1], 0.0, x[2], 0.0, x[3], 0.0)
}

/// Least-squares (or, for three points, exact) planar-motion `F` from centred
/// correspondences, unit Frobenius norm. Coordinates are scaled (not translated: that
/// would break the zero pattern) to unit mean distance first. `None` if degenerate.
pub fn planar_fundamental(x1: &[Point2<f64>], x2: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    if x1.len() < 3 || x1.len() != x2.len() {
        return None;
    }
    let mean = |p: &[Point2<f64>]| p.iter().map(|q| q.coords.norm()).sum::<f64>() / p.len() as f64;
    let (m1, m2) = (mean(x1), mean(x2));
    if !(m1 > 0.0 && m2 > 0.0 && m1.is_finite() && m2.is_finite()) {
        return None;
    }
    let (s1, s2) = (1.0 / m1, 1.0 / m2);
    let mut ata = Matrix4::<f64>::zeros();
    for (a, b) in x1.iter().zip(x2) {
        let r = Vector4::from(row(&(a * s1), &(b * s2)));
        ata += r * r.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(ata);
    let k = (0..4).min_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]))?;
    let f_scaled = to_f(&eig.eigenvectors.column(k).into_owned());
    let (t1, t2) = (
        Matrix3::from_diagonal(&Vector3::new(s1, s1, 1.0)),
        Matrix3::from_diagonal(&Vector3::new(s2, s2, 1.0)),
    );
    let f = t2 * f_scaled * t1;
    let n = f.norm();
    (n > 0.0 && n.is_finite()).then(|| f / n)
}

/// The horizontal positions `u'` (centred pixels) of the epipoles of a planar-motion
/// `F`: `(e1, e2)` in images 1 and 2; `None` for an epipole at infinity.
pub fn horizon_epipoles(f: &Matrix3<f64>) -> (Option<f64>, Option<f64>) {
    // F e1 = 0: q e_x + r e_z = 0 (and e_y = 0).  F^T e2 = 0: p e_x + s e_z = 0.
    let at = |num: f64, den: f64| (den.abs() > 1e-12 * (num.abs() + den.abs())).then(|| -num / den);
    (at(f[(1, 2)], f[(1, 0)]), at(f[(2, 1)], f[(0, 1)]))
}

/// Relative pose from a planar-motion `F` and the focal lengths: `X_2 = R X_1 + t` with
/// `R` about the camera `y` axis and unit `t` in the `x-z` plane. The sign of `t` is
/// fixed by cheirality: the majority of `x1, x2` (centred pixels) must triangulate in
/// front of both cameras.
pub fn planar_pose(
    f: &Matrix3<f64>,
    fx: f64,
    fy: f64,
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let k = Matrix3::new(fx, 0.0, 0.0, 0.0, fy, 0.0, 0.0, 0.0, 1.0);
    let e = k.transpose() * f * k;
    // E = [t]x R_y(a): E01 = -t_z, E21 = t_x, E10 = t_z c + t_x s, E12 = t_z s - t_x c.
    let (tx, tz) = (e[(2, 1)], -e[(0, 1)]);
    let n2 = tx * tx + tz * tz;
    if !(n2 > 0.0) {
        return None;
    }
    let (c, s) = (
        (tz * e[(1, 0)] - tx * e[(1, 2)]) / n2,
        (tx * e[(1, 0)] + tz * e[(1, 2)]) / n2,
    );
    let norm = c.hypot(s);
    if !(norm > 0.0) {
        return None;
    }
    let (c, s) = (c / norm, s / norm);
    let r = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
    let t = Vector3::new(tx, 0.0, tz) / n2.sqrt();
    let k_inv = k.try_inverse()?;
    let votes: i32 = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| {
            let m1 = k_inv * Vector3::new(a.x, a.y, 1.0);
            let m2 = k_inv * Vector3::new(b.x, b.y, 1.0);
            // Depths z1, z2 with z2 m2 = z1 R m1 + t, least squares in (z1, z2).
            let rm1 = r * m1;
            let a_mat = nalgebra::Matrix3x2::from_columns(&[rm1, -m2]);
            let z = (a_mat.transpose() * a_mat)
                .try_inverse()
                .map(|inv| inv * a_mat.transpose() * (-t));
            match z {
                Some(z) if z[0] > 0.0 && z[1] > 0.0 => 1,
                Some(z) if z[0] < 0.0 && z[1] < 0.0 => -1,
                _ => 0,
            }
        })
        .sum();
    Some((r, if votes < 0 { -t } else { t }))
}

/// The planar-motion model as a robust [`crate::robust::Solver`] on centred pixels.
pub struct PlanarMotionSolver<'a> {
    /// Centred points in image 1.
    pub x1: &'a [Point2<f64>],
    /// Centred points in image 2.
    pub x2: &'a [Point2<f64>],
}

impl crate::robust::Solver for PlanarMotionSolver<'_> {
    type Model = Matrix3<f64>;
    const SAMPLE: usize = 3;

    fn count(&self) -> usize {
        self.x1.len().min(self.x2.len())
    }

    fn fit(&self, idx: &[usize]) -> Option<Matrix3<f64>> {
        let (a, b) = crate::robust::gather(self.x1, self.x2, idx);
        planar_fundamental(&a, &b)
    }

    fn residual_sq(&self, f: &Matrix3<f64>, i: usize) -> f64 {
        sampson_sq(f, &self.x1[i], &self.x2[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};

    /// Points in both views (centred pixels), rotation and unit translation.
    type PlanarScene = (
        Vec<Point2<f64>>,
        Vec<Point2<f64>>,
        Matrix3<f64>,
        Vector3<f64>,
    );

    /// Two views of random points under planar motion.
    fn planar_scene(seed: u64, noise_px: f64) -> PlanarScene {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let a: f64 = rng.random_range(-0.4..0.4);
        let r = Matrix3::new(a.cos(), 0.0, a.sin(), 0.0, 1.0, 0.0, -a.sin(), 0.0, a.cos());
        let t = Vector3::new(
            rng.random_range(-1.0..1.0),
            0.0,
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let (x1, x2) =
            crate::test_scenes::planar_motion_views(&mut rng, &r, &t, 20, noise_px, (500.0, 500.0));
        (x1, x2, r, t)
    }

    #[test]
    fn three_points_determine_the_planar_fundamental_matrix_and_the_pose() {
        let (x1, x2, r, t) = planar_scene(4, 0.0);
        let f = planar_fundamental(&x1[..3], &x2[..3]).unwrap();
        for (a, b) in x1.iter().zip(&x2) {
            assert!(
                sampson_sq(&f, a, b) < 1e-16,
                "the other points satisfy the 3-point F"
            );
        }
        let (r_est, t_est) = planar_pose(&f, 500.0, 500.0, &x1, &x2).unwrap();
        assert_relative_eq!(r_est, r, epsilon = 1e-9);
        assert_relative_eq!(t_est, t, epsilon = 1e-9);
        // The epipole in image 1 is camera 2's centre, -R^T t, projected.
        let c2 = -(r.transpose() * t);
        let (e1, e2) = horizon_epipoles(&f);
        assert_relative_eq!(e1.unwrap(), 500.0 * c2.x / c2.z, max_relative = 1e-9);
        assert_relative_eq!(e2.unwrap(), 500.0 * t.x / t.z, max_relative = 1e-9);
    }

    #[test]
    fn with_noise_the_planar_model_beats_the_general_8_point_on_the_epipole() {
        let (mut planar_err, mut general_err) = (0.0, 0.0);
        for seed in 0..20 {
            let (x1, x2, r, t) = planar_scene(seed, 0.5);
            let c2 = -(r.transpose() * t);
            let truth = (c2.x / c2.z).atan();
            let angle = |u: f64| (u / 500.0).atan();
            let fp = planar_fundamental(&x1, &x2).unwrap();
            let fg = crate::fundamental::eight_point(&x1, &x2).unwrap();
            let (e_planar, _) = horizon_epipoles(&fp);
            let (e_general, _) = crate::fundamental::epipoles(&fg).unwrap();
            planar_err += (angle(e_planar.unwrap()) - truth).abs();
            general_err += ((e_general.x / e_general.z / 500.0).atan() - truth).abs();
        }
        assert!(
            planar_err < general_err,
            "planar {planar_err} rad, general {general_err} rad over 20 scenes"
        );
    }
}
