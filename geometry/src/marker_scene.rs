//! A non-planar target of uniquely identified square markers (ArUco's 4x4 dictionary)
//! on several walls: the scene of the fundamental-matrix path. Correspondences come
//! from marker ids and corner indices, so they survive partial visibility; the walls
//! stand at different depths, so the points are not on one plane and `F` is
//! determined whenever there is a baseline.

use crate::Point3;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Markers ArUco's `DICT_4X4_50` holds: ids run from 0 to 49.
pub const MAX_MARKERS: usize = 50;

/// One marker: its dictionary id and its four corners in the world (metres), in
/// ArUco's order (top-left, top-right, bottom-right, bottom-left as seen from the front).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Dictionary id.
    pub id: i32,
    /// Corners in the world frame.
    pub corners: [Point3; 4],
}

/// Why a marker scene is not usable.
#[derive(Debug, Error, PartialEq)]
pub enum MarkerSceneError {
    /// No wall, or a wall without markers.
    #[error("wall {0}: needs at least one column and one row of markers")]
    EmptyWall(usize),
    /// A size or position that is not finite and positive where it must be.
    #[error("wall {0}: marker_m and pitch_m must be finite and positive, pitch_m >= marker_m, centre_m finite")]
    BadSize(usize),
    /// The facing direction has no horizontal length.
    #[error("wall {0}: facing must be a non-zero horizontal direction")]
    BadFacing(usize),
    /// More markers than the dictionary has ids.
    #[error("{0} markers: the 4x4 dictionary has {MAX_MARKERS} ids")]
    TooManyMarkers(usize),
    /// No wall at all.
    #[error("a marker scene needs at least one wall")]
    NoWalls,
}

/// A vertical wall of `columns x rows` markers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerWall {
    /// The wall's centre in the world, metres (`z` is the height above the camera).
    pub centre_m: [f64; 3],
    /// Horizontal direction `(x, y)` the markers face (towards the viewer). Default
    /// `(0, -1)`: facing the desired camera, which looks along `+y`.
    #[serde(default = "facing_the_goal")]
    pub facing: [f64; 2],
    /// Markers across.
    pub columns: u32,
    /// Markers up.
    pub rows: u32,
    /// Side of one marker (its black border included), metres.
    pub marker_m: f64,
    /// Distance between neighbouring markers' centres, metres.
    pub pitch_m: f64,
}

fn facing_the_goal() -> [f64; 2] {
    [0.0, -1.0]
}

/// Walls of markers, ids assigned wall by wall, row by row from the top left.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerScene {
    /// The walls.
    pub walls: Vec<MarkerWall>,
}

impl MarkerScene {
    /// Checks every wall and the id budget.
    pub fn validate(&self) -> Result<(), MarkerSceneError> {
        if self.walls.is_empty() {
            return Err(MarkerSceneError::NoWalls);
        }
        let mut total = 0usize;
        for (i, w) in self.walls.iter().enumerate() {
            if w.columns == 0 || w.rows == 0 {
                return Err(MarkerSceneError::EmptyWall(i));
            }
            let positive = |v: f64| v.is_finite() && v > 0.0;
            if !(positive(w.marker_m)
                && positive(w.pitch_m)
                && w.pitch_m >= w.marker_m
                && w.centre_m.iter().all(|c| c.is_finite()))
            {
                return Err(MarkerSceneError::BadSize(i));
            }
            if !(w.facing.iter().all(|c| c.is_finite()) && w.facing[0].hypot(w.facing[1]) > 1e-9) {
                return Err(MarkerSceneError::BadFacing(i));
            }
            total += (w.columns * w.rows) as usize;
        }
        if total > MAX_MARKERS {
            return Err(MarkerSceneError::TooManyMarkers(total));
        }
        Ok(())
    }

