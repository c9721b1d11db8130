//! The vision process's adapter around [`vs_features`]: `[vision]` of the deployment
//! file ([`config`]), the processor of the configured target run on a frame from shared
//! memory ([`frame_message`]), its result as the message control reads ([`measurement_message`]), the
//! temporal consistency of its heading ([`heading_continuity`]), and the handlers of each input
//! ([`vision_node`]).
//! `src/main.rs` wires them to iceoryx2.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod frame_message;
pub mod heading_continuity;
pub mod measurement_message;
pub mod vision_node;

pub use vision_node::{FrameCounts, VisionNode};
