//! The control process's adapter around [`vs_laws`]: `[control]` of the deployment file
//! ([`config`]), the measurement on the wire as the laws' input
//! ([`wire_measurement`]), and the handlers of each input ([`control_node`]). `src/main.rs` wires them to iceoryx2.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod control_node;
pub mod wire_measurement;

pub use config::{ControlFile, ControlProcessConfig};
pub use control_node::{strategy_law, ControlNode};
pub use wire_measurement::{is_flagged, measurement_from_wire, measurement_from_wire_in_view};