    /// The markers in the world.
    pub fn markers(&self) -> Vec<Marker> {
        let mut out = Vec::new();
        for w in &self.walls {
            let normal = Vector3::new(w.facing[0], w.facing[1], 0.0);
            let centre = Point3::from(w.centre_m);
            for row in 0..w.rows {
                for col in 0..w.columns {
                    let dx = (f64::from(col) - 0.5 * f64::from(w.columns - 1)) * w.pitch_m;
                    let dz = (0.5 * f64::from(w.rows - 1) - f64::from(row)) * w.pitch_m;
                    let id = out.len() as i32;
                    out.push(square(id, centre, dx, dz, normal, w.marker_m));
                }
            }
        }
        out
    }

    /// The depth range of the scene seen from the desired pose (along world `y`),
    /// metres: the nearest and the farthest marker corner.
    pub fn depth_range_m(&self) -> (f64, f64) {
        self.markers()
            .iter()
            .flat_map(|m| m.corners.iter().map(|c| c.y))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                (lo.min(y), hi.max(y))
            })
    }

    /// Nine 0.45 m markers on three walls about `distance_m` ahead of the desired
    /// pose: a back wall 0.8 m farther and two side walls angled towards the camera.
    pub fn three_walls(distance_m: f64) -> Self {
        let wall = |x: f64, depth: f64, facing: [f64; 2]| MarkerWall {
            centre_m: [x, depth, 0.0],
            facing,
            columns: 1,
            rows: 3,
            marker_m: 0.45,
            pitch_m: 0.6,
        };
        Self {
            walls: vec![
                wall(-1.2, distance_m, [0.6, -1.0]),
                wall(0.0, distance_m + 0.8, [0.0, -1.0]),
                wall(1.2, distance_m, [-0.6, -1.0]),
            ],
        }
    }
}

/// A square marker of side `side_m`, offset `(dx, dz)` from `centre` in its wall's
/// plane (right, up), facing along `normal`.
fn square(id: i32, centre: Point3, dx: f64, dz: f64, normal: Vector3<f64>, side_m: f64) -> Marker {
    let n = normal.normalize();
    let right = Vector3::z().cross(&n).normalize();
    let up = n.cross(&right).normalize();
    let h = side_m / 2.0;
    let c = |a: f64, b: f64| centre + right * (dx + a) + up * (dz + b);
    Marker {
        id,
        corners: [c(-h, h), c(h, h), c(h, -h), c(-h, -h)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_facing_the_goal_has_its_corners_in_arucos_order() {
        let s = MarkerScene {
            walls: vec![MarkerWall {
                centre_m: [0.0, 10.0, 0.0],
                facing: [0.0, -1.0],
                columns: 2,
                rows: 1,
                marker_m: 1.0,
                pitch_m: 2.0,
            }],
        };
        s.validate().unwrap();
        let m = s.markers();
        assert_eq!(m.len(), 2);
        // Seen from the goal (looking along +y, x to the right): top-left first.
        let [tl, tr, br, bl] = m[0].corners;
        assert!(tl.x < tr.x && tl.z > bl.z && (br.x - tr.x).abs() < 1e-12);
        assert!((tl.x + 1.5).abs() < 1e-12 && (tl.z - 0.5).abs() < 1e-12);
        assert!(m
            .iter()
            .all(|k| k.corners.iter().all(|c| (c.y - 10.0).abs() < 1e-12)));
        assert_eq!(s.depth_range_m(), (10.0, 10.0));
    }

    #[test]
    fn bad_walls_are_refused_with_their_index() {
        let mut s = MarkerScene::three_walls(5.0);
        s.validate().unwrap();
        s.walls[1].facing = [0.0, 0.0];
        assert_eq!(s.validate(), Err(MarkerSceneError::BadFacing(1)));
        s.walls[1].facing = [0.0, -1.0];
        s.walls[2].pitch_m = 0.1;
        assert_eq!(s.validate(), Err(MarkerSceneError::BadSize(2)));
        s.walls[2].pitch_m = 0.6;
        s.walls[0].columns = 20;
        assert_eq!(s.validate(), Err(MarkerSceneError::TooManyMarkers(66)));
    }
}
