//! "Hosts" for the two-host tests: network namespaces that the test creates, the
//! first (the hub, the robot) joined to each other by a veth pair of its own, with
//! no default route. Host `k > 0` has `10.213.k.2` and reaches the hub at
//! `10.213.k.1`; nothing outside the namespaces is addressed. Each host can also
//! have private mounts of `/dev/shm` and `/tmp/iceoryx2`, so that iceoryx2 sees a
//! machine of its own. Deleted on drop.

use std::process::{Command, Stdio};

/// The namespaces, deleted on drop.
pub struct VethHosts {
    names: Vec<String>,
}

impl VethHosts {
    /// The hub's address as host `k` (1..) reaches it.
    pub fn hub_address(k: usize) -> String {
        format!("10.213.{k}.1")
    }

    /// Host `k`'s own address (1..).
    pub fn address(k: usize) -> String {
        format!("10.213.{k}.2")
    }

    /// `count` namespaces (at least 2) named after `tag`, or why they cannot be made
    /// here (not root, no `ip`, no netns support).
    pub fn create(tag: &str, count: usize) -> Result<Self, String> {
        assert!((2..=9).contains(&count), "2 to 9 hosts");
        let pid = std::process::id() % 100_000;
        let hosts = Self {
            names: (0..count).map(|k| format!("vs{tag}{k}_{pid}")).collect(),
        };
        let ip = |args: &[&str]| -> Result<(), String> {
            let out = Command::new("ip")
                .args(args)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .output()
                .map_err(|e| format!("ip: {e}"))?;
            if out.status.success() {
                Ok(())
            } else {
                Err(format!(
                    "ip {}: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&out.stderr).trim()
                ))
            }
        };
        for n in &hosts.names {
            ip(&["netns", "add", n])?;
            ip(&["-n", n, "link", "set", "lo", "up"])?;
        }
        let hub = &hosts.names[0];
        for (k, n) in hosts.names.iter().enumerate().skip(1) {
            let (a, b) = (format!("vh{k}a{pid}"), format!("vh{k}b{pid}"));
            ip(&[
                "link", "add", &a, "netns", hub, "type", "veth", "peer", "name", &b, "netns", n,
            ])?;
            ip(&[
                "-n",
                hub,
                "addr",
                "add",
                &format!("{}/24", Self::hub_address(k)),
                "dev",
                &a,
            ])?;
            ip(&[
                "-n",
                n,
                "addr",
                "add",
                &format!("{}/24", Self::address(k)),
                "dev",
                &b,
            ])?;
            ip(&["-n", hub, "link", "set", &a, "up"])?;
            ip(&["-n", n, "link", "set", &b, "up"])?;
        }
        Ok(hosts)
    }

    /// The command prefix that runs a program on host `k`, with its own `/dev/shm` and
    /// `/tmp/iceoryx2`.
    pub fn wrapper(&self, k: usize) -> Vec<String> {
        let script = "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec \"$@\"";
        [
            "ip",
            "netns",
            "exec",
            &self.names[k],
            "unshare",
            "--mount",
            "--propagation",
            "private",
            "sh",
            "-c",
            script,
            "host",
        ]
        .map(String::from)
        .to_vec()
    }
}

impl Drop for VethHosts {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Command::new("ip").args(["netns", "del", n]).status();
        }
    }
}
