//! Rotations as rows (as the JSON results and the wire carry them), and the angle
//! between two rotations or two directions: how a pose is reported and scored.

use nalgebra::{Matrix3, Vector3};

/// A rotation as rows, as the JSON results and the wire carry it.
pub fn rotation_rows(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
    ]
}

/// Angle between two rotations, degrees.
pub fn rotation_error_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let c = ((a * b.transpose()).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Angle between two directions, degrees.
pub fn direction_error_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a.normalize().dot(&b.normalize()))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}
