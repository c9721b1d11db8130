//! Certificates for the link's mutual TLS, made by the script a user runs
//! (`deploy/make-link-certs.sh`, with the `openssl` command that
//! `scripts/install-deps.sh` installs).

use crate::{assert_success, repo};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The files of one host's certificate in an authority's folder.
#[derive(Debug, Clone)]
pub struct HostCertificate {
    /// The authority's certificate (`ca.pem`).
    pub authority: PathBuf,
    /// The host's certificate (`NAME.pem`).
    pub certificate: PathBuf,
    /// Its private key (`NAME.key`).
    pub private_key: PathBuf,
}

/// Runs `deploy/make-link-certs.sh DIR SPECS...` (an authority in `dir`, made or
/// reused, and a certificate per `NAME[=SAN,...]`); the files of each host, in order.
pub fn link_certs(dir: &Path, specs: &[&str]) -> Vec<HostCertificate> {
    let out = Command::new("bash")
        .arg(repo().join("deploy/make-link-certs.sh"))
        .arg(dir)
        .args(specs)
        .output()
        .expect("run deploy/make-link-certs.sh");
    assert_success(&out, "deploy/make-link-certs.sh");
    specs
        .iter()
        .map(|spec| {
            let name = spec.split('=').next().unwrap_or(spec);
            HostCertificate {
                authority: dir.join("ca.pem"),
                certificate: dir.join(format!("{name}.pem")),
                private_key: dir.join(format!("{name}.key")),
            }
        })
        .collect()
}
