//! The link's TLS settings (`[link.tls]`) on a real Zenoh session (issue 13): two
//! sessions built by `session_config::zenoh_config`, one listening and one
//! connecting on `tls/127.0.0.1:PORT` with mutual TLS, carry a message; a connector
//! that trusts another authority, and one without a certificate, carry nothing.
//! The certificates are made here with the `openssl` command (installed by
//! `scripts/install-deps.sh`). Traffic stays on loopback; every wait is bounded.
//!
//! `cargo test --release --workspace -- two_hosts` selects it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use vs_deployment::{CrossingService, LinkConfig, LinkTls};
use vs_link::session_config::zenoh_config;
use vs_test_support::assert_success;
use vs_test_support::free_port;
use zenoh::Wait;

fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run openssl (scripts/install-deps.sh installs it)");
    assert_success(&out, &format!("openssl {args:?}"));
}

/// A certificate authority `NAME-ca.pem` (key `NAME-ca.key`) in `dir`.
fn authority(dir: &Path, name: &str) -> PathBuf {
    let (key, pem) = (format!("{name}-ca.key"), format!("{name}-ca.pem"));
    openssl(
        dir,
        &[
            "genpkey",
            "-algorithm",
            "EC",
            "-pkeyopt",
            "ec_paramgen_curve:P-256",
            "-out",
            &key,
        ],
    );
    openssl(
        dir,
        &[
            "req",
            "-x509",
            "-new",
            "-key",
            &key,
            "-out",
            &pem,
            "-days",
            "2",
            "-subj",
            &format!("/CN={name} test authority"),
        ],
    );
    dir.join(pem)
}

/// `NAME.pem` and `NAME.key`, for 127.0.0.1, signed by the authority `CA`.
fn certificate(dir: &Path, ca: &str, name: &str) -> (PathBuf, PathBuf) {
    let (key, csr, pem, ext) = (
        format!("{name}.key"),
        format!("{name}.csr"),
        format!("{name}.pem"),
        format!("{name}.ext"),
    );
    std::fs::write(
        dir.join(&ext),
        "basicConstraints=CA:FALSE\nsubjectAltName=IP:127.0.0.1,DNS:localhost\nkeyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n",
    )
    .unwrap();
    openssl(
        dir,
        &[
            "genpkey",
            "-algorithm",
            "EC",
            "-pkeyopt",
            "ec_paramgen_curve:P-256",
            "-out",
            &key,
        ],
    );
    openssl(
        dir,
        &[
            "req",
            "-new",
            "-key",
            &key,
            "-out",
            &csr,
            "-subj",
            &format!("/CN={name}"),
        ],
    );
    openssl(
        dir,
        &[
            "x509",
            "-req",
            "-in",
            &csr,
            "-CA",
            &format!("{ca}-ca.pem"),
            "-CAkey",
            &format!("{ca}-ca.key"),
            "-CAcreateserial",
            "-out",
            &pem,
            "-days",
            "2",
            "-extfile",
            &ext,
        ],
    );
    (dir.join(pem), dir.join(key))
}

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
        tls: Some(tls),
    }
}

const KEY: &str = "vs/link/v1/test/tls";

/// Whether a message put by the connector reaches the listener within `within`: the
/// connector puts every 100 ms until then (at most `within / 100 ms` puts).
fn carries(listener: &zenoh::Session, connector_config: zenoh::Config, within: Duration) -> bool {
    let subscriber = listener.declare_subscriber(KEY).wait().unwrap();
    let connector = zenoh::open(connector_config).wait().unwrap();
    let until = Instant::now() + within;
    let mut carried = false;
    while Instant::now() < until && !carried {
        connector.put(KEY, "hello").wait().unwrap();
        carried = subscriber
            .recv_timeout(Duration::from_millis(100))
            .unwrap()
            .is_some_and(|s| s.payload().to_bytes().as_ref() == b"hello");
    }
    connector.close().wait().unwrap();
    subscriber.undeclare().wait().unwrap();
    carried
}

#[test]
fn two_hosts_link_over_mutual_tls_carries_only_between_certified_ends() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ca = authority(d, "robot");
    let (robot_pem, robot_key) = certificate(d, "robot", "robot");
    let (pc_pem, pc_key) = certificate(d, "robot", "pc");
    let other_ca = authority(d, "other");
    let (other_pem, other_key) = certificate(d, "other", "intruder");
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let tls = |ca: &Path, cert: Option<(&PathBuf, &PathBuf)>| LinkTls {
        root_ca_certificate: ca.to_path_buf(),
        certificate: cert.map(|c| c.0.clone()),
        private_key: cert.map(|c| c.1.clone()),
        mutual: true,
    };
    let robot = link(
        vec![endpoint.clone()],
        vec![],
        tls(&ca, Some((&robot_pem, &robot_key))),
    );
    let listener = zenoh::open(zenoh_config(&robot).unwrap()).wait().unwrap();
    let pc = |t: LinkTls| zenoh_config(&link(vec![], vec![endpoint.clone()], t)).unwrap();

    assert!(
        carries(
            &listener,
            pc(tls(&ca, Some((&pc_pem, &pc_key)))),
            Duration::from_secs(20)
        ),
        "the certified PC reaches the robot over mutual TLS"
    );
    // The robot's certificate is not signed by the authority this one trusts.
    assert!(
        !carries(
            &listener,
            pc(tls(&other_ca, Some((&other_pem, &other_key)))),
            Duration::from_secs(3)
        ),
        "a connector that trusts another authority carries nothing"
    );
    // It trusts the right authority but has no certificate: mutual TLS refuses it.
    assert!(
        !carries(&listener, pc(tls(&ca, None)), Duration::from_secs(3)),
        "a connector without a certificate carries nothing"
    );
    // One certified by another authority, trusting the robot's: refused too.
    assert!(
        !carries(
            &listener,
            pc(tls(&ca, Some((&other_pem, &other_key)))),
            Duration::from_secs(3)
        ),
        "a connector certified by another authority carries nothing"
    );
    // And the listener still takes the certified PC: the refusals were TLS's.
    assert!(
        carries(
            &listener,
            pc(tls(&ca, Some((&pc_pem, &pc_key)))),
            Duration::from_secs(20)
        ),
        "the certified PC reaches the robot again"
    );
    listener.close().wait().unwrap();
}
