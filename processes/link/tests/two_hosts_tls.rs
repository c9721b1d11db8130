//! The link's TLS settings (`[link.tls]`) on a real Zenoh session (issues 13 and 29):
//! two sessions built by `session_config::zenoh_config`, one listening and one
//! connecting on `tls/127.0.0.1:PORT` with mutual TLS, carry a message; a connector
//! that trusts another authority, one without a certificate, one certified by another
//! authority, and one certified by the right authority under a name that is not the
//! pinned `peer_common_name`, carry nothing, either way. The certificates are made by
//! `deploy/make-link-certs.sh`. Traffic stays on loopback; every wait is bounded.
//!
//! `cargo test --release --workspace -- two_hosts` selects it.

use std::time::{Duration, Instant};
use vs_deployment::{CrossingService, LinkConfig, LinkTls};
use vs_link::session_config::zenoh_config;
use vs_test_support::{free_port, link_certs, HostCertificate};
use zenoh::Wait;

fn link(listen: Vec<String>, connect: Vec<String>, tls: LinkTls) -> LinkConfig {
    let robot = !listen.is_empty();
    LinkConfig {
        host: if robot { "robot" } else { "vision" }.into(),
        peer: if robot { "vision" } else { "robot" }.into(),
        listen,
        connect,
        send: vec![CrossingService::EpipoleMeasurements],
        receive: vec![CrossingService::DriveState],
        lease_ms: 1000,
        clock_probe_ms: 200,
        clock_max_rtt_ms: 40,
        tls: Some(tls),
        insecure_plaintext_any_host_can_steer: false,
    }
}

const KEY: &str = "vs/link/v1/test/tls";

/// Whether a message put by the connector reaches the listener, and one put by the
/// listener reaches the connector, within `within`: each puts every 100 ms until then
/// (at most `within / 100 ms` puts). `(to the listener, to the connector)`.
fn carries(
    listener: &zenoh::Session,
    connector_config: zenoh::Config,
    within: Duration,
) -> (bool, bool) {
    let subscriber = listener.declare_subscriber(KEY).wait().unwrap();
    let back_key = format!("{KEY}/back");
    let connector = zenoh::open(connector_config).wait().unwrap();
    let back = connector.declare_subscriber(&back_key).wait().unwrap();
    let until = Instant::now() + within;
    let (mut there, mut back_again) = (false, false);
    while Instant::now() < until && !(there && back_again) {
        connector.put(KEY, "hello").wait().unwrap();
        listener.put(&back_key, "hello").wait().unwrap();
        let hello = |s: zenoh::sample::Sample| s.payload().to_bytes().as_ref() == b"hello";
        there |= subscriber
            .recv_timeout(Duration::from_millis(50))
            .unwrap()
            .is_some_and(hello);
        back_again |= back
            .recv_timeout(Duration::from_millis(50))
            .unwrap()
            .is_some_and(hello);
    }
    connector.close().wait().unwrap();
    subscriber.undeclare().wait().unwrap();
    (there, back_again)
}

#[test]
fn two_hosts_link_over_mutual_tls_carries_only_between_certified_ends() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ours = link_certs(&d.join("pki"), &["robot", "pc", "mallory"]);
    let (robot_cert, pc_cert, mallory) = (&ours[0], &ours[1], &ours[2]);
    let theirs = link_certs(&d.join("other"), &["pc"]);
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let tls = |trusted: &HostCertificate, cert: &HostCertificate, peer: &str| LinkTls {
        root_ca_certificate: trusted.authority.clone(),
        certificate: cert.certificate.clone(),
        private_key: cert.private_key.clone(),
        peer_common_name: peer.into(),
        mutual: None,
    };
    let robot = link(
        vec![endpoint.clone()],
        vec![],
        tls(robot_cert, robot_cert, "pc"),
    );
    let listener = zenoh::open(zenoh_config(&robot).unwrap()).wait().unwrap();
    let pc = |t: LinkTls| zenoh_config(&link(vec![], vec![endpoint.clone()], t)).unwrap();
    let both = (true, true);
    let neither = (false, false);

    assert_eq!(
        carries(
            &listener,
            pc(tls(pc_cert, pc_cert, "robot")),
            Duration::from_secs(20)
        ),
        both,
        "the certified PC and the robot hear each other over mutual TLS"
    );
    // The robot's certificate is not signed by the authority this one trusts.
    assert_eq!(
        carries(
            &listener,
            pc(tls(&theirs[0], &theirs[0], "robot")),
            Duration::from_secs(3)
        ),
        neither,
        "a connector that trusts another authority carries nothing"
    );
    // Certified by another authority (under the PC's own name), trusting the robot's.
    assert_eq!(
        carries(
            &listener,
            pc(tls(pc_cert, &theirs[0], "robot")),
            Duration::from_secs(3)
        ),
        neither,
        "a connector certified by another authority carries nothing"
    );
    // It trusts the right authority but presents no certificate: mutual TLS refuses.
    let mut no_cert = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/endpoints", format!("[{endpoint:?}]")),
        (
            "transport/link/tls/root_ca_certificate",
            format!("{:?}", pc_cert.authority.to_string_lossy()),
        ),
    ] {
        no_cert.insert_json5(k, &v).unwrap();
    }
    assert_eq!(
        carries(&listener, no_cert, Duration::from_secs(3)),
        neither,
        "a connector without a certificate carries nothing"
    );
    // Certified by the robot's own authority, but not the pinned name: connected,
    // and neither heard nor told anything (the access-control list).
    assert_eq!(
        carries(
            &listener,
            pc(tls(mallory, mallory, "robot")),
            Duration::from_secs(3)
        ),
        neither,
        "a certified host that is not the pinned peer carries nothing either way"
    );
    // And the listener still takes the certified PC: the refusals were the link's.
    assert_eq!(
        carries(
            &listener,
            pc(tls(pc_cert, pc_cert, "robot")),
            Duration::from_secs(20)
        ),
        both,
        "the certified PC reaches the robot again"
    );
    listener.close().wait().unwrap();
}
