//! `[link]`: the Zenoh link between this host and one other (`vs-link`), for a
//! pipeline split across machines (camera and vision on one, control and the drive on
//! the other, as in the paper's testbed).
//!
//! Endpoints are explicit: one host listens, the other connects; multicast and gossip
//! scouting are off, and only the services named in `send` and `receive` cross.

use crate::load::{check_range, InvalidKey};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A service that may cross the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossingService {
    /// Vision's measurements (`vs/vision/epipoles`), with their wake-up events.
    EpipoleMeasurements,
    /// Control's commands (`vs/control/velocity`), with their wake-up events.
    VelocityCommands,
    /// The drive's state (`vs/drive/state`): the simulated camera renders from its
    /// true pose, and the supervisor of either host reads the pose from it.
    DriveState,
}

impl CrossingService {
    /// Every service that may cross.
    pub const ALL: [Self; 3] = [
        Self::EpipoleMeasurements,
        Self::VelocityCommands,
        Self::DriveState,
    ];

    /// Its name in the deployment file.
    pub fn name(self) -> &'static str {
        match self {
            Self::EpipoleMeasurements => "epipole_measurements",
            Self::VelocityCommands => "velocity_commands",
            Self::DriveState => "drive_state",
        }
    }
}

/// `[link.tls]`: Zenoh's TLS for a real network (endpoints `tls/HOST:PORT`). Paths
/// are PEM files.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkTls {
    /// The certificate authority that signed the peer's certificate.
    pub root_ca_certificate: PathBuf,
    /// This host's certificate (the listener's; the connector's too with `mutual`).
    pub certificate: Option<PathBuf>,
    /// Its private key.
    pub private_key: Option<PathBuf>,
    /// Both ends present certificates (mutual TLS). Default false.
    #[serde(default)]
    pub mutual: bool,
}

/// `[link]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// This host's name (letters, digits, `-`, `_`): its link's keys carry it.
    pub host: String,
    /// The other host's name.
    pub peer: String,
    /// Zenoh endpoints this host listens on (the robot: `tcp/0.0.0.0:7447`).
    #[serde(default)]
    pub listen: Vec<String>,
    /// Zenoh endpoints this host connects to (the vision PC: `tcp/ROBOT:7447`),
    /// retried until the peer answers.
    #[serde(default)]
    pub connect: Vec<String>,
    /// Services published on this host that the peer receives.
    #[serde(default)]
    pub send: Vec<CrossingService>,
    /// Services the peer sends that are published on this host.
    #[serde(default)]
    pub receive: Vec<CrossingService>,
    /// A peer silent for this long is lost (Zenoh's transport lease), ms. A closed
    /// connection is noticed at once; this bounds a silent one (a cable pulled).
    /// Default 1000.
    #[serde(default = "default_lease_ms")]
    pub lease_ms: u64,
    /// How often the peer's clock is probed, ms. Default 200.
    #[serde(default = "default_clock_probe_ms")]
    pub clock_probe_ms: u64,
    /// TLS, for `tls/` endpoints.
    pub tls: Option<LinkTls>,
}

fn default_lease_ms() -> u64 {
    1000
}

fn default_clock_probe_ms() -> u64 {
    200
}

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 32
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

fn check_endpoint(key: &str, endpoint: &str, tls: bool) -> Result<(), InvalidKey> {
    let Some((proto, addr)) = endpoint.split_once('/') else {
        return Err(InvalidKey::new(
            key,
            format!("{endpoint:?} is not PROTOCOL/HOST:PORT (tcp/192.168.1.10:7447)"),
        ));
    };
    match proto {
        "tcp" => {}
        "tls" if tls => {}
        "tls" => return Err(InvalidKey::new(key, "a tls/ endpoint needs [link.tls]")),
        _ => {
            return Err(InvalidKey::new(
                key,
                format!("{proto:?}: the link speaks tcp or tls"),
            ))
        }
    }
    match addr.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(()),
        _ => Err(InvalidKey::new(
            key,
            format!("{endpoint:?} has no HOST:PORT"),
        )),
    }
}

