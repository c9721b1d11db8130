//! `[vision]` of the deployment file: what the vision process needs besides the
//! library's defaults.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use vs_deployment::{check_range, InvalidKey, ProcessFile, SceneConfig, Section};
use vs_estimators::epipolar_measurement::EpipolarConfig;
use vs_features::board::frame_processor::FrameConfig;
use vs_geometry::FeatureNorm;

use crate::heading_continuity::HeadingContinuityConfig;

/// What the vision process measures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VisionTarget {
    /// The planar chessboard of `[scene] target`, through its homography (the
    /// paper's singular case, Remark 1). The default.
    #[default]
    Chessboard,
    /// ArUco markers (`DICT_4X4_50`) on a non-planar scene, matched by id, through
    /// the planar-motion fundamental matrix.
    Markers,
    /// Any textured scene: ORB features matched by descriptor, through the
    /// planar-motion fundamental matrix. Not yet fit to drive the robot: on walls of
    /// real photographs (`configs/sim-natural-facades.toml`) 12 of 18 runs end within
    /// 3 cm, the others 3.2 cm to 46 cm off (docs/RESULTS.md, "The natural path on
    /// photographs").
    Natural,
}

/// `[vision]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// The image taken at the goal pose. Required by the process; `vservo run` renders
    /// it for the simulated camera when this is not set.
    pub desired_image: Option<PathBuf>,
    /// What is measured. Default `chessboard`.
    pub target: VisionTarget,
    /// The fundamental-matrix path's tuning (targets `markers` and `natural`); its
    /// `focal_length_m` is always `[scene] camera`'s.
    pub epipolar: EpipolarConfig,
    /// Detect on an image downscaled by this factor (1: full resolution). Default 1:
    /// the default scene's board has 8.6-px squares, too small to find at half size.
    pub detection_downscale: u32,
    /// Track corners from the previous frame while the homography explains them to
    /// within this RMS, pixels; 0 disables tracking. Default 1.
    pub tracking_rms_px: f64,
    /// How step 3's `D` is formed. Default `centred`.
    pub feature_norm: FeatureNorm,
    /// Fit the homography under planar motion (the robot's camera moves in the floor
    /// plane, its axis horizontal). Default off: not better in the default scene
    /// (see [`vs_estimators::planar_motion_homography`]).
    pub planar_motion: bool,
    /// Detect the board from its saddle points first ([`vs_features::board::saddle_grid`]), OpenCV's
    /// sector-based detector only where they form no grid. Default on.
    pub saddle_detection: bool,
    /// Refine the corners by aligning each frame with the desired image
    /// ([`vs_features::direct_alignment`]); needs a camera without lens distortion.
    /// Default off.
    pub direct_alignment: bool,
    /// Decompose the homography with the desired view's plane normal
    /// ([`vs_estimators::homography::decompose_with_normal`]). Default off.
    pub known_normal: bool,
    /// Without a frame for this long, vision publishes "no frame" measurements (so
    /// control holds the robot at once, not only at its own deadline), ms. Default
    /// 150: four and a half frames at 30 Hz.
    pub frame_deadline_ms: u64,
    /// `[vision.heading_continuity]`: frames whose heading jumps faster than the robot
    /// turns are flagged ([`crate::heading_continuity`]). Default on.
    pub heading_continuity: HeadingContinuityConfig,
}

impl Default for VisionConfig {
    fn default() -> Self {
        Self {
            desired_image: None,
            target: VisionTarget::Chessboard,
            epipolar: EpipolarConfig::default(),
            detection_downscale: 1,
            tracking_rms_px: 1.0,
            feature_norm: FeatureNorm::Centred,
            planar_motion: false,
            saddle_detection: true,
            direct_alignment: false,
            known_normal: false,
            frame_deadline_ms: 150,
            heading_continuity: HeadingContinuityConfig::default(),
        }
    }
}

impl VisionConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        if !(1..=4).contains(&self.detection_downscale) {
            return Err(InvalidKey::new(
                "vision.detection_downscale",
                format!("must be 1 to 4, got {}", self.detection_downscale),
            ));
        }
        let h = &self.heading_continuity;
        check_range(
            "vision.heading_continuity.max_turn_rate_rad_s",
            h.max_turn_rate_rad_s,
            0.01,
            100.0,
        )?;
        check_range(
            "vision.heading_continuity.tolerance_rad",
            h.tolerance_rad,
            0.0,
            std::f64::consts::PI,
        )?;
        if !(1..=100).contains(&h.window_frames) {
            return Err(InvalidKey::new(
                "vision.heading_continuity.window_frames",
                format!("must be 1 to 100, got {}", h.window_frames),
            ));
        }
        check_range(
            "vision.frame_deadline_ms",
            self.frame_deadline_ms as f64,
            10.0,
            10_000.0,
        )?;
        check_range("vision.tracking_rms_px", self.tracking_rms_px, 0.0, 10.0)?;
        let e = &self.epipolar;
        check_range(
            "vision.epipolar.ransac_threshold_px",
            e.ransac_threshold_px,
            0.05,
            20.0,
        )?;
        check_range(
            "vision.epipolar.homography_threshold_px",
            e.homography_threshold_px,
            0.05,
            20.0,
        )?;
        check_range(
            "vision.epipolar.max_homography_excess",
            e.max_homography_excess,
            1.0,
            100.0,
        )?;
        check_range("vision.epipolar.min_noise_px", e.min_noise_px, 0.0, 5.0)?;
        check_range(
            "vision.epipolar.pure_rotation_rms_px",
            e.pure_rotation_rms_px,
            0.0,
            10.0,
        )?;
        check_range(
            "vision.epipolar.max_iterations",
            e.max_iterations as f64,
            10.0,
            100_000.0,
        )
    }

    /// The fundamental-matrix path's configuration, with `scene`'s metric focal
    /// distance.
    pub fn epipolar_config(&self, scene: &SceneConfig) -> EpipolarConfig {
        EpipolarConfig {
            focal_length_m: scene.camera.focal_length_m,
            ..self.epipolar
        }
    }

    /// The library's per-frame configuration, with the metric focal distance of `scene`.
    pub fn frame_config(&self, scene: &SceneConfig) -> FrameConfig {
        FrameConfig {
            focal_length_m: scene.camera.focal_length_m,
            detection_downscale: self.detection_downscale,
            tracking_rms_px: self.tracking_rms_px,
            planar_motion: self.planar_motion,
            saddle_detection: self.saddle_detection,
            direct_alignment: self.direct_alignment,
            known_normal: self.known_normal,
        }
    }
}

/// The `vision` process's view of the deployment file: `[iceoryx]`, `[scene]` and
/// `[vision]`.
pub type VisionFile = ProcessFile<VisionConfig>;

impl Section for VisionConfig {
    const KEY: &'static str = "vision";
    fn validate_in(&self, _scene: &SceneConfig) -> Result<(), InvalidKey> {
        self.validate()
    }
}
