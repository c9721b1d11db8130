//! Hartley's normalisation: centroid to the origin, mean distance `sqrt(2)`.

use nalgebra::{Matrix3, Point2};

/// The similarity `T` with `T x` normalised, for a point set. `None` for an empty set,
/// a non-finite point, or points that all coincide.
pub fn hartley(points: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    if points.is_empty() || points.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return None;
    }
    let n = points.len() as f64;
    let (cx, cy) = (
        points.iter().map(|p| p.x).sum::<f64>() / n,
        points.iter().map(|p| p.y).sum::<f64>() / n,
    );
    let mean_dist = points
        .iter()
        .map(|p| (p.x - cx).hypot(p.y - cy))
        .sum::<f64>()
        / n;
    if !(mean_dist > 1e-12) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean_dist;
    Some(Matrix3::new(
        s,
        0.0,
        -s * cx,
        0.0,
        s,
        -s * cy,
        0.0,
        0.0,
        1.0,
    ))
}

/// Applies a projective transform to a point.
pub fn apply(t: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
    let h = t * nalgebra::Vector3::new(p.x, p.y, 1.0);
    Point2::new(h.x / h.z, h.y / h.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn normalised_points_are_centred_with_mean_distance_root_two() {
        let pts = [
            Point2::new(10.0, 20.0),
            Point2::new(30.0, 25.0),
            Point2::new(12.0, 40.0),
        ];
        let t = hartley(&pts).unwrap();
        let q: Vec<_> = pts.iter().map(|p| apply(&t, p)).collect();
        assert_abs_diff_eq!(q.iter().map(|p| p.x).sum::<f64>(), 0.0, epsilon = 1e-12);
        assert_abs_diff_eq!(
            q.iter().map(|p| p.coords.norm()).sum::<f64>() / 3.0,
            2f64.sqrt(),
            epsilon = 1e-12
        );
        assert!(hartley(&[Point2::new(1.0, 1.0), Point2::new(1.0, 1.0)]).is_none());
        assert!(hartley(&[Point2::new(f64::NAN, 1.0)]).is_none());
    }
}
