//! Homographies: normalised DLT, the symmetric transfer error, and the decomposition
//! with known intrinsics into rotation, translation over depth, and plane normal.

use crate::linear::null_vector_9;
use crate::normalize::{apply, hartley};
use nalgebra::{Matrix3, Point2, Vector3};

/// Normalised DLT for `x2 ~ H x1` from `n >= 4` correspondences; `H` scaled so that
/// `H[2][2]`-independent unit Frobenius norm. `None` if degenerate.
pub fn dlt(x1: &[Point2<f64>], x2: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    if x1.len() < 4 || x1.len() != x2.len() {
        return None;
    }
    let (t1, t2) = (hartley(x1)?, hartley(x2)?);
    let rows = x1.iter().zip(x2).flat_map(|(a, b)| {
        let (p, q) = (apply(&t1, a), apply(&t2, b));
        [
            [-p.x, -p.y, -1.0, 0.0, 0.0, 0.0, q.x * p.x, q.x * p.y, q.x],
            [0.0, 0.0, 0.0, -p.x, -p.y, -1.0, q.y * p.x, q.y * p.y, q.y],
        ]
    });
    let (h, _) = null_vector_9(rows)?;
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let h = t2.try_inverse()? * hn * t1;
    let norm = h.norm();
    (norm > 0.0 && norm.is_finite()).then(|| h / norm)
}

/// Squared symmetric transfer error, px^2: `d(x2, H x1)^2 + d(x1, H^-1 x2)^2`.
pub fn transfer_error_sq(
    h: &Matrix3<f64>,
    h_inv: &Matrix3<f64>,
    a: &Point2<f64>,
    b: &Point2<f64>,
) -> f64 {
    let fwd = apply(h, a);
    let bwd = apply(h_inv, b);
    let e = (fwd - b).norm_squared() + (bwd - a).norm_squared();
    if e.is_finite() {
        e
    } else {
        f64::INFINITY
    }
}

/// One physically possible decomposition of a calibrated homography
/// `H = R + t n^T / d` with `X_2 = R X_1 + t` and the plane `n^T X_1 = d` (`d > 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarMotion {
    /// Rotation from camera 1 to camera 2.
    pub r: Matrix3<f64>,
    /// Translation over the plane's distance from camera 1, `t / d`.
    pub t_over_d: Vector3<f64>,
    /// Unit plane normal in camera 1, pointing away from the camera (`n^T X > 0` for
    /// points on the plane).
    pub n: Vector3<f64>,
}

