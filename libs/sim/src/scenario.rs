//! Everything a simulated run depends on: the scene, the camera, rates, noise, the
//! actuator and the controller.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use vs_geometry::scene::Region;
use vs_geometry::ActuatorConfig;
use vs_geometry::{ChessboardTarget, PinholeCamera, Pose2, Scene, SceneError, DESIRED_POSE};
use vs_laws::{ControlConfig, Strategy};

/// The paper's Table 1 initial configurations.
pub const TABLE1_STARTS: [Pose2; 3] = [
    Pose2::new(2.0, 4.0, 0.7 * PI),
    Pose2::new(2.0, 1.0, 0.3 * PI),
    Pose2::new(1.0, 1.0, 0.3 * PI),
];

/// Seed of the default scene.
pub const PAPER_SCENE_SEED: u64 = 2;

/// The region the default scene is drawn from, metres: beyond every start, in front
/// of the desired camera, around the camera's height.
pub const PAPER_SCENE_REGION: Region = Region {
    min: [-1.5, 15.0, -4.0],
    max: [1.5, 19.0, 4.0],
};

/// The default scene: ten points drawn (seed [`PAPER_SCENE_SEED`]) from
/// [`PAPER_SCENE_REGION`], kept only if they are at least 5 degrees inside a
/// 120-degree view from the desired pose and from every Table 1 start.
///
/// The paper gives no scene ("ten feature points which are random"). Step 2 of the
/// paper's law drives the robot away from the goal, to about twice its initial
/// distance (10.5 m from `(2, 4, 0.7 pi)`, up to 11 m over the sweep region), so the
/// points lie 15-19 m out. They spread +-4 m vertically to give step 3 as much
/// `dD/dy` as the field of view allows, but only +-1.5 m sideways: step 2 swings the
/// heading by up to 50 degrees, and wider points leave the view from starts at
/// `|x| > 2`. With +-2 m (the scene of the first reproduction), 4 of the 1000 noisy
/// sweep runs lost a feature at the end of step 2, starts at `|x| ~ 2.45 m, y < 1.2 m`
/// where the margin was a fraction of a degree, and the tuned laws could not brake
/// step 2 harder than 0.3 of the acceleration limit without losing more
/// (`cargo run --release -p vs-sim --example tune_laws`). Every seed from 0 to 11 keeps all
/// points at least 9 degrees inside the 120-degree view along the Table 1 three-step
/// runs, which take the same time whatever the seed (the tuned step 3 does not depend
/// on the scene's depth); seed 2 is the first reproduction's
/// (`cargo run --release -p vs-sim --example scene_search -- -1.5 1.5`).
pub fn paper_scene(camera: &PinholeCamera) -> Result<Scene, SceneError> {
    let mut views = vec![DESIRED_POSE];
    views.extend_from_slice(&TABLE1_STARTS);
    Scene::random_visible(
        PAPER_SCENE_SEED,
        10,
        &PAPER_SCENE_REGION,
        camera,
        &views,
        5.0,
    )
}

/// Where [`deep_target_scene`] adds its points: beyond the paper scene, 19-40 m out.
pub const DEEP_TARGET_REGION: Region = Region {
    min: [-3.0, 19.0, -4.0],
    max: [3.0, 40.0, 4.0],
};

/// Seed of [`deep_target_scene`]'s added points.
pub const DEEP_TARGET_SEED: u64 = 0;

