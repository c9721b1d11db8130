//! A network namespace of the test's own, for everything that starts a DDS
//! participant (ROS 2): DDS discovers by multicast, and in the host's namespace `lo`
//! has no multicast, so a participant would multicast on the external interface.
//!
//! The namespace has only `lo`, up, with multicast on and a multicast route on it:
//! no default route, nothing reaches another machine. A holder process keeps it
//! alive; the test's processes join it with `nsenter`, which `exec`s them, so a
//! child's pid is the program's own (a SIGKILL reaches the program itself).

use crate::child::ChildGuard;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

/// A namespace with only `lo` (multicast on), alive as long as this value.
pub struct NetNamespace {
    holder: ChildGuard,
}

const SETUP: &str = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && echo ready && exec sleep 86400";

impl NetNamespace {
    /// Creates one, or says why it cannot be (not root, no `unshare`/`ip`, a
    /// sandbox that forbids namespaces): the caller skips with that reason.
    pub fn create() -> Result<Self, String> {
        // SAFETY: geteuid(2) has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("joining a namespace with nsenter needs root".into());
        }
        let mut child = Command::new("unshare")
            .args(["--net", "--", "sh", "-c", SETUP])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("unshare: {e}"))?;
        let stdout = child.stdout.take().expect("piped");
        let mut line = String::new();
        let _ = BufReader::new(stdout).read_line(&mut line);
        if line.trim() != "ready" {
            let _ = child.kill();
            let out = child.wait_with_output().map_err(|e| e.to_string())?;
            return Err(format!(
                "could not set up a network namespace: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(Self {
            holder: ChildGuard(child),
        })
    }

    /// `program` to be run inside the namespace.
    pub fn command(&self, program: impl AsRef<Path>) -> Command {
        let mut c = Command::new("nsenter");
        c.arg(format!("--net=/proc/{}/ns/net", self.holder.id()))
            .arg("--")
            .arg(program.as_ref());
        c
    }
}

/// A namespace, or `None` after printing why the calling test is skipped.
pub fn namespace_or_skip(test: &str) -> Option<NetNamespace> {
    match NetNamespace::create() {
        Ok(ns) => Some(ns),
        Err(why) => {
            eprintln!("SKIPPED {test}: no network namespace of its own ({why}); DDS must not multicast off the machine");
            None
        }
    }
}
