//! The sections every process shares: the iceoryx2 prefix and the scene (camera model,
//! target, and for simulation the robot's initial pose).

use crate::load::{check_range, InvalidKey};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use vs_geometry::{ChessboardTarget, MarkerScene, PhotoScene, PinholeCamera, Pose2};
use vs_ipc_types::{MAX_HEIGHT_PX, MAX_WIDTH_PX};

/// `[iceoryx]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IceoryxConfig {
    /// Prefix of every iceoryx2 resource: deployments (and tests) with different
    /// prefixes never see each other. Default `iox2_`, iceoryx2's own.
    pub prefix: String,
}

impl Default for IceoryxConfig {
    fn default() -> Self {
        Self {
            prefix: "iox2_".into(),
        }
    }
}

/// The robot's initial pose in a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialPose {
    /// World `x`, metres.
    pub x_m: f64,
    /// World `y`, metres.
    pub y_m: f64,
    /// Heading as a multiple of pi (the paper's notation: `0.3` is `0.3 pi`).
    pub theta_over_pi: f64,
}

impl InitialPose {
    /// As a pose.
    pub fn pose(&self) -> Pose2 {
        Pose2::new(
            self.x_m,
            self.y_m,
            self.theta_over_pi * std::f64::consts::PI,
        )
    }
}

/// `[scene]`: what the camera sees, and where a simulated robot starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneConfig {
    /// The camera model (intrinsics, image size, metric focal distance of the laws).
    pub camera: PinholeCamera,
    /// An OpenCV calibration of a real camera (`M1`/`D1`, or `camera_matrix`/
    /// `distortion_coefficients`). When set, the camera process stamps frames with its
    /// `K` and vision undistorts the feature points with it; `camera` then gives only
    /// the image size and the metric focal distance (its `fx_px` .. `cy_px` are not
    /// used). Unset: `camera` is exact and distortion-free (the simulated camera).
    pub calibration_file: Option<PathBuf>,
    /// The chessboard target (rendered by the simulated camera unless `markers` is
    /// set; measured by vision with `[vision] target = "chessboard"`).
    pub target: ChessboardTarget,
    /// A non-planar scene of ArUco markers on walls at different depths
    /// ([`MarkerScene`]). When set, the simulated camera renders it instead of the
    /// board, and vision measures it with `[vision] target = "markers"` or
    /// `"natural"`. Unset by default.
    pub markers: Option<MarkerScene>,
    /// A non-planar scene of real photographs on walls ([`PhotoScene`]), for the
    /// natural-feature path (`[vision] target = "natural"`). When set, the simulated
    /// camera renders it instead of the board or the markers (it excludes
    /// `markers`). Unset by default.
    pub photos: Option<PhotoScene>,
    /// Initial pose of the simulated robot.
    pub initial_pose: InitialPose,
}

impl Default for SceneConfig {
    /// A 120-degree 640x480 camera (`f_x = 184.8 px`), a board of 7x5 inner corners
    /// and 0.65 m squares 14 m ahead of the goal (`configs/sim.toml`'s), and the
    /// paper's Table 1 start `(2, 1, 0.3 pi)`.
    ///
    /// The paper's Kinect `K` (eq. 34, `f_x = 620.7 px`, 54.5 degrees across) cannot
    /// be used from that start: the target sits 50 degrees to the robot's left there,
    /// outside a 27-degree half-field. The board's placement was chosen with
    /// `cargo run --release -p vs-sim --example board_search`.
    fn default() -> Self {
        Self {
            camera: PinholeCamera::wide_120(),
            calibration_file: None,
            markers: None,
            photos: None,
            target: ChessboardTarget::DEFAULT_BOARD,
            initial_pose: InitialPose {
                x_m: 2.0,
                y_m: 1.0,
                theta_over_pi: 0.3,
            },
        }
    }
}

impl SceneConfig {
    /// Checks the camera, the target and the pose.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        let c = &self.camera;
        PinholeCamera::new(
            c.fx_px,
            c.fy_px,
            c.cx_px,
            c.cy_px,
            c.width_px,
            c.height_px,
            c.focal_length_m,
        )
        .map_err(|e| InvalidKey::new("scene.camera", e.to_string()))?;
        if c.width_px > MAX_WIDTH_PX || c.height_px > MAX_HEIGHT_PX {
            return Err(InvalidKey::new(
                "scene.camera",
                format!(
                    "{}x{} exceeds the {MAX_WIDTH_PX}x{MAX_HEIGHT_PX} frame buffer",
                    c.width_px, c.height_px
                ),
            ));
        }
        self.target
            .validate()
            .map_err(|e| InvalidKey::new("scene.target", e.to_string()))?;
        check_range("scene.initial_pose.x_m", self.initial_pose.x_m, -1e3, 1e3)?;
        check_range("scene.initial_pose.y_m", self.initial_pose.y_m, -1e3, 1e3)?;
        check_range(
            "scene.initial_pose.theta_over_pi",
            self.initial_pose.theta_over_pi,
            -2.0,
            2.0,
        )?;
        if let Some(p) = &self.photos {
            if self.markers.is_some() {
                return Err(InvalidKey::new(
                    "scene.photos",
                    "a scene has photos or markers, not both",
                ));
            }
            p.validate()
                .map_err(|e| InvalidKey::new("scene.photos", e.to_string()))?;
            let (nearest_m, _) = p.depth_range_m();
            if self.initial_pose.y_m >= nearest_m {
                return Err(InvalidKey::new(
                    "scene.initial_pose.y_m",
                    format!("must lie in front of the nearest wall (y below {nearest_m} m)"),
                ));
            }
            return Ok(());
        }
        if let Some(m) = &self.markers {
            m.validate()
                .map_err(|e| InvalidKey::new("scene.markers", e.to_string()))?;
            let (nearest_m, _) = m.depth_range_m();
            if self.initial_pose.y_m >= nearest_m {
                return Err(InvalidKey::new(
                    "scene.initial_pose.y_m",
                    format!("must lie in front of the nearest marker (y below {nearest_m} m)"),
                ));
            }
            return Ok(());
        }
        if self.initial_pose.y_m >= self.target.centre_m[1] {
            return Err(InvalidKey::new(
                "scene.initial_pose.y_m",
                "must lie in front of the target (below scene.target.centre_m[1])",
            ));
        }
        Ok(())
    }
}