impl LinkConfig {
    /// Checks names, endpoints and services.
    pub fn validate(&self) -> Result<(), InvalidKey> {
        for (key, name) in [("link.host", &self.host), ("link.peer", &self.peer)] {
            if !valid_name(name) {
                return Err(InvalidKey::new(
                    key,
                    format!("{name:?}: 1-32 letters, digits, '-' or '_'"),
                ));
            }
        }
        if self.host == self.peer {
            return Err(InvalidKey::new(
                "link.peer",
                "the peer is another host than this one",
            ));
        }
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err(InvalidKey::new(
                "link.listen",
                "one host listens and the other connects: give link.listen or link.connect",
            ));
        }
        let tls = self.tls.is_some();
        for e in &self.listen {
            check_endpoint("link.listen", e, tls)?;
        }
        for e in &self.connect {
            check_endpoint("link.connect", e, tls)?;
        }
        if let Some(s) = self.send.iter().find(|s| self.receive.contains(s)) {
            return Err(InvalidKey::new(
                "link.receive",
                format!(
                    "{} is both sent and received: one host publishes it",
                    s.name()
                ),
            ));
        }
        if self.send.is_empty() && self.receive.is_empty() {
            return Err(InvalidKey::new("link.send", "the link carries no service"));
        }
        check_range("link.lease_ms", self.lease_ms as f64, 100.0, 60_000.0)?;
        check_range(
            "link.clock_probe_ms",
            self.clock_probe_ms as f64,
            20.0,
            10_000.0,
        )?;
        if let Some(t) = &self.tls {
            if t.certificate.is_some() != t.private_key.is_some() {
                return Err(InvalidKey::new(
                    "link.tls.private_key",
                    "a certificate and its private key go together",
                ));
            }
            if !self.listen.is_empty() && t.certificate.is_none() {
                return Err(InvalidKey::new(
                    "link.tls.certificate",
                    "a TLS listener presents a certificate",
                ));
            }
            if t.mutual && t.certificate.is_none() {
                return Err(InvalidKey::new(
                    "link.tls.certificate",
                    "mutual TLS: this host presents a certificate too",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> LinkConfig {
        LinkConfig {
            host: "robot".into(),
            peer: "vision".into(),
            listen: vec!["tcp/127.0.0.1:7447".into()],
            connect: vec![],
            send: vec![CrossingService::DriveState],
            receive: vec![CrossingService::EpipoleMeasurements],
            lease_ms: 1000,
            clock_probe_ms: 200,
            tls: None,
        }
    }

    #[test]
    fn a_robot_side_link_is_valid() {
        assert_eq!(robot().validate(), Ok(()));
    }

    #[test]
    fn bad_links_are_refused_with_their_key() {
        let key = |c: LinkConfig| c.validate().unwrap_err().key;
        assert_eq!(
            key(LinkConfig {
                peer: "robot".into(),
                ..robot()
            }),
            "link.peer"
        );
        assert_eq!(
            key(LinkConfig {
                host: "a b".into(),
                ..robot()
            }),
            "link.host"
        );
        assert_eq!(
            key(LinkConfig {
                listen: vec![],
                ..robot()
            }),
            "link.listen"
        );
        for bad in [
            "127.0.0.1:7447",
            "udp/1.2.3.4:1",
            "tcp/1.2.3.4",
            "tls/1.2.3.4:7447",
        ] {
            assert_eq!(
                key(LinkConfig {
                    listen: vec![bad.into()],
                    ..robot()
                }),
                "link.listen",
                "{bad}"
            );
        }
        assert_eq!(
            key(LinkConfig {
                receive: vec![CrossingService::DriveState],
                ..robot()
            }),
            "link.receive"
        );
        assert_eq!(
            key(LinkConfig {
                lease_ms: 10,
                ..robot()
            }),
            "link.lease_ms"
        );
        let tls = LinkTls {
            root_ca_certificate: "ca.pem".into(),
            certificate: None,
            private_key: None,
            mutual: false,
        };
        assert_eq!(
            key(LinkConfig {
                tls: Some(tls),
                ..robot()
            }),
            "link.tls.certificate",
            "a listener without a certificate"
        );
    }
}
