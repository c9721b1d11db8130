//! Refines a planar-motion pose on its two physical parameters.
//!
//! With the focal lengths known, planar motion has two degrees of freedom: the rotation
//! `a` of `R = R_y(a)` and the direction `psi` of the unit translation
//! `t = (sin psi, 0, cos psi)`. The linear planar-motion `F` of
//! [`crate::planar_motion`] has four entries up to scale, three degrees of freedom: the
//! third absorbs noise that the known `K` rules out. Minimising the Sampson distance over
//! `(a, psi)` restores that constraint.
//!
//! Measured over 30 seeded scenes with 0.5 px of noise (test
//! `with_noise_the_refined_angles_beat_the_linear_fit`): the summed absolute errors
//! fall from 0.46 to 0.36 rad for the rotation and from 4.0 to 1.5 rad for the
//! translation's direction.

use nalgebra::{Matrix2, Matrix3, Point2, Vector2, Vector3};

/// `F = K^-T [t]x R_y(a) K^-1` in centred pixels, `K = diag(fx, fy, 1)`.
pub fn planar_f(a_rad: f64, psi_rad: f64, fx_px: f64, fy_px: f64) -> Matrix3<f64> {
    let (s, c) = a_rad.sin_cos();
    let r = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
    let t = Vector3::new(psi_rad.sin(), 0.0, psi_rad.cos());
    let k_inv = Matrix3::from_diagonal(&Vector3::new(1.0 / fx_px, 1.0 / fy_px, 1.0));
    k_inv.transpose() * t.cross_matrix() * r * k_inv
}

/// The signed Sampson distance of a correspondence to `F`, pixels; `None` where its
/// gradient vanishes.
fn sampson(f: &Matrix3<f64>, a: &Point2<f64>, b: &Point2<f64>) -> Option<f64> {
    let x1 = Vector3::new(a.x, a.y, 1.0);
    let x2 = Vector3::new(b.x, b.y, 1.0);
    let fx1 = f * x1;
    let ftx2 = f.transpose() * x2;
    let den = fx1.x * fx1.x + fx1.y * fx1.y + ftx2.x * ftx2.x + ftx2.y * ftx2.y;
    (den > 0.0).then(|| x2.dot(&fx1) / den.sqrt())
}

/// `(a, psi)` of a pose `X_2 = R_y(a) X_1 + t` with horizontal unit `t`.
pub fn angles_of(r: &Matrix3<f64>, t: &Vector3<f64>) -> (f64, f64) {
    (r[(0, 2)].atan2(r[(0, 0)]), t.x.atan2(t.z))
}

/// The pose `(R_y(a), t(psi))` of two angles.
pub fn pose_of(a_rad: f64, psi_rad: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let (s, c) = a_rad.sin_cos();
    (
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        Vector3::new(psi_rad.sin(), 0.0, psi_rad.cos()),
    )
}

/// A refined planar-motion pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarRefinement {
    /// Rotation `a` of `R_y(a)`, radians.
    pub a_rad: f64,
    /// Direction `psi` of `t = (sin psi, 0, cos psi)`, radians.
    pub psi_rad: f64,
    /// RMS Sampson distance, pixels.
    pub rms_px: f64,
}

