//! The Zenoh configuration of a `[link]`: a peer with explicit endpoints only (no
//! multicast or gossip scouting, so nothing is sent to an address the file does not
//! name), the lease that bounds a silent peer, connection retries, mutual TLS, an
//! access-control list that hears only the pinned peer, and bounds on what a peer can
//! make this host hold.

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

/// The largest message the link takes, bytes. Every crossing message is under 1 KiB
/// (`crossing::encode`); Zenoh's default is 1 GiB.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;
/// Sessions the listener holds at once (the peer, and one it reconnects with before
/// the old one's lease ends); Zenoh's default is 1000.
pub const MAX_SESSIONS: usize = 4;
/// Handshakes in progress at once; Zenoh's default is 100.
pub const MAX_PENDING_HANDSHAKES: usize = 4;

/// Every kind of message that Zenoh's access control knows.
const ALL_MESSAGES: &str = "[\"put\", \"delete\", \"declare_subscriber\", \"query\", \"declare_queryable\", \"reply\", \"liveliness_token\", \"declare_liveliness_subscriber\", \"liveliness_query\"]";

/// The access-control list: everything is denied, both ways, except the link's own
/// keys with the peer. With TLS the peer is the one host whose certificate's common
/// name is pinned; a plaintext link (loopback, or explicitly open) has no identity to
/// pin, and only the keys are limited.
fn access_control(link: &LinkConfig) -> String {
    let subject = match &link.tls {
        Some(t) => format!(
            "{{id: \"peer\", cert_common_names: [{}]}}",
            json_string(&t.peer_common_name)
        ),
        None => "{id: \"peer\", link_protocols: [\"tcp\"]}".to_string(),
    };
    format!(
        "{{enabled: true, default_permission: \"deny\", rules: [{{id: \"link\", key_exprs: [{}], messages: {ALL_MESSAGES}, flows: [\"ingress\", \"egress\"], permission: \"allow\"}}], subjects: [{subject}], policies: [{{rules: [\"link\"], subjects: [\"peer\"]}}]}}",
        json_string(&format!("{}/**", crate::crossing::KEY_ROOT))
    )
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
        (
            "transport/link/rx/max_message_size",
            MAX_MESSAGE_BYTES.to_string(),
        ),
        ("transport/unicast/max_sessions", MAX_SESSIONS.to_string()),
        ("transport/unicast/max_links", "1".into()),
        (
            "transport/unicast/accept_pending",
            MAX_PENDING_HANDSHAKES.to_string(),
        ),
        ("transport/unicast/accept_timeout", "2000".into()),
        ("access_control", access_control(link)),
    ];
    if let Some(tls) = &link.tls {
        s.push((
            "transport/link/tls/root_ca_certificate",
            path(&tls.root_ca_certificate),
        ));
        s.push(("transport/link/tls/enable_mtls", "true".into()));
        // The same certificate whichever way the connection goes.
        for (ck, kk) in [
            (
                "transport/link/tls/listen_certificate",
                "transport/link/tls/listen_private_key",
            ),
            (
                "transport/link/tls/connect_certificate",
                "transport/link/tls/connect_private_key",
            ),
        ] {
            s.push((ck, path(&tls.certificate)));
            s.push((kk, path(&tls.private_key)));
        }
    }
    s
}

/// Says at start-up how the link is protected; a plaintext link on a network, as a
/// warning every time.
pub fn log_protection(link: &LinkConfig) {
    match &link.tls {
        Some(tls) => tracing::info!(
            peer_common_name = %tls.peer_common_name,
            "mutual TLS: only the peer with this certificate name is heard"
        ),
        None if link.is_open_plaintext() => tracing::warn!(
            listen = ?link.listen,
            connect = ?link.connect,
            "INSECURE: plaintext on a network (link.insecure_plaintext_any_host_can_steer): any host that reaches these endpoints can steer the robot and read its commands"
        ),
        None => tracing::info!("plaintext on loopback only"),
    }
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
            clock_max_rtt_ms: 40,
            tls: None,
            insecure_plaintext_any_host_can_steer: false,
        }
    }

    #[test]
    fn every_setting_is_a_key_zenoh_accepts() {
        zenoh_config(&link()).unwrap();
        let tls = LinkConfig {
            connect: vec!["tls/robot.local:7447".into()],
            tls: Some(LinkTls {
                root_ca_certificate: "/etc/vservo/ca.pem".into(),
                certificate: "/etc/vservo/pc.pem".into(),
                private_key: "/etc/vservo/pc.key".into(),
                peer_common_name: "robot".into(),
                mutual: None,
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
    fn only_the_link_keys_of_the_pinned_peer_are_allowed_and_sizes_are_bounded() {
        let s = settings(&link());
        let acl = &s.iter().find(|(k, _)| *k == "access_control").unwrap().1;
        assert!(acl.contains("default_permission: \"deny\""), "{acl}");
        assert!(acl.contains("\"vs/link/v1/**\""), "{acl}");
        assert!(s.contains(&("transport/link/rx/max_message_size", "65536".into())));
        let tls = LinkConfig {
            tls: Some(LinkTls {
                root_ca_certificate: "ca.pem".into(),
                certificate: "pc.pem".into(),
                private_key: "pc.key".into(),
                peer_common_name: "robot-7".into(),
                mutual: None,
            }),
            connect: vec!["tls/robot:7447".into()],
            ..link()
        };
        let s = settings(&tls);
        let acl = &s.iter().find(|(k, _)| *k == "access_control").unwrap().1;
        assert!(acl.contains("cert_common_names: [\"robot-7\"]"), "{acl}");
    }

    #[test]
    fn scouting_is_off() {
        let s = settings(&link());
        for key in ["scouting/multicast/enabled", "scouting/gossip/enabled"] {
            assert!(s.contains(&(key, "false".to_string())), "{key}");
        }
    }
}
