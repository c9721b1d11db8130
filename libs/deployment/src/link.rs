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

/// `[link.tls]`: mutual TLS with a private certificate authority (endpoints
/// `tls/HOST:PORT`; `deploy/make-link-certs.sh` makes the files). Both ends present a
/// certificate signed by `root_ca_certificate`, and of those only the host whose
/// certificate's common name is `peer_common_name` is heard (a Zenoh access-control
/// rule): a host with no certificate, or one from another authority, cannot connect,
/// and one certified by the same authority under another name is connected but
/// neither heard nor told anything. Paths are PEM files.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkTls {
    /// The certificate authority that signed both hosts' certificates.
    pub root_ca_certificate: PathBuf,
    /// This host's certificate.
    pub certificate: PathBuf,
    /// Its private key (keep it 0600).
    pub private_key: PathBuf,
    /// The common name (CN) in the peer's certificate: the one host heard.
    pub peer_common_name: String,
    /// Accepted for older files: the link's TLS is always mutual, so only `true`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mutual: Option<bool>,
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
    /// A clock probe whose round trip is longer than this is discarded, ms: the
    /// estimate errs by at most half of it, and every stamp that crosses is moved by
    /// that error toward "older", so a measurement is never judged younger than it
    /// is. Default 40.
    #[serde(default = "default_clock_max_rtt_ms")]
    pub clock_max_rtt_ms: u64,
    /// Mutual TLS, for `tls/` endpoints: required unless every endpoint is loopback.
    pub tls: Option<LinkTls>,
    /// Plaintext on endpoints that are not loopback: any host that reaches them can
    /// put measurements and so steer the robot, and read its commands. Only `true`
    /// allows it; the summary and the log say so at every start. Default false.
    #[serde(default)]
    pub insecure_plaintext_any_host_can_steer: bool,
}

fn default_lease_ms() -> u64 {
    1000
}

fn default_clock_probe_ms() -> u64 {
    200
}

fn default_clock_max_rtt_ms() -> u64 {
    40
}