/// Levenberg-Marquardt on the Sampson distances of `x1, x2` (centred pixels, the
/// inliers only) over `(a, psi)`, from `start`. `None` if fewer than three
/// correspondences or a non-finite start.
///
/// The Jacobian is by central differences: two parameters, and the residual is cheap.
/// Translation's sign is kept: `psi` and `psi + pi` give the same `F`, and the caller
/// has already chosen by cheirality.
pub fn refine_planar_angles(
    start: (f64, f64),
    fx_px: f64,
    fy_px: f64,
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
) -> Option<PlanarRefinement> {
    let n = x1.len().min(x2.len());
    if n < 3 || !(start.0.is_finite() && start.1.is_finite()) {
        return None;
    }
    let residuals = |p: Vector2<f64>| -> Option<Vec<f64>> {
        let f = planar_f(p[0], p[1], fx_px, fy_px);
        x1.iter().zip(x2).map(|(a, b)| sampson(&f, a, b)).collect()
    };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut p = Vector2::new(start.0, start.1);
    let mut r = residuals(p)?;
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    let normal_equations = |p: Vector2<f64>, r: &[f64]| -> Option<(Matrix2<f64>, Vector2<f64>)> {
        const H: f64 = 1e-7;
        let mut columns = [vec![], vec![]];
        for (k, column) in columns.iter_mut().enumerate() {
            let mut dp = Vector2::zeros();
            dp[k] = H;
            let (plus, minus) = (residuals(p + dp)?, residuals(p - dp)?);
            *column = plus
                .iter()
                .zip(&minus)
                .map(|(a, b)| (a - b) / (2.0 * H))
                .collect();
        }
        let (mut jtj, mut jtr) = (Matrix2::<f64>::zeros(), Vector2::<f64>::zeros());
        for i in 0..n {
            let j = Vector2::new(columns[0][i], columns[1][i]);
            jtj += j * j.transpose();
            jtr += j * r[i];
        }
        Some((jtj, jtr))
    };
    for _ in 0..30 {
        let (jtj, jtr) = normal_equations(p, &r)?;
        let mut improved = false;
        while lambda < 1e8 {
            let damped = jtj + Matrix2::from_diagonal(&jtj.diagonal()) * lambda;
            let Some(step) = damped.lu().solve(&(-jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = p + step;
            if let Some(rc) = residuals(candidate) {
                let cc = cost(&rc);
                if cc < c {
                    let small = step.norm() < 1e-12;
                    (p, r, c) = (candidate, rc, cc);
                    lambda = (lambda / 10.0).max(1e-9);
                    improved = !small;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Some(PlanarRefinement {
        a_rad: p[0],
        psi_rad: p[1],
        rms_px: (c / n as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fundamental::sampson_sq;
    use crate::planar_motion::{planar_fundamental, planar_pose};
    use rand::SeedableRng;

    /// Two views of points 4-9 m out, the second after `R_y(a)` and `t(psi)`, fx 500
    /// and fy 480 px, with Gaussian pixel noise.
    fn scene(seed: u64, a: f64, psi: f64, noise_px: f64) -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (r, t) = pose_of(a, psi);
        crate::test_scenes::planar_motion_views(&mut rng, &r, &t, 12, noise_px, (500.0, 480.0))
    }

    #[test]
    fn planar_f_is_the_essential_matrix_in_pixels() {
        let (x1, x2) = scene(1, 0.2, -0.7, 0.0);
        let f = planar_f(0.2, -0.7, 500.0, 480.0);
        for (a, b) in x1.iter().zip(&x2) {
            assert!(sampson_sq(&f, a, b) < 1e-20);
        }
    }

    #[test]
    fn refinement_from_a_perturbed_start_returns_the_exact_angles() {
        let (x1, x2) = scene(2, -0.15, 0.4, 0.0);
        let fit = refine_planar_angles((-0.1, 0.5), 500.0, 480.0, &x1, &x2).unwrap();
        assert!(
            (fit.a_rad + 0.15).abs() < 1e-9 && (fit.psi_rad - 0.4).abs() < 1e-9,
            "{fit:?}"
        );
        assert!(fit.rms_px < 1e-9);
    }

    /// The point of the refinement: with noise, two parameters beat the linear fit's
    /// three on both angles, summed over seeded scenes.
    #[test]
    fn with_noise_the_refined_angles_beat_the_linear_fit() {
        let (mut linear, mut refined) = ([0.0; 2], [0.0; 2]);
        for seed in 0..30 {
            let (a, psi) = (
                0.3 * ((seed % 5) as f64 - 2.0) / 2.0,
                0.5 * ((seed % 7) as f64 - 3.0),
            );
            let (x1, x2) = scene(100 + seed, a, psi, 0.5);
            let f = planar_fundamental(&x1, &x2).unwrap();
            let (r, t) = planar_pose(&f, 500.0, 480.0, &x1, &x2).unwrap();
            let start = angles_of(&r, &t);
            let fit = refine_planar_angles(start, 500.0, 480.0, &x1, &x2).unwrap();
            let end = (fit.a_rad, fit.psi_rad);
            linear[0] += (start.0 - a).abs();
            linear[1] += (start.1 - psi).abs();
            refined[0] += (end.0 - a).abs();
            refined[1] += (end.1 - psi).abs();
        }
        eprintln!("summed errors over 30 scenes, rad: refined {refined:?}, linear {linear:?}");
        assert!(
            refined[0] < linear[0] && refined[1] < linear[1],
            "refined {refined:?}, linear {linear:?} (rad, summed over 30 scenes)"
        );
    }

    #[test]
    fn too_few_points_or_a_nan_start_give_none() {
        let (x1, x2) = scene(3, 0.1, 0.1, 0.0);
        assert!(refine_planar_angles((0.0, 0.0), 500.0, 480.0, &x1[..2], &x2[..2]).is_none());
        assert!(refine_planar_angles((f64::NAN, 0.0), 500.0, 480.0, &x1, &x2).is_none());
    }
}
