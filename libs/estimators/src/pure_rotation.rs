//! A pure rotation between two views: what explains the points when the camera only
//! turned (at the goal, or in step 1), where neither `F` nor a homography's
//! translation is defined.

use nalgebra::{Matrix3, Point2, Vector3};

/// A pure rotation whose RMS error exceeds the homography's by less than this counts
/// as explaining the corners, pixels: three times the corners' noise (about 0.1 px on
/// the rendered board).
pub const PURE_ROTATION_MARGIN_PX: f64 = 0.3;

/// The rotation `R` that best maps the rays of `x1` onto those of `x2` (orthogonal
/// Procrustes on unit rays, `K^-1 x`), and its RMS reprojection error in image 2,
/// pixels. `None` for fewer than 3 points or a singular `K`.
pub fn rotation_only_fit(
    k: &Matrix3<f64>,
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
) -> Option<(Matrix3<f64>, f64)> {
    let k_inv = k.try_inverse()?;
    if x1.len() < 3 || x1.len() != x2.len() {
        return None;
    }
    let ray = |p: &Point2<f64>| (k_inv * Vector3::new(p.x, p.y, 1.0)).normalize();
    let mut m = Matrix3::zeros();
    for (a, b) in x1.iter().zip(x2) {
        m += ray(b) * ray(a).transpose();
    }
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let d = (u * vt).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    let h = k * r * k_inv;
    let sq: f64 = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| {
            let v = h * Vector3::new(a.x, a.y, 1.0);
            (Point2::new(v.x / v.z, v.y / v.z) - b).norm_squared()
        })
        .sum();
    Some((r, (sq / x1.len() as f64).sqrt()))
}
