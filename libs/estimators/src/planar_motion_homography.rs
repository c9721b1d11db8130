//! The homography of a planar target under planar motion: the camera's axis parallel to
//! the floor and its motion in the floor plane, as on the paper's robot. Then
//! `H = R_y(phi) + (a, 0, b)^T n^T` has three parameters (yaw `phi`, and `t / d`
//! along the camera's `x` and `z`) instead of eight, with the plane normal `n` fixed by
//! the desired view.
//!
//! Why it was tried: a small, distant board leaves the general decomposition's
//! rotation and translation weakly separated (a yaw and a sideways shift move its
//! image almost alike). Measured along a simulated run in the default scene (a 5.2 m
//! board 9-14 m away, `cargo run --release -p vs-features --example estimate_along_path`,
//! `PLANAR=0` for the general fit): worst heading error 1.04 degrees against 1.26,
//! but worst `e_du` error 4.0e-3 m against 1.9e-3 m. The error is in the corners
//! (about 0.1 px, systematic), not in the number of parameters, so it is off by
//! default (`[vision] planar_motion`).

use crate::homography::PlanarMotion;
use nalgebra::{Matrix3, Point2, Vector3};

/// `R_y(phi)` in OpenCV's camera frame (`y` down): a yaw of the robot.
fn yaw(phi: f64) -> Matrix3<f64> {
    let (s, c) = phi.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// The motion of parameters `p = (phi, a, b)`.
fn motion(p: &Vector3<f64>, n: &Vector3<f64>) -> PlanarMotion {
    PlanarMotion {
        r: yaw(p.x),
        t_over_d: Vector3::new(p.y, 0.0, p.z),
        n: *n,
    }
}

/// Transfer residuals `x2 - proj(K H K^-1 x1)`, pixels, stacked `[du, dv]`.
fn residuals(
    p: &Vector3<f64>,
    m1: &[Vector3<f64>],
    x2: &[Point2<f64>],
    k: &Matrix3<f64>,
    n: &Vector3<f64>,
) -> Option<Vec<f64>> {
    let h = yaw(p.x) + Vector3::new(p.y, 0.0, p.z) * n.transpose();
    let mut out = Vec::with_capacity(2 * m1.len());
    for (m, q) in m1.iter().zip(x2) {
        let y = k * (h * m);
        if !(y.z.abs() > 1e-12) {
            return None;
        }
        out.push(q.x - y.x / y.z);
        out.push(q.y - y.y / y.z);
    }
    Some(out)
}

/// Levenberg-Marquardt on the three parameters from `init` (a general decomposition:
/// its yaw and the `x`, `z` components of its `t / d`). Points are undistorted pixels,
/// `x2 ~ H x1`, with intrinsics `k` for both views and the plane normal `n` in view 1.
/// Returns the refined motion and its RMS transfer error, pixels; `None` if the fit
/// diverges or the inputs are degenerate (fewer than 3 points).
pub fn refine_planar_motion(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
    k: &Matrix3<f64>,
    n: &Vector3<f64>,
    init: &PlanarMotion,
) -> Option<(PlanarMotion, f64)> {
    if x1.len() < 3 || x1.len() != x2.len() {
        return None;
    }
    let k_inv = k.try_inverse()?;
    let m1: Vec<Vector3<f64>> = x1
        .iter()
        .map(|p| k_inv * Vector3::new(p.x, p.y, 1.0))
        .collect();
    let mut p = Vector3::new(
        init.r[(0, 2)].atan2(init.r[(0, 0)]),
        init.t_over_d.x,
        init.t_over_d.z,
    );
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut r = residuals(&p, &m1, x2, k, n)?;
    let mut lambda = 1e-3;
    for _ in 0..50 {
        // Numerical Jacobian, central differences.
        let mut jac = vec![[0.0; 3]; r.len()];
        for j in 0..3 {
            let step = 1e-7 * (1.0 + p[j].abs());
            let (mut lo, mut hi) = (p, p);
            lo[j] -= step;
            hi[j] += step;
            let (rl, rh) = (
                residuals(&lo, &m1, x2, k, n)?,
                residuals(&hi, &m1, x2, k, n)?,
            );
            for (row, (a, b)) in jac.iter_mut().zip(rl.iter().zip(&rh)) {
                // d(x2 - proj)/dp = -d proj/dp; the step below solves for -J^T r.
                row[j] = (b - a) / (2.0 * step);
            }
        }
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for (row, ri) in jac.iter().zip(&r) {
            let g = Vector3::new(row[0], row[1], row[2]);
            jtj += g * g.transpose();
            jtr += g * *ri;
        }
        let before = cost(&r);
        let mut improved = false;
        for _ in 0..10 {
            let damped = jtj + Matrix3::from_diagonal(&jtj.diagonal()) * lambda;
            let Some(delta) = damped.try_inverse().map(|inv| -(inv * jtr)) else {
                break;
            };
            let trial = p + delta;
            if let Some(rt) = residuals(&trial, &m1, x2, k, n) {
                if cost(&rt) < before {
                    (p, r) = (trial, rt);
                    lambda = (lambda * 0.3).max(1e-12);
                    improved = true;
                    if delta.norm() < 1e-12 {
                        break;
                    }
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved || (before - cost(&r)) < 1e-14 * before.max(1e-30) {
            break;
        }
    }
    let rms = (cost(&r) / x1.len() as f64).sqrt();
    rms.is_finite().then(|| (motion(&p, n), rms))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact correspondences from a known planar motion are fitted back from a
    /// perturbed start.
    #[test]
    fn a_planar_motion_is_recovered_from_a_perturbed_start() {
        let k = Matrix3::new(185.0, 0.0, 319.5, 0.0, 185.0, 239.5, 0.0, 0.0, 1.0);
        let n = Vector3::new(0.05, 0.0, 1.0).normalize();
        let truth = Vector3::new(0.3, -0.12, -0.4);
        let h = yaw(truth.x) + Vector3::new(truth.y, 0.0, truth.z) * n.transpose();
        let mut x1 = vec![];
        let mut x2 = vec![];
        for i in 0..7 {
            for j in 0..5 {
                // Points on the plane n^T X = 1.
                let (u, v) = (-0.2 + 0.06 * f64::from(i), -0.1 + 0.05 * f64::from(j));
                let z = 1.0 / (n.x * u + n.y * v + n.z);
                let m = Vector3::new(u * z, v * z, z);
                let p1 = k * m;
                let p2 = k * (h * m);
                x1.push(Point2::new(p1.x / p1.z, p1.y / p1.z));
                x2.push(Point2::new(p2.x / p2.z, p2.y / p2.z));
            }
        }
        let init = motion(&Vector3::new(0.25, -0.1, -0.35), &n);
        let (m, rms) = refine_planar_motion(&x1, &x2, &k, &n, &init).unwrap();
        assert!(rms < 1e-6, "{rms}");
        assert!((m.r[(0, 2)].atan2(m.r[(0, 0)]) - truth.x).abs() < 1e-8);
        assert!((m.t_over_d - Vector3::new(truth.y, 0.0, truth.z)).norm() < 1e-8);
    }
}
