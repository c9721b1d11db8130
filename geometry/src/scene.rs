//! The observed scene: a set of 3D feature points, and a seeded generator that keeps
//! only points visible from a given set of poses.

use crate::camera::PinholeCamera;
use crate::pose::Pose2;
use crate::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a scene could not be generated.
#[derive(Debug, Error, PartialEq)]
pub enum SceneError {
    /// The sampling region is empty or not finite.
    #[error("sampling region is empty or not finite")]
    BadRegion,
    /// Too few points satisfied the visibility constraint within the draw budget.
    #[error("only {found} of {wanted} points are visible from every view after {draws} draws")]
    TooFewVisible {
        /// Points found.
        found: usize,
        /// Points requested.
        wanted: usize,
        /// Draws made.
        draws: usize,
    },
}

/// An axis-aligned box in the world frame from which scene points are drawn, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Minimum corner.
    pub min: [f64; 3],
    /// Maximum corner.
    pub max: [f64; 3],
}

/// Feature points in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The points, metres.
    pub points: Vec<Point3>,
}

impl Scene {
    /// Draws `count` points uniformly from `region` (seeded, deterministic), keeping
    /// only those whose angular margin inside `camera`'s field of view is at least
    /// `margin_deg` from every pose in `views`.
    pub fn random_visible(
        seed: u64,
        count: usize,
        region: &Region,
        camera: &PinholeCamera,
        views: &[Pose2],
        margin_deg: f64,
    ) -> Result<Self, SceneError> {
        if (0..3).any(|i| {
            !(region.min[i].is_finite()
                && region.max[i].is_finite()
                && region.min[i] < region.max[i])
        }) {
            return Err(SceneError::BadRegion);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let max_draws = 10_000 * count.max(1);
        let mut points = Vec::with_capacity(count);
        let mut draws = 0;
        while points.len() < count && draws < max_draws {
            draws += 1;
            let p = Point3::new(
                rng.random_range(region.min[0]..region.max[0]),
                rng.random_range(region.min[1]..region.max[1]),
                rng.random_range(region.min[2]..region.max[2]),
            );
            if views
                .iter()
                .all(|v| camera.fov_margin_deg(&v.camera_from_world(&p)) >= margin_deg)
            {
                points.push(p);
            }
        }
        if points.len() < count {
            return Err(SceneError::TooFewVisible {
                found: points.len(),
                wanted: count,
                draws,
            });
        }
        Ok(Self { points })
    }

    /// The smallest field-of-view margin of any point from `pose`, degrees (negative
    /// when a point is outside the image).
    pub fn min_fov_margin_deg(&self, camera: &PinholeCamera, pose: &Pose2) -> f64 {
        self.points
            .iter()
            .map(|p| camera.fov_margin_deg(&pose.camera_from_world(p)))
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DESIRED_POSE;

    #[test]
    fn generated_scenes_are_deterministic_and_visible() {
        let cam = PinholeCamera::from_horizontal_fov(120.0, 640, 480, 0.04).unwrap();
        let region = Region {
            min: [-1.0, 5.0, -0.5],
            max: [1.0, 7.0, 0.5],
        };
        let views = [DESIRED_POSE, Pose2::new(2.0, 1.0, 0.9)];
        let a = Scene::random_visible(7, 10, &region, &cam, &views, 5.0).unwrap();
        let b = Scene::random_visible(7, 10, &region, &cam, &views, 5.0).unwrap();
        assert_eq!(a, b);
        for v in &views {
            assert!(a.min_fov_margin_deg(&cam, v) >= 5.0);
        }
    }

    #[test]
    fn an_impossible_constraint_is_an_error_not_a_hang() {
        let cam = PinholeCamera::paper_kinect();
        let region = Region {
            min: [-1.0, -7.0, -0.5],
            max: [1.0, -5.0, 0.5],
        };
        let err = Scene::random_visible(1, 3, &region, &cam, &[DESIRED_POSE], 0.0).unwrap_err();
        assert!(matches!(err, SceneError::TooFewVisible { found: 0, .. }));
    }
}
