//! Why a frame gives no measurement: the one error type of every target's per-frame
//! path and of the estimators behind it.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a frame gives no measurement.
#[derive(Debug, Clone, PartialEq, Eq, Error, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoMeasurement {
    /// The buffer or image is malformed.
    #[error("bad frame: {0}")]
    BadFrame(String),
    /// The target is not (entirely) in view.
    #[error("target not found")]
    NoTarget,
    /// Fewer correspondences than the estimator needs (the count found).
    #[error("too few matches: {0}")]
    TooFewMatches(usize),
    /// The correspondences are degenerate for the estimator.
    #[error("degenerate geometry: {0}")]
    Degenerate(String),
}
