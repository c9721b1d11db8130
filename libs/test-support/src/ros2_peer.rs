//! The ROS 2 tests' peer, which this project did not write: Eclipse Cyclone DDS
//! (ROS 2's `rmw_cyclonedds` middleware) through `tests/peers/cyclonedds_peer.py`,
//! run in the test's network namespace. It prints one JSON object per line; they are
//! collected as they come.

use crate::binaries::repo;
use crate::child::ChildGuard;
use crate::netns::NetNamespace;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The venv's Python with `cyclonedds`, `rosbags` and `mcap_ros2`
/// (`scripts/install-deps.sh` makes it), or why there is none.
pub fn peer_python() -> Result<PathBuf, String> {
    let python = repo().join("target/cyclonedds-venv/bin/python");
    let ok = std::process::Command::new(&python)
        .args(["-c", "import cyclonedds, rosbags, mcap_ros2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        Ok(python)
    } else {
        Err(format!(
            "{} cannot import cyclonedds, rosbags and mcap_ros2: run scripts/install-deps.sh",
            python.display()
        ))
    }
}

/// A namespace for a test with the peer, or `None` after printing why the test is
/// skipped (no peer installed, or no namespace can be made).
pub fn peer_namespace_or_skip(test: &str) -> Option<NetNamespace> {
    if let Err(why) = peer_python() {
        eprintln!("SKIPPED {test}: {why}");
        return None;
    }
    crate::netns::namespace_or_skip(test)
}

/// A running peer.
pub struct Peer {
    child: Option<ChildGuard>,
    events: Arc<Mutex<Vec<Value>>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Peer {
    /// Starts `cyclonedds_peer.py ARGS` in `ns` and waits (up to 30 s) for it to say
    /// it is ready.
    pub fn start(ns: &NetNamespace, args: &[&str]) -> Self {
        let python = peer_python().unwrap_or_else(|e| panic!("{e}"));
        let mut child = ns
            .command(python)
            .arg(repo().join("tests/peers/cyclonedds_peer.py"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("start the Cyclone DDS peer: {e}"));
        let stdout = child.stdout.take().expect("piped");
        let events = Arc::new(Mutex::new(vec![]));
        let sink = events.clone();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                match serde_json::from_str(&line) {
                    Ok(v) => sink.lock().unwrap().push(v),
                    Err(_) => eprintln!("peer: {line}"),
                }
            }
        });
        let mut peer = Self {
            child: Some(ChildGuard(child)),
            events,
            reader: Some(reader),
        };
        let until = Instant::now() + Duration::from_secs(30);
        while !peer.events().iter().any(|e| e["event"] == "ready") {
            if let Some(status) = peer
                .child
                .as_mut()
                .and_then(|c| c.child().try_wait().unwrap())
            {
                panic!("the Cyclone DDS peer exited before it was ready ({status}): {args:?}");
            }
            assert!(
                Instant::now() < until,
                "watchdog: the Cyclone DDS peer is not ready"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        peer
    }

    /// Waits until a command (`"event": "cmd"`) from the `from`-th on satisfies
    /// `pred`; panics after `timeout`.
    pub fn wait_for_command(
        &self,
        from: usize,
        pred: impl Fn(&Value) -> bool,
        timeout: Duration,
    ) -> Value {
        let until = Instant::now() + timeout;
        loop {
            let found = self
                .events
                .lock()
                .unwrap()
                .iter()
                .filter(|e| e["event"] == "cmd")
                .skip(from)
                .find(|e| pred(e))
                .cloned();
            if let Some(e) = found {
                return e;
            }
            assert!(
                Instant::now() < until,
                "watchdog: the peer did not report the awaited event"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// The events so far.
    pub fn events(&self) -> Vec<Value> {
        self.events.lock().unwrap().clone()
    }

    /// The commands (`"event": "cmd"`) so far.
    pub fn commands(&self) -> Vec<Value> {
        self.events()
            .into_iter()
            .filter(|e| e["event"] == "cmd")
            .collect()
    }

    /// Stops it (SIGTERM): every event, its `end` included.
    pub fn finish(mut self) -> Vec<Value> {
        drop(self.child.take());
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        self.events()
    }
}