/// Decomposes `H` (pixels, `x2 ~ H x1`) with intrinsics `k1`, `k2` into the solutions
/// that put the plane in front of camera 1 and of camera 2 for every point of `x1`
/// (normalised coordinates `m = K1^-1 x1` with `n^T m > 0`). Typically two remain;
/// they differ in the normal and need a prior to choose.
///
/// Method: Ma, Soatto, Kosecka, Sastry, *An Invitation to 3-D Vision*, Sect. 5.3.3:
/// normalise `H` by its middle singular value, take the eigenvectors of `H^T H`, and
/// build the four candidate `(R, t/d, n)`.
pub fn decompose(
    h_px: &Matrix3<f64>,
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    x1: &[Point2<f64>],
) -> Vec<PlanarMotion> {
    let (Some(k1_inv), Some(k2_inv)) = (k1.try_inverse(), k2.try_inverse()) else {
        return vec![];
    };
    let mut h = k2_inv * h_px * k1;
    let sv = h.svd(false, false).singular_values;
    let mut s = [sv[0], sv[1], sv[2]];
    s.sort_by(|a, b| b.total_cmp(a));
    if !(s[1] > 0.0) {
        return vec![];
    }
    h /= s[1];
    let m1: Vec<Vector3<f64>> = x1
        .iter()
        .map(|p| k1_inv * Vector3::new(p.x, p.y, 1.0))
        .collect();
    // The sign of H is fixed by positive depth: x2^T H x1 > 0 for the points.
    let votes: f64 = m1.iter().map(|m| (h * m).z.signum()).sum();
    if votes < 0.0 {
        h = -h;
    }
    let hth = h.transpose() * h;
    let eig = nalgebra::SymmetricEigen::new(hth);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let (s1, s3) = (
        eig.eigenvalues[order[0]].max(1.0),
        eig.eigenvalues[order[2]].clamp(0.0, 1.0),
    );
    let v1 = eig.eigenvectors.column(order[0]).into_owned();
    let v2 = eig.eigenvectors.column(order[1]).into_owned();
    let v3 = eig.eigenvectors.column(order[2]).into_owned();
    let mut out = Vec::with_capacity(4);
    if s1 - s3 < 1e-12 {
        // H is a rotation: no translation, the normal is undefined (pure rotation).
        let r = h;
        let svd = r.svd(true, true);
        if let (Some(u), Some(vt)) = (svd.u, svd.v_t) {
            out.push(PlanarMotion {
                r: u * vt,
                t_over_d: Vector3::zeros(),
                n: Vector3::z(),
            });
        }
        return out;
    }
    let (a, b, c) = ((1.0 - s3).sqrt(), (s1 - 1.0).sqrt(), (s1 - s3).sqrt());
    for u in [(a * v1 + b * v3) / c, (a * v1 - b * v3) / c] {
        let hv2 = h * v2;
        let hu = h * u;
        let u_mat = Matrix3::from_columns(&[v2, u, v2.cross(&u)]);
        let w_mat = Matrix3::from_columns(&[hv2, hu, hv2.cross(&hu)]);
        let r = w_mat * u_mat.transpose();
        let n = v2.cross(&u);
        let t = (h - r) * n;
        for sign in [1.0, -1.0] {
            let (n, t) = (n * sign, t * sign);
            // In front of camera 1: n^T m > 0 for every point.
            if m1.iter().all(|m| n.dot(m) > 0.0) {
                // In front of camera 2: depth ratio 1 + n^T R^T t > 0.
                if 1.0 + n.dot(&(r.transpose() * t)) > 0.0 {
                    out.push(PlanarMotion {
                        r,
                        t_over_d: t,
                        n: n.normalize(),
                    });
                }
            }
        }
    }
    out
}

/// The decomposition of `h_px` (`x2 ~ H x1`, pixels) for a known plane normal `n`
/// (camera 1, pointing away from it): unique. [`decompose`] has two physically valid
/// solutions, told apart by their normals; as `t` turns parallel to `n` (a camera
/// moving along the desired optical axis, as at the end of step 2, where `e_du` is
/// zero) the two normals meet and noise picks either: in the pipeline `e_du` jumped
/// between +1 and -1 mm for 1 s where it was 0.2 mm, and the run ended 8 cm off.
///
/// `H = lambda (R + t n^T)`: on the plane's directions `u` (orthogonal to `n`)
/// `H u = lambda R u`, so `R` is the rotation that best maps an orthonormal pair of
/// them to their images (Procrustes), and `t = H n / lambda - R n`. `x1` fixes the
/// sign of `H` (positive depths). `None` for singular input.
pub fn decompose_with_normal(
    h_px: &Matrix3<f64>,
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    x1: &[Point2<f64>],
    n: &Vector3<f64>,
) -> Option<PlanarMotion> {
    let (k1_inv, k2_inv) = (k1.try_inverse()?, k2.try_inverse()?);
    let mut h = k2_inv * h_px * k1;
    let votes: f64 = x1
        .iter()
        .map(|p| (h * (k1_inv * Vector3::new(p.x, p.y, 1.0))).z.signum())
        .sum();
    if votes < 0.0 {
        h = -h;
    }
    let n = n.try_normalize(1e-12)?;
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u1 = n.cross(&helper).normalize();
    let u2 = n.cross(&u1);
    let (a1, a2) = (h * u1, h * u2);
    let lambda = (0.5 * (a1.norm_squared() + a2.norm_squared())).sqrt();
    if !(lambda > 1e-12) {
        return None;
    }
    let (a1, a2) = (a1 / lambda, a2 / lambda);
    let target = Matrix3::from_columns(&[a1, a2, a1.cross(&a2)]);
    let basis = Matrix3::from_columns(&[u1, u2, n]);
    let svd = (target * basis.transpose()).svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    let t = h * n / lambda - r * n;
    Some(PlanarMotion { r, t_over_d: t, n })
}

