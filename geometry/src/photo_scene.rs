//! A non-planar scene of photographs: vertical rectangular walls at different depths,
//! each covered by one image file. The natural-feature path (ORB matches, then the
//! fundamental matrix) measures it; nothing in it is a fiducial. The walls stand at
//! different depths so that the points are not on one plane and `F` is determined
//! whenever there is a baseline (a single wall is Remark 1's planar case).

use crate::Point3;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use thiserror::Error;

/// Most walls a photo scene may hold (each is one perspective warp per frame).
pub const MAX_PHOTO_WALLS: usize = 8;

/// Why a photo scene is not usable.
#[derive(Debug, Error, PartialEq)]
pub enum PhotoSceneError {
    /// No wall at all.
    #[error("a photo scene needs at least one wall")]
    NoWalls,
    /// More walls than [`MAX_PHOTO_WALLS`].
    #[error("{0} walls: at most {MAX_PHOTO_WALLS}")]
    TooManyWalls(usize),
    /// A size or position that is not finite and positive where it must be.
    #[error("wall {0}: width_m and height_m must be finite and positive, centre_m finite")]
    BadSize(usize),
    /// The facing direction has no horizontal length.
    #[error("wall {0}: facing must be a non-zero horizontal direction")]
    BadFacing(usize),
    /// No image file named.
    #[error("wall {0}: image must name an image file")]
    NoImage(usize),
}

/// A vertical rectangle covered by one photograph, its top edge the image's top row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhotoWall {
    /// The wall's centre in the world, metres (`z` is the height above the camera).
    pub centre_m: [f64; 3],
    /// Horizontal direction `(x, y)` the photograph faces (towards the viewer).
    /// Default `(0, -1)`: facing the desired camera, which looks along `+y`.
    #[serde(default = "facing_the_goal")]
    pub facing: [f64; 2],
    /// Width, metres: the image's full width is stretched to it.
    pub width_m: f64,
    /// Height, metres: the image's full height is stretched to it.
    pub height_m: f64,
    /// The photograph (any format OpenCV reads; read as 8-bit gray). A relative path
    /// is taken from the working directory, as `[scene] calibration_file` is.
    pub image: PathBuf,
}

fn facing_the_goal() -> [f64; 2] {
    [0.0, -1.0]
}

/// The walls of photographs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhotoScene {
    /// The walls, in any order (the renderer sorts them by distance every frame).
    pub walls: Vec<PhotoWall>,
}

impl PhotoWall {
    /// The wall's corners in the world: top-left, top-right, bottom-right,
    /// bottom-left as seen from the front (the photograph's own corners).
    pub fn corners(&self) -> [Point3; 4] {
        let n = Vector3::new(self.facing[0], self.facing[1], 0.0).normalize();
        // Seen from the front (looking along -n), `right` is to the viewer's right.
        let right = Vector3::z().cross(&n).normalize();
        let up = Vector3::z();
        let centre = Point3::from(self.centre_m);
        let (hw, hh) = (self.width_m / 2.0, self.height_m / 2.0);
        let c = |a: f64, b: f64| centre + right * a + up * b;
        [c(-hw, hh), c(hw, hh), c(hw, -hh), c(-hw, -hh)]
    }
}

impl PhotoScene {
    /// Checks every wall (the image files are read, and so checked, by the renderer).
    pub fn validate(&self) -> Result<(), PhotoSceneError> {
        if self.walls.is_empty() {
            return Err(PhotoSceneError::NoWalls);
        }
        if self.walls.len() > MAX_PHOTO_WALLS {
            return Err(PhotoSceneError::TooManyWalls(self.walls.len()));
        }
        for (i, w) in self.walls.iter().enumerate() {
            let positive = |v: f64| v.is_finite() && v > 0.0;
            if !(positive(w.width_m)
                && positive(w.height_m)
                && w.centre_m.iter().all(|c| c.is_finite()))
            {
                return Err(PhotoSceneError::BadSize(i));
            }
            if !(w.facing.iter().all(|c| c.is_finite()) && w.facing[0].hypot(w.facing[1]) > 1e-9) {
                return Err(PhotoSceneError::BadFacing(i));
            }
            if w.image.as_os_str().is_empty() {
                return Err(PhotoSceneError::NoImage(i));
            }
        }
        Ok(())
    }

    /// The depth range of the scene seen from the desired pose (along world `y`),
    /// metres: the nearest and the farthest wall corner.
    pub fn depth_range_m(&self) -> (f64, f64) {
        self.walls
            .iter()
            .flat_map(|w| w.corners().map(|c| c.y))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                (lo.min(y), hi.max(y))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(facing: [f64; 2]) -> PhotoWall {
        PhotoWall {
            centre_m: [0.0, 10.0, 1.0],
            facing,
            width_m: 4.0,
            height_m: 2.0,
            image: "a.png".into(),
        }
    }

    #[test]
    fn a_wall_facing_the_goal_has_the_photographs_top_left_at_the_viewers_top_left() {
        let [tl, tr, br, bl] = wall([0.0, -1.0]).corners();
        // Seen from the goal (looking along +y, world x to the right).
        assert!((tl.x + 2.0).abs() < 1e-12 && (tl.z - 2.0).abs() < 1e-12);
        assert!((tr.x - 2.0).abs() < 1e-12 && (br.z - 0.0).abs() < 1e-12);
        assert!((bl.x + 2.0).abs() < 1e-12);
        assert!([tl, tr, br, bl].iter().all(|c| (c.y - 10.0).abs() < 1e-12));
    }

    #[test]
    fn bad_walls_are_refused_with_their_index() {
        let mut s = PhotoScene {
            walls: vec![wall([0.0, -1.0]), wall([0.5, -1.0])],
        };
        s.validate().unwrap();
        s.walls[1].facing = [0.0, 0.0];
        assert_eq!(s.validate(), Err(PhotoSceneError::BadFacing(1)));
        s.walls[1].facing = [0.0, -1.0];
        s.walls[0].height_m = f64::NAN;
        assert_eq!(s.validate(), Err(PhotoSceneError::BadSize(0)));
        s.walls[0].height_m = 2.0;
        s.walls[1].image = "".into();
        assert_eq!(s.validate(), Err(PhotoSceneError::NoImage(1)));
        assert_eq!(
            PhotoScene { walls: vec![] }.validate(),
            Err(PhotoSceneError::NoWalls)
        );
    }
}