/// Whether `endpoint` (`PROTOCOL/HOST:PORT`, already checked) names a loopback
/// address: `127.0.0.0/8`, `::1` or `localhost`. `0.0.0.0` is every interface, not
/// loopback.
pub fn is_loopback_endpoint(endpoint: &str) -> bool {
    let Some((_, addr)) = endpoint.split_once('/') else {
        return false;
    };
    let Some((host, _)) = addr.rsplit_once(':') else {
        return false;
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// How to make the certificates, for the errors that ask for them.
const MAKE_CERTS: &str = "make a certificate authority and both hosts' certificates with \
deploy/make-link-certs.sh and give them in [link.tls] (docs/TWO_HOSTS.md)";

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
        "tcp" if tls => {
            return Err(InvalidKey::new(
                key,
                format!(
                "{endpoint:?} is plaintext beside [link.tls]: every endpoint of a TLS link is tls/"
            ),
            ))
        }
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
            1_000.0,
        )?;
        check_range(
            "link.clock_max_rtt_ms",
            self.clock_max_rtt_ms as f64,
            1.0,
            200.0,
        )?;
        match &self.tls {
            Some(t) => {
                if self.insecure_plaintext_any_host_can_steer {
                    return Err(InvalidKey::new(
                        "link.insecure_plaintext_any_host_can_steer",
                        "is for a link without [link.tls]; remove it",
                    ));
                }
                if t.mutual == Some(false) {
                    return Err(InvalidKey::new(
                        "link.tls.mutual",
                        "the link's TLS is always mutual (each end proves itself); remove the key",
                    ));
                }
                if t.peer_common_name.trim().is_empty() {
                    return Err(InvalidKey::new(
                        "link.tls.peer_common_name",
                        "the common name (CN) of the peer's certificate, as make-link-certs.sh gave it",
                    ));
                }
            }
            None => {
                let open = self
                    .listen
                    .iter()
                    .chain(&self.connect)
                    .find(|e| !is_loopback_endpoint(e));
                if let (Some(e), false) = (open, self.insecure_plaintext_any_host_can_steer) {
                    return Err(InvalidKey::new(
                        "link.tls",
                        format!(
                            "{e:?} is not loopback, and plaintext there lets any host on that network steer the robot: {MAKE_CERTS}; or, knowing that, set link.insecure_plaintext_any_host_can_steer = true"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether this link is plaintext on an endpoint that is not loopback (allowed only
    /// by `insecure_plaintext_any_host_can_steer`).
    pub fn is_open_plaintext(&self) -> bool {
        self.tls.is_none()
            && self
                .listen
                .iter()
                .chain(&self.connect)
                .any(|e| !is_loopback_endpoint(e))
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
            clock_max_rtt_ms: 40,
            tls: None,
            insecure_plaintext_any_host_can_steer: false,
        }
    }

    fn tls() -> LinkTls {
        LinkTls {
            root_ca_certificate: "ca.pem".into(),
            certificate: "robot.pem".into(),
            private_key: "robot.key".into(),
            peer_common_name: "vision".into(),
            mutual: None,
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
    }

    #[test]
    fn plaintext_off_loopback_is_refused_unless_the_file_says_what_it_gives_up() {
        for open in [
            "tcp/0.0.0.0:7447",
            "tcp/192.168.1.10:7447",
            "tcp/robot.local:7447",
        ] {
            let c = LinkConfig {
                listen: vec![open.into()],
                ..robot()
            };
            let e = c.validate().unwrap_err();
            assert_eq!(e.key, "link.tls", "{open}");
            assert!(e.reason.contains("make-link-certs.sh"), "{}", e.reason);
            assert!(e.reason.contains("steer"), "{}", e.reason);
            let insecure = LinkConfig {
                insecure_plaintext_any_host_can_steer: true,
                ..c
            };
            assert_eq!(insecure.validate(), Ok(()), "{open}");
            assert!(insecure.is_open_plaintext());
        }
        for lo in [
            "tcp/127.0.0.1:7447",
            "tcp/127.3.2.1:1",
            "tcp/[::1]:7447",
            "tcp/localhost:7447",
        ] {
            let c = LinkConfig {
                listen: vec![lo.into()],
                ..robot()
            };
            assert_eq!(c.validate(), Ok(()), "{lo}");
            assert!(!c.is_open_plaintext(), "{lo}");
        }
    }

    #[test]
    fn a_tls_link_is_all_tls_mutual_and_names_its_peer() {
        let ok = LinkConfig {
            listen: vec!["tls/0.0.0.0:7447".into()],
            tls: Some(tls()),
            ..robot()
        };
        assert_eq!(ok.validate(), Ok(()));
        assert!(!ok.is_open_plaintext());
        let key = |c: LinkConfig| c.validate().unwrap_err().key;
        assert_eq!(
            key(LinkConfig {
                listen: vec!["tls/0.0.0.0:7447".into(), "tcp/0.0.0.0:7448".into()],
                ..ok.clone()
            }),
            "link.listen",
            "tcp/ beside [link.tls]"
        );
        assert_eq!(
            key(LinkConfig {
                tls: Some(LinkTls {
                    mutual: Some(false),
                    ..tls()
                }),
                ..ok.clone()
            }),
            "link.tls.mutual"
        );
        assert_eq!(
            key(LinkConfig {
                tls: Some(LinkTls {
                    peer_common_name: " ".into(),
                    ..tls()
                }),
                ..ok.clone()
            }),
            "link.tls.peer_common_name"
        );
        assert_eq!(
            key(LinkConfig {
                insecure_plaintext_any_host_can_steer: true,
                ..ok.clone()
            }),
            "link.insecure_plaintext_any_host_can_steer"
        );
        assert_eq!(
            key(LinkConfig {
                clock_max_rtt_ms: 500,
                ..ok.clone()
            }),
            "link.clock_max_rtt_ms"
        );
        assert_eq!(
            key(LinkConfig {
                clock_probe_ms: 5_000,
                ..ok
            }),
            "link.clock_probe_ms"
        );
    }
}
