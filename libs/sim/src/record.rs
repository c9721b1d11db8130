//! What a run records: per-control-tick samples, per-frame feature pixels, and the
//! summary that the tables are made of.

use serde::{Deserialize, Serialize};
use vs_geometry::Twist;
use vs_geometry::{Epipoles, Pose2};
use vs_laws::{HoldReason, Phase, Strategy};

/// One control tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time since the start, seconds.
    pub t_s: f64,
    /// True pose.
    pub pose: Pose2,
    /// Controller phase after the tick.
    pub phase: Phase,
    /// Command sent to the drive.
    pub command: Twist,
    /// Velocity the robot actually had during the previous physics step.
    pub applied: Twist,
    /// True epipoles (none where undefined).
    pub epipoles_true: Option<Epipoles>,
    /// Epipoles the controller acted on.
    pub epipoles_used: Option<Epipoles>,
    /// Step-3 feature error `D` of the newest frame, m^2.
    pub d_m2: Option<f64>,
    /// Distance estimate, metres.
    pub d_hat_m: f64,
    /// Hold reason, if the controller held the robot.
    pub hold: Option<HoldReason>,
}

/// One camera frame's feature pixels (true positions, before noise).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Capture time, seconds.
    pub t_s: f64,
    /// The paper's step number at capture.
    pub step: u8,
    /// Feature pixels `[u, v]`; points behind the camera are omitted.
    pub points_px: Vec<[f64; 2]>,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The controller declared convergence.
    Converged,
    /// The time limit passed first.
    TimedOut,
    /// Features left the field of view and the controller held the robot.
    FeaturesLost,
    /// The controller held the robot for another reason.
    Held,
}

/// The figures of one run: a `table1` row plus step durations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// `"three-step"` or `"baseline"`.
    pub strategy: Strategy,
    /// Initial `[x, y, theta]`, metres and radians.
    pub initial: [f64; 3],
    /// Final `[x, y, theta]`.
    pub r#final: [f64; 3],
    /// Time until the controller declared convergence, or until the run ended, s.
    pub time_s: f64,
    /// Whether the controller declared convergence.
    pub converged: bool,
    /// How the run ended.
    pub outcome: Outcome,
    /// Distance of the final position from the goal, metres.
    pub position_error_m: f64,
    /// `|theta_final - pi/2|`, wrapped, radians.
    pub heading_error_rad: f64,
    /// Distance travelled, metres.
    pub path_length_m: f64,
    /// Smallest angular margin of any feature inside the field of view over the run,
    /// degrees (negative: a feature left the image).
    pub min_fov_margin_deg: f64,
    /// Time spent in steps 1, 2 and 3, seconds.
    pub step_durations_s: [f64; 3],
    /// Distance to the goal when step 3 began (the paper's SIC-to-DC distance of
    /// Table 2), metres; `None` if step 3 was never reached.
    pub sic_distance_m: Option<f64>,
}

impl RunSummary {
    /// The sweep's success criterion: final position within `max_position_m`, heading
    /// within `max_heading_rad`, and every feature in view for the whole run.
    pub fn succeeded(&self, max_position_m: f64, max_heading_rad: f64) -> bool {
        self.position_error_m <= max_position_m
            && self.heading_error_rad <= max_heading_rad
            && self.min_fov_margin_deg >= 0.0
    }
}

/// A complete run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The figures.
    pub summary: RunSummary,
    /// Control-rate samples (empty unless recording).
    pub trajectory: Vec<Sample>,
    /// Camera-rate feature pixels (empty unless recording).
    pub frames: Vec<FrameRecord>,
}
