//! What the workspace's tests and examples share, so that no test file carries a copy:
//! - [`binaries`]: the repository's root and the workspace's built binaries;
//! - [`child`]: a child process stopped (SIGTERM, then SIGKILL) and reaped on drop;
//! - [`exit`]: "the command succeeded, else show its stderr";
//! - [`ports`]: iceoryx2 under a test's own prefix, and what it leaves behind;
//! - [`net`]: a free loopback port;
//! - [`link_certs`]: the link's TLS certificates, made by `deploy/make-link-certs.sh`;
//! - [`veth_hosts`]: "hosts" in network namespaces of the test's own, joined by veth pairs;
//! - [`netns`]: a network namespace of the test's own, for DDS;
//! - [`ros2_peer`]: the Cyclone DDS peer of the ROS 2 tests;
//! - [`pipeline`]: `vservo run` in the background, the test's probe of it, process
//!   lookup and `vservo replay`;
//! - [`foxglove_client`]: a real WebSocket client of the live view.
//!
//! A dev-dependency only: no library or process depends on it.
#![warn(missing_docs)]

pub mod binaries;
pub mod child;
pub mod exit;
pub mod foxglove_client;
pub mod link_certs;
pub mod net;
pub mod netns;
pub mod pipeline;
pub mod ports;
pub mod ros2_peer;
pub mod veth_hosts;

pub use binaries::{bin, repo};
pub use child::ChildGuard;
pub use exit::{assert_failure, assert_success, output_ok};
pub use link_certs::{link_certs, HostCertificate};
pub use net::free_port;
pub use netns::{namespace_or_skip, NetNamespace};
pub use pipeline::{
    config, config_from, kill, moving, pids_of, replay, stopped, Probe, Run, SERIAL,
};
pub use ports::{
    iceoryx_config, leftovers, listener, node, notifier, publisher, remove_prefix, subscriber,
};
pub use ros2_peer::{peer_namespace_or_skip, peer_python, Peer};
pub use veth_hosts::VethHosts;
