//! `vs-link`: carries the iceoryx2 services named in `[link]` between this host and one
//! other over Zenoh, so that camera and vision can run on one machine and control and
//! the drive on another (the paper's testbed). See `docs/TWO_HOSTS.md`.
//!
//! - [`relay`]: one thread per service, each way;
//! - [`peer`]: the peer's presence and clock;
//! - [`clock_estimate`]: the peer's clock in ours;
//! - [`crossing`]: keys, encoding and stamps per message type;
//! - [`session_config`]: the Zenoh configuration of a `[link]`.
#![warn(missing_docs)]

pub mod clock_estimate;
pub mod crossing;
pub mod link_state;
pub mod peer;
pub mod relay;
pub mod session_config;
