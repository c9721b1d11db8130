//! Three-step epipolar visual servoing for a nonholonomic robot (Y. Xu, J. Peng, W. Yu,
//! Y. Fang, W. Liu, "Three-Step Epipolar-Based Visual Servoing for Nonholonomic Robot
//! with FOV Constraint", J. Applied Mathematics 2014, article 638539,
//! doi:10.1155/2014/638539), and the scheme of its ref. [6] as a baseline.
//!
//! A pure library: no IPC, no clock, no deployment file. The control process
//! (`processes/control`) feeds it measurements and calls [`Controller::tick`] with the
//! elapsed time; the simulator does the same on its own timeline.
//!
//! - [`laws`]: the control laws of each step, one function per equation, with every
//!   departure from the paper documented where it is made.
//! - [`shaped_laws`]: the tuned laws (the default): the same outputs on a braking
//!   curve instead of an exponential.
//! - [`epipole_kinematics`]: eqs. (19)-(22) and the predictor used between frames.
//! - [`Controller`]: the state machine and its fail-safe holds.
//!
//! ```
//! use vs_laws::{Controller, ControlConfig, Measurement, Phase};
//! use vs_geometry::{epipoles, Pose2};
//!
//! let mut ctl = Controller::new(ControlConfig::default()).unwrap();
//! let pose = Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
//! ctl.on_measurement(Measurement {
//!     epipoles: epipoles::by_projection(&pose, 0.04).ok(),
//!     ..Measurement::default()
//! });
//! let out = ctl.tick(0.005);
//! assert_eq!(out.phase, Phase::OrientEpipolar);
//! assert!(out.command.omega_rad_s > 0.0 && out.command.v_m_s == 0.0);
//! ```
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod approach_filter;
pub mod config;
pub mod controller;
pub mod epipole_kinematics;
pub mod laws;
pub mod measurement;
pub mod phase;
pub mod reverse;
pub mod shaped_laws;
pub mod velocity_limiter;
pub mod view_guard;
pub mod window_mean;

pub use config::{
    ConfigError, ControlConfig, CosSignSource, Step1Config, Step2Config, Step3Config, Strategy,
};
pub use controller::{ControlOutput, Controller};
pub use measurement::{measurement_age_s, Measurement};
pub use phase::{HoldReason, Phase};
