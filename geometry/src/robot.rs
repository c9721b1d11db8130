//! The robot model that the controller, the simulator and the drive share: the velocity
//! command (the unicycle's inputs, eq. 2), the base's limits, the actuator's response and
//! the exact unicycle step. A drive backend depends on this, never on the laws or the
//! simulator.

pub mod actuator;
pub mod limits;
pub mod twist;
pub mod unicycle;

pub use actuator::{Actuator, ActuatorConfig};
pub use limits::LimitsConfig;
pub use twist::Twist;
