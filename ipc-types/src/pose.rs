//! A planar pose on the wire.

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Robot pose on the floor: the conventions of `vs_geometry::Pose2`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::PoseMsg")]
#[repr(C)]
pub struct PoseMsg {
    /// World `x`, metres.
    pub x_m: f64,
    /// World `y`, metres.
    pub y_m: f64,
    /// Heading from the world `x` axis, radians.
    pub theta_rad: f64,
}
