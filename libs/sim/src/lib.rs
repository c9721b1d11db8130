//! Deterministic closed-loop simulator for the visual-servoing controller.
//!
//! A unicycle (eq. 2) integrated exactly at 1 kHz, an actuator with limits and a dead
//! zone, a pinhole camera sampled at 30 Hz with latency and pixel noise, and the
//! controller at its own rate. Seeded: the same scenario and seed give the same run.
//!
//! ```
//! use vs_sim::{simulate, Scenario, TABLE1_STARTS};
//! use vs_laws::Strategy;
//!
//! let mut scenario = Scenario::paper(Strategy::ThreeStep).unwrap();
//! scenario.sim.record = false;
//! let run = simulate(&scenario, TABLE1_STARTS[1]).unwrap();
//! assert!(run.summary.converged);
//! ```
#![warn(missing_docs)]

pub mod estimator;
pub mod record;
pub mod run;
pub mod scenario;
pub mod sweep;

pub use estimator::{Estimator, Frame, GeometricEstimator, NoMeasurement};
pub use record::{FrameRecord, Outcome, RunResult, RunSummary, Sample};
pub use run::{simulate, simulate_with, SimError};
pub use scenario::{
    deep_target_scene, default_board_scene, default_camera, paper_scene, Scenario, SimConfig,
    DEEP_TARGET_REGION, DEEP_TARGET_SEED, PAPER_SCENE_REGION, PAPER_SCENE_SEED, TABLE1_STARTS,
};
pub use sweep::{sweep, StrategyReport, SweepConfig, SweepReport};