/// The pose of a plane seen by one camera, from the homography `x ~ H [X, Y, 1]^T` that
/// maps plane coordinates to pixels (Zhang's method): the plane normal in the camera
/// frame, pointing away from the camera. Scale-free: the plane's unit may be arbitrary.
pub fn plane_normal_from_model(h_model: &Matrix3<f64>, k: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let a = k.try_inverse()? * h_model;
    let (r1, r2, t) = (
        a.column(0).into_owned(),
        a.column(1).into_owned(),
        a.column(2).into_owned(),
    );
    let lambda = 1.0 / r1.norm();
    let sign = if t.z * lambda < 0.0 { -1.0 } else { 1.0 };
    let n = (r1 * lambda * sign)
        .cross(&(r2 * lambda * sign))
        .normalize();
    // Orient the normal away from the camera: towards the plane's points.
    let towards = t * sign;
    Some(if n.dot(&towards) < 0.0 { -n } else { n })
}

/// The DLT as a robust [`crate::robust::Solver`], scored by the symmetric transfer
/// error (half of it, so that the threshold reads as a per-image pixel distance).
pub struct HomographySolver<'a> {
    /// Points in image 1, pixels.
    pub x1: &'a [Point2<f64>],
    /// Points in image 2, pixels.
    pub x2: &'a [Point2<f64>],
}

/// A homography with its inverse, for the symmetric error.
#[derive(Debug, Clone, Copy)]
pub struct HomographyModel {
    /// `x2 ~ H x1`.
    pub h: Matrix3<f64>,
    /// `H^-1`.
    pub h_inv: Matrix3<f64>,
}

impl crate::robust::Solver for HomographySolver<'_> {
    type Model = HomographyModel;
    const SAMPLE: usize = 4;

    fn count(&self) -> usize {
        self.x1.len().min(self.x2.len())
    }

    fn fit(&self, idx: &[usize]) -> Option<HomographyModel> {
        let (a, b) = crate::robust::gather(self.x1, self.x2, idx);
        let h = dlt(&a, &b)?;
        Some(HomographyModel {
            h,
            h_inv: h.try_inverse()?,
        })
    }

    fn residual_sq(&self, m: &HomographyModel, i: usize) -> f64 {
        0.5 * transfer_error_sq(&m.h, &m.h_inv, &self.x1[i], &self.x2[i])
    }
}

