//! Seeded synthetic two-view scenes with ground truth, for tests and benchmarks.

use crate::fundamental;
use nalgebra::{Matrix3, Point2, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Two views of a random non-planar point cloud.
#[derive(Debug, Clone)]
pub struct StereoScene {
    /// Points in image 1, pixels.
    pub x1: Vec<Point2<f64>>,
    /// Points in image 2, pixels (the same order).
    pub x2: Vec<Point2<f64>>,
    /// Whether each correspondence is an injected outlier.
    pub outlier: Vec<bool>,
    /// The intrinsics of both cameras.
    pub k: Matrix3<f64>,
    /// `X_2 = R X_1 + t`.
    pub r: Matrix3<f64>,
    /// `X_2 = R X_1 + t`.
    pub t: Vector3<f64>,
    /// The true fundamental matrix, `x2^T F x1 = 0`.
    pub f_true: Matrix3<f64>,
    /// Homogeneous epipole in image 1 (camera 2's centre).
    pub epipole1: Vector3<f64>,
    /// Homogeneous epipole in image 2 (camera 1's centre).
    pub epipole2: Vector3<f64>,
}

/// `n` points 3-8 m in front of camera 1, camera 2 moved 0.3-0.6 m and turned up to
/// about 11 degrees; Gaussian noise of `noise_px` on every coordinate; a fraction
/// `outlier_ratio` of the correspondences replaced by random pixels.
pub fn random_scene(n: usize, noise_px: f64, outlier_ratio: f64, seed: u64) -> StereoScene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let k = Matrix3::new(520.0, 0.0, 320.0, 0.0, 520.0, 240.0, 0.0, 0.0, 1.0);
    let r = Rotation3::from_euler_angles(
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.2..0.2),
        rng.random_range(-0.05..0.05),
    )
    .into_inner();
    // A baseline of 0.3-0.6 m: shorter ones leave F weakly determined by 0.5 px noise.
    let dir = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-0.15..0.15),
        rng.random_range(-0.5..0.5),
    );
    let t = dir.normalize() * rng.random_range(0.3..0.6);
    let noise = Normal::new(0.0, noise_px.max(1e-300)).ok();
    let mut out = StereoScene {
        x1: vec![],
        x2: vec![],
        outlier: vec![],
        k,
        r,
        t,
        f_true: Matrix3::zeros(),
        epipole1: Vector3::zeros(),
        epipole2: Vector3::zeros(),
    };
    while out.x1.len() < n {
        let p = Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-1.5..1.5),
            rng.random_range(3.0..8.0),
        );
        let q = r * p + t;
        let (a, b) = (k * p, k * q);
        let (mut u1, mut u2) = (
            Point2::new(a.x / a.z, a.y / a.z),
            Point2::new(b.x / b.z, b.y / b.z),
        );
        if q.z <= 0.1
            || ![u1, u2]
                .iter()
                .all(|u| (0.0..640.0).contains(&u.x) && (0.0..480.0).contains(&u.y))
        {
            continue;
        }
        if let (Some(nz), true) = (noise, noise_px > 0.0) {
            for u in [&mut u1, &mut u2] {
                u.x += nz.sample(&mut rng);
                u.y += nz.sample(&mut rng);
            }
        }
        let is_outlier = rng.random::<f64>() < outlier_ratio;
        if is_outlier {
            u2 = Point2::new(rng.random_range(0.0..640.0), rng.random_range(0.0..480.0));
        }
        out.x1.push(u1);
        out.x2.push(u2);
        out.outlier.push(is_outlier);
    }
    let tx = Matrix3::new(0.0, -t.z, t.y, t.z, 0.0, -t.x, -t.y, t.x, 0.0);
    let k_inv = k.try_inverse().unwrap_or_else(Matrix3::identity);
    let f = k_inv.transpose() * tx * r * k_inv;
    out.f_true = f / f.norm();
    out.epipole1 = k * (-(r.transpose() * t));
    out.epipole2 = k * t;
    debug_assert!(fundamental::sampson_sq(&out.f_true, &out.x1[0], &out.x2[0]).is_finite());
    out
}

/// Two views (centred pixels, focal lengths `fx_px`, `fy_px`) of `count` points drawn
/// from `rng` 4-9 m in front of camera 1, the second camera at `X_2 = R X_1 + t`;
/// points closer than 1 m to camera 2 are redrawn. Gaussian noise of `noise_px` on
/// every coordinate, drawn from `rng` after each point.
pub fn planar_motion_views(
    rng: &mut ChaCha8Rng,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    count: usize,
    noise_px: f64,
    (fx_px, fy_px): (f64, f64),
) -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
    let noise = Normal::new(0.0, noise_px.max(1e-300)).ok();
    let (mut x1, mut x2) = (vec![], vec![]);
    while x1.len() < count {
        let p = Vector3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(4.0..9.0),
        );
        let q = r * p + t;
        if q.z < 1.0 {
            continue;
        }
        let mut jitter = || match (noise, noise_px > 0.0) {
            (Some(n), true) => n.sample(rng),
            _ => 0.0,
        };
        x1.push(Point2::new(
            fx_px * p.x / p.z + jitter(),
            fy_px * p.y / p.z + jitter(),
        ));
        x2.push(Point2::new(
            fx_px * q.x / q.z + jitter(),
            fy_px * q.y / q.z + jitter(),
        ));
    }
    (x1, x2)
}
