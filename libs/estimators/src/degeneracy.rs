//! Which two-view model the correspondences support: a planar point set leaves the
//! fundamental matrix undetermined (the 8-point design matrix has rank 6, Hartley and
//! Zisserman 11.9), and a pure rotation leaves no baseline (Remark 1's case).

use crate::fundamental::design_row;
use crate::homography::{dlt, transfer_error_sq};
use crate::linear::singular_values_9;
use crate::normalize::{apply, hartley};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// What the point configuration supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Configuration {
    /// General: estimate `F` (or the planar-motion `F`).
    General,
    /// All points on one plane (or the motion is a pure rotation): `F` is undetermined;
    /// take the homography path.
    Planar,
    /// Fewer than 8 finite correspondences.
    TooFew,
}

/// Ratio of the 7th to the 1st singular value of the normalised design matrix: near
/// zero when the points are coplanar (rank 6), of order `noise / spread` otherwise.
pub fn rank_7_ratio(x1: &[Point2<f64>], x2: &[Point2<f64>]) -> Option<f64> {
    if x1.len() < 8 || x1.len() != x2.len() {
        return None;
    }
    let (t1, t2) = (hartley(x1)?, hartley(x2)?);
    let rows: Vec<[f64; 9]> = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| design_row(&apply(&t1, a), &apply(&t2, b)))
        .collect();
    let s = singular_values_9(&rows)?;
    (s.len() >= 7 && s[0] > 0.0).then(|| s[6] / s[0])
}

/// Classifies the correspondences. They count as planar when one homography explains
/// them to within `threshold_px` (RMS of the per-image transfer error): the robust,
/// noise-aware form of the rank-6 test, whose singular-value ratio is reported by
/// [`rank_7_ratio`] for diagnostics.
pub fn classify(x1: &[Point2<f64>], x2: &[Point2<f64>], threshold_px: f64) -> Configuration {
    let finite = |p: &Point2<f64>| p.x.is_finite() && p.y.is_finite();
    if x1.len() != x2.len() || x1.iter().chain(x2).any(|p| !finite(p)) || x1.len() < 8 {
        return Configuration::TooFew;
    }
    let Some(h) = dlt(x1, x2) else {
        return Configuration::General;
    };
    let Some(h_inv) = h.try_inverse() else {
        return Configuration::General;
    };
    let rms = (x1
        .iter()
        .zip(x2)
        .map(|(a, b)| 0.5 * transfer_error_sq(&h, &h_inv, a, b))
        .sum::<f64>()
        / x1.len() as f64)
        .sqrt();
    if rms <= threshold_px {
        Configuration::Planar
    } else {
        Configuration::General
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::random_scene;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn a_chessboard_is_planar_and_a_point_cloud_is_not() {
        let k = Matrix3::new(520.0, 0.0, 320.0, 0.0, 520.0, 240.0, 0.0, 0.0, 1.0);
        let r = nalgebra::Rotation3::from_euler_angles(0.0, 0.1, 0.0).into_inner();
        let t = Vector3::new(0.4, 0.0, 0.1);
        let (mut x1, mut x2) = (vec![], vec![]);
        for i in 0..9 {
            for j in 0..6 {
                let p = Vector3::new(
                    -0.8 + 0.2 * f64::from(i),
                    -0.5 + 0.2 * f64::from(j),
                    3.0 + 0.1 * f64::from(i),
                );
                let (a, b) = (k * p, k * (r * p + t));
                x1.push(Point2::new(a.x / a.z, a.y / a.z));
                x2.push(Point2::new(b.x / b.z, b.y / b.z));
            }
        }
        assert_eq!(classify(&x1, &x2, 0.5), Configuration::Planar);
        assert!(rank_7_ratio(&x1, &x2).unwrap() < 1e-9);
        let cloud = random_scene(40, 0.3, 0.0, 2);
        assert_eq!(classify(&cloud.x1, &cloud.x2, 0.5), Configuration::General);
        assert!(rank_7_ratio(&cloud.x1, &cloud.x2).unwrap() > 1e-4);
    }

    #[test]
    fn nan_or_too_few_points_are_reported() {
        let s = random_scene(10, 0.0, 0.0, 1);
        let mut x1 = s.x1.clone();
        x1[3].x = f64::NAN;
        assert_eq!(classify(&x1, &s.x2, 0.5), Configuration::TooFew);
        assert_eq!(classify(&s.x1[..5], &s.x2[..5], 0.5), Configuration::TooFew);
    }
}