/// The non-planar target for the fundamental-matrix path: the paper scene's ten points
/// and twenty more drawn (seed [`DEEP_TARGET_SEED`]) from [`DEEP_TARGET_REGION`], under
/// the same visibility rule.
///
/// Why: the paper scene's 15-19 m band is nearly one depth seen from 5-10 m. Where
/// every point has the same depth, a rotation and a shift of the epipole move the
/// image alike (the flow is `(1 - s) x + s e + c` with one scale `s`), so `F`
/// separates them only through the spread of `s`: for 6 m of forward baseline about
/// 0.05 here, against 0.16 with points out to 40 m. Measured with 0.5 px of noise on
/// the frames near the desired axis (`cargo run --release -p vs-vision --example
/// closed_loop_vision`): the per-frame median epipole error is 1.7-21 px with the
/// paper scene and 0.4-1.8 px with this one, and only this one brings the Table 1
/// starts within 2 cm and 0.5 degrees.
pub fn deep_target_scene(camera: &PinholeCamera) -> Result<Scene, SceneError> {
    let mut views = vec![DESIRED_POSE];
    views.extend_from_slice(&TABLE1_STARTS);
    let mut scene = paper_scene(camera)?;
    let deep = Scene::random_visible(
        DEEP_TARGET_SEED,
        20,
        &DEEP_TARGET_REGION,
        camera,
        &views,
        5.0,
    )?;
    scene.points.extend(deep.points);
    Ok(scene)
}

/// Rates, noise and limits of a simulated run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics integration step, seconds. Default 1 ms (1 kHz).
    pub physics_dt_s: f64,
    /// Control period, seconds. Default 5 ms (200 Hz).
    pub control_dt_s: f64,
    /// Camera period, seconds. Default 1/30 s (the paper's Kinect).
    pub camera_dt_s: f64,
    /// Delay from capture to the controller receiving the measurement, seconds.
    /// Default 0.
    pub latency_s: f64,
    /// Gaussian noise on every feature coordinate, pixels. Default 0.
    pub feature_noise_px: f64,
    /// Gaussian noise on each epipole, pixels. Default 0.
    pub epipole_noise_px: f64,
    /// The run ends at this time if not converged, seconds. Default 60 s.
    pub max_time_s: f64,
    /// The run ends when the controller has held the robot for this long (features
    /// lost, for example), seconds. Default 2 s.
    pub max_hold_s: f64,
    /// Whether a feature outside the image bounds is lost (a real camera). Off, the
    /// camera measures every feature in front of it and the run only records the
    /// margin: how the paper's MATLAB simulation evidently ran (its Table 2 baseline
    /// reaches 184 m, far beyond any field of view). Default on.
    pub enforce_fov: bool,
    /// Seed of the noise generator.
    pub seed: u64,
    /// Record the full trajectory (off for sweeps).
    pub record: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_dt_s: 1e-3,
            control_dt_s: 5e-3,
            camera_dt_s: 1.0 / 30.0,
            latency_s: 0.0,
            feature_noise_px: 0.0,
            epipole_noise_px: 0.0,
            max_time_s: 120.0,
            max_hold_s: 2.0,
            enforce_fov: true,
            seed: 0,
            record: true,
        }
    }
}

/// A complete scenario: the world and the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// The camera model.
    pub camera: PinholeCamera,
    /// The observed points.
    pub scene: Scene,
    /// Rates and noise.
    pub sim: SimConfig,
    /// The drive.
    pub actuator: ActuatorConfig,
    /// The controller.
    pub control: ControlConfig,
}

impl Scenario {
    /// The default scenario: 640x480 camera with a 120-degree horizontal field of view
    /// and `f = 0.04 m`, [`paper_scene`], default rates and limits, the given strategy.
    pub fn paper(strategy: Strategy) -> Result<Self, SceneError> {
        let camera = default_camera();
        Ok(Self {
            scene: paper_scene(&camera)?,
            camera,
            sim: SimConfig::default(),
            actuator: ActuatorConfig::default(),
            control: ControlConfig::for_strategy(strategy),
        })
    }
}

/// The corners of the deployment files' default board ([`ChessboardTarget::DEFAULT_BOARD`],
/// `configs/sim.toml`'s: 7x5 inner corners, 0.65 m squares, 14 m ahead of the goal),
/// for simulating the pipeline's scene instead of [`paper_scene`].
pub fn default_board_scene() -> Scene {
    ChessboardTarget::DEFAULT_BOARD.scene()
}

/// [`PinholeCamera::wide_120`]: 640x480, 120 degrees across, `f = 0.04 m`.
pub fn default_camera() -> PinholeCamera {
    PinholeCamera::wide_120()
}
