//! The Zenoh configuration of a `[link]`: a peer with explicit endpoints only (no
//! multicast or gossip scouting, so nothing is sent to an address the file does not
//! name), the lease that bounds a silent peer, connection retries, and TLS.

use std::path::Path;
use vs_deployment::LinkConfig;

/// Why the Zenoh configuration could not be built.
#[derive(Debug)]
pub struct SessionConfigError {
    /// The Zenoh key.
    pub key: &'static str,
    /// Zenoh's reason.
    pub reason: String,
}

impl std::fmt::Display for SessionConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "zenoh config {}: {}", self.key, self.reason)
    }
}

impl std::error::Error for SessionConfigError {}

fn json_string(s: &str) -> String {
    // Debug formatting of a str is a valid JSON5 string literal for paths and
    // endpoints (quotes and backslashes escaped).
    format!("{s:?}")
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| json_string(s)).collect();
    format!("[{}]", quoted.join(","))
}

fn path(p: &Path) -> String {
    json_string(&p.to_string_lossy())
}

/// The `(key, JSON5 value)` pairs applied over Zenoh's defaults, in order.
pub fn settings(link: &LinkConfig) -> Vec<(&'static str, String)> {
    let mut s = vec![
        ("mode", json_string("peer")),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("listen/endpoints", json_list(&link.listen)),
        ("connect/endpoints", json_list(&link.connect)),
        // Keep trying the peer, quickly: a robot that reboots is back in seconds.
        ("connect/timeout_ms", "-1".into()),
        ("connect/exit_on_failure", "false".into()),
        (
            "connect/retry",
            "{period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2}".into(),
        ),
        ("transport/link/tx/lease", link.lease_ms.to_string()),
        ("adminspace/enabled", "false".into()),
        ("timestamping/enabled", "false".into()),
    ];
    if let Some(tls) = &link.tls {
        s.push((
            "transport/link/tls/root_ca_certificate",
            path(&tls.root_ca_certificate),
        ));
        s.push(("transport/link/tls/enable_mtls", tls.mutual.to_string()));
        if let (Some(cert), Some(key)) = (&tls.certificate, &tls.private_key) {
            let listener = !link.listen.is_empty();
            let (ck, kk) = if listener {
                (
                    "transport/link/tls/listen_certificate",
                    "transport/link/tls/listen_private_key",
                )
            } else {
                (
                    "transport/link/tls/connect_certificate",
                    "transport/link/tls/connect_private_key",
                )
            };
            s.push((ck, path(cert)));
            s.push((kk, path(key)));
        }
    }
    s
}

/// The Zenoh configuration of `link`.
pub fn zenoh_config(link: &LinkConfig) -> Result<zenoh::Config, SessionConfigError> {
    let mut config = zenoh::Config::default();
    for (key, value) in settings(link) {
        config
            .insert_json5(key, &value)
            .map_err(|e| SessionConfigError {
                key,
                reason: e.to_string(),
            })?;
    }
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_deployment::{CrossingService, LinkTls};

    fn link() -> LinkConfig {
        LinkConfig {
            host: "vision".into(),
            peer: "robot".into(),
            listen: vec![],
            connect: vec!["tcp/127.0.0.1:7447".into()],
            send: vec![CrossingService::EpipoleMeasurements],
            receive: vec![CrossingService::DriveState],
            lease_ms: 1000,
            clock_probe_ms: 200,
            tls: None,
        }
    }

    #[test]
    fn every_setting_is_a_key_zenoh_accepts() {
        zenoh_config(&link()).unwrap();
        let tls = LinkConfig {
            connect: vec!["tls/robot.local:7447".into()],
            tls: Some(LinkTls {
                root_ca_certificate: "/etc/vservo/ca.pem".into(),
                certificate: Some("/etc/vservo/pc.pem".into()),
                private_key: Some("/etc/vservo/pc.key".into()),
                mutual: true,
            }),
            ..link()
        };
        let s = settings(&tls);
        assert!(s
            .iter()
            .any(|(k, v)| *k == "transport/link/tls/connect_certificate"
                && v == "\"/etc/vservo/pc.pem\""));
        zenoh_config(&tls).unwrap();
    }

    #[test]
    fn scouting_is_off() {
        let s = settings(&link());
        for key in ["scouting/multicast/enabled", "scouting/gossip/enabled"] {
            assert!(s.contains(&(key, "false".to_string())), "{key}");
        }
    }
}