/// Refines `H` on the given correspondences by Levenberg-Marquardt on the symmetric
/// transfer error (8 parameters, `H[2][2]` fixed after normalising by it), as OpenCV's
/// `findHomography` refines its DLT. Returns the input if it cannot improve it.
pub fn refine(h0: &Matrix3<f64>, x1: &[Point2<f64>], x2: &[Point2<f64>]) -> Matrix3<f64> {
    use nalgebra::{SMatrix, SVector};
    if x1.len() < 4 || x1.len() != x2.len() || h0[(2, 2)].abs() < 1e-12 {
        return *h0;
    }
    let to_params =
        |h: &Matrix3<f64>| SVector::<f64, 8>::from_fn(|i, _| h[(i / 3, i % 3)] / h[(2, 2)]);
    let to_h =
        |p: &SVector<f64, 8>| Matrix3::new(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], 1.0);
    let residuals = |p: &SVector<f64, 8>| -> Option<Vec<f64>> {
        let h = to_h(p);
        let hi = h.try_inverse()?;
        let mut r = Vec::with_capacity(4 * x1.len());
        for (a, b) in x1.iter().zip(x2) {
            let f = apply(&h, a) - b;
            let g = apply(&hi, b) - a;
            r.extend_from_slice(&[f.x, f.y, g.x, g.y]);
        }
        r.iter().all(|v| v.is_finite()).then_some(r)
    };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut p = to_params(h0);
    let Some(mut r) = residuals(&p) else {
        return *h0;
    };
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    for _ in 0..30 {
        // Numeric Jacobian: 8 columns of finite differences.
        let mut jtj = SMatrix::<f64, 8, 8>::zeros();
        let mut jtr = SVector::<f64, 8>::zeros();
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(8);
        for k in 0..8 {
            let step = 1e-7 * p[k].abs().max(1e-7);
            let mut q = p;
            q[k] += step;
            let Some(rq) = residuals(&q) else {
                return to_h(&p);
            };
            cols.push(rq.iter().zip(&r).map(|(a, b)| (a - b) / step).collect());
        }
        for i in 0..8 {
            for j in 0..8 {
                jtj[(i, j)] = cols[i].iter().zip(&cols[j]).map(|(a, b)| a * b).sum();
            }
            jtr[i] = cols[i].iter().zip(&r).map(|(a, b)| a * b).sum();
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut damped = jtj;
            for i in 0..8 {
                damped[(i, i)] *= 1.0 + lambda;
            }
            let Some(delta) = damped.cholesky().map(|ch| ch.solve(&(-jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let q = p + delta;
            if let Some(rq) = residuals(&q) {
                let cq = cost(&rq);
                if cq < c {
                    (p, r, c) = (q, rq, cq);
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = true;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved || c < 1e-18 {
            break;
        }
    }
    let h = to_h(&p);
    h / h.norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Rotation3;

    fn k() -> Matrix3<f64> {
        Matrix3::new(518.0, 0.0, 314.0, 0.0, 518.0, 249.0, 0.0, 0.0, 1.0)
    }

    /// A tilted plane 2 m away seen from two views.
    /// Points in both views, rotation, `t / d` and normal.
    type PlaneViews = (
        Vec<Point2<f64>>,
        Vec<Point2<f64>>,
        Matrix3<f64>,
        Vector3<f64>,
        Vector3<f64>,
    );

    fn plane_views() -> PlaneViews {
        let r = Rotation3::from_euler_angles(0.02, -0.06, 0.03).into_inner();
        let t = Vector3::new(0.09, -0.003, 0.012);
        let n = Vector3::new(0.2, -0.1, 1.0).normalize();
        let d = 2.0;
        let (mut x1, mut x2) = (vec![], vec![]);
        for i in 0..9 {
            for j in 0..6 {
                // A point on the plane n^T X = d.
                let (u, v) = (-0.4 + 0.1 * f64::from(i), -0.25 + 0.1 * f64::from(j));
                let ray = Vector3::new(u, v, 1.0);
                let x = ray * (d / n.dot(&ray));
                let (a, b) = (k() * x, k() * (r * x + t));
                x1.push(Point2::new(a.x / a.z, a.y / a.z));
                x2.push(Point2::new(b.x / b.z, b.y / b.z));
            }
        }
        (x1, x2, r, t / d, n)
    }

    #[test]
    fn dlt_and_decomposition_recover_the_motion_and_the_normal() {
        let (x1, x2, r, t_over_d, n) = plane_views();
        let h = dlt(&x1, &x2).unwrap();
        let h_inv = h.try_inverse().unwrap();
        assert!(x1
            .iter()
            .zip(&x2)
            .all(|(a, b)| transfer_error_sq(&h, &h_inv, a, b) < 1e-16));
        let sols = decompose(&h, &k(), &k(), &x1);
        assert!(
            !sols.is_empty() && sols.len() <= 2,
            "{} solutions",
            sols.len()
        );
        let best = sols
            .iter()
            .max_by(|a, b| a.n.dot(&n).total_cmp(&b.n.dot(&n)))
            .unwrap();
        assert_relative_eq!(best.r, r, epsilon = 1e-9);
        assert_relative_eq!(best.t_over_d, t_over_d, epsilon = 1e-9);
        assert_relative_eq!(best.n, n, epsilon = 1e-9);
    }

    #[test]
    fn the_known_normal_decomposition_recovers_the_motion_where_t_is_along_n() {
        let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0);
        let n = Vector3::new(0.05, -0.02, 1.0).normalize();
        let (s, c) = 0.3f64.sin_cos();
        let r = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
        // t nearly along n: the case where the two generic solutions meet.
        for t in [
            n * -0.4 + Vector3::new(0.003, 0.0, 0.0),
            Vector3::new(0.2, 0.01, -0.3),
        ] {
            let h_e = r + t * n.transpose();
            let h_px = k * h_e * k.try_inverse().unwrap() * 2.5;
            let x1 = vec![Point2::new(300.0, 200.0), Point2::new(350.0, 260.0)];
            let m = decompose_with_normal(&h_px, &k, &k, &x1, &n).unwrap();
            assert!((m.r - r).norm() < 1e-9, "{}", m.r);
            assert!((m.t_over_d - t).norm() < 1e-9, "{} against {t}", m.t_over_d);
        }
    }
}
