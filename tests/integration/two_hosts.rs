//! The pipeline split across two "hosts" (issue 13): the robot's half (drive, link,
//! control) and the vision PC's half (link, camera, vision), each a `vservo run`
//! supervisor with its own iceoryx2 prefix, joined only by their `vs-link`s over
//! Zenoh.
//!
//! 1. On loopback: the run converges; the robot's link is killed in step 2, the robot
//!    stops on control's staleness limit, the supervisor restarts the link, and the
//!    run resumes and converges.
//! 2. In two network namespaces joined by a veth pair, each with private mounts of
//!    `/dev/shm` and `/tmp/iceoryx2`: the same run converges. The namespaces have no
//!    default route; the robot listens on its own veth address and the PC connects to
//!    it from inside its namespace. Skipped, with the reason, where namespaces cannot
//!    be made.
//!
//! `cargo test --release --workspace -- two_hosts` selects them.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use vs_ipc_types::monotonic_ns;
use vs_test_support::*;

/// Both halves' deployment files in `dir`, beside the `sim.toml` they extend, with the
/// robot listening on `listen` and the PC connecting to `connect`.
fn two_host_configs(dir: &Path, listen: &str, connect: &str) -> (PathBuf, PathBuf) {
    std::fs::copy(repo().join("configs/sim.toml"), dir.join("sim.toml")).unwrap();
    let write = |name: &str, from: &str, to: &str| {
        let text = std::fs::read_to_string(repo().join("configs").join(name)).unwrap();
        assert!(text.contains(from), "{name} has {from}");
        let path = dir.join(name);
        std::fs::write(&path, text.replace(from, to)).unwrap();
        path
    };
    (
        write(
            "two-host-robot.toml",
            "listen = [\"tcp/127.0.0.1:7447\"]",
            &format!("listen = [\"{listen}\"]"),
        ),
        write(
            "two-host-vision.toml",
            "connect = [\"tcp/127.0.0.1:7447\"]",
            &format!("connect = [\"{connect}\"]"),
        ),
    )
}

/// `vservo run ARGS --until-converged`, run through `wrapper` (empty: directly).
fn supervisor(wrapper: &[String], config: &Path, prefix: &str, dir: &Path, name: &str) -> Child {
    let mut argv: Vec<String> = wrapper.to_vec();
    argv.push(bin("vservo").to_string_lossy().into_owned());
    argv.extend(
        [
            "run",
            "--until-converged",
            "--config",
            &config.to_string_lossy(),
            "--prefix",
            prefix,
            "--json",
            &dir.join(format!("{name}.json")).to_string_lossy(),
            "--out",
            &dir.join(name).to_string_lossy(),
        ]
        .map(String::from),
    );
    let log = std::fs::File::create(dir.join(format!("{name}.stderr"))).unwrap();
    Command::new(&argv[0])
        .args(&argv[1..])
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap()
}

/// Waits (bounded) for `child` to exit; its exit code.
fn wait(child: &mut Child, what: &str, timeout: Duration) -> i32 {
    let until = Instant::now() + timeout;
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s.code().unwrap_or(-1);
        }
        if Instant::now() >= until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("watchdog: {what} did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn summary(dir: &Path, name: &str) -> serde_json::Value {
    let path = dir.join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        let log = std::fs::read_to_string(dir.join(format!("{name}.stderr"))).unwrap_or_default();
        let tail: Vec<&str> = log.lines().rev().take(30).collect();
        panic!(
            "no summary {} ({e}); its stderr ends:\n{}",
            path.display(),
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        )
    });
    serde_json::from_str(&text).unwrap()
}

fn stage_ms(s: &serde_json::Value, stage: &str, q: &str) -> f64 {
    s["latency"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["stage"] == stage)
        .unwrap_or_else(|| panic!("no stage {stage}"))[q]
        .as_f64()
        .unwrap()
}

/// Both halves converged within 3 cm and 1 degree, and agree on where the robot is.
fn assert_converged(robot: &serde_json::Value, vision: &serde_json::Value) {
    for (name, s) in [("robot", robot), ("vision", vision)] {
        eprintln!(
            "{name}: {} {:.2} cm {:.3} deg, link {}, vision_to_control p50 {} p99 {} ms",
            s["outcome"],
            s["position_error_m"].as_f64().unwrap() * 100.0,
            s["heading_error_deg"].as_f64().unwrap(),
            s["link"],
            stage_ms(s, "vision_to_control", "p50_ms"),
            stage_ms(s, "vision_to_control", "p99_ms"),
        );
        assert_eq!(s["outcome"], "converged", "{name}");
        assert!(s["position_error_m"].as_f64().unwrap() <= 0.03, "{name}");
        assert!(s["heading_error_deg"].as_f64().unwrap() <= 1.0, "{name}");
        assert_eq!(s["link"]["malformed"], 0, "{name}");
    }
    assert_eq!(
        robot["processes"],
        serde_json::json!(["drive", "link", "control"])
    );
    assert_eq!(
        vision["processes"],
        serde_json::json!(["link", "camera", "vision"])
    );
}

#[test]
fn two_hosts_on_loopback_converge_and_survive_a_link_kill() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let (robot_cfg, vision_cfg) = two_host_configs(dir.path(), &endpoint, &endpoint);
    let pid = std::process::id();
    let (rp, vp) = (format!("vs_2h_r{pid}_"), format!("vs_2h_v{pid}_"));
    let mut robot = supervisor(&[], &robot_cfg, &rp, dir.path(), "robot");
    let mut vision = supervisor(&[], &vision_cfg, &vp, dir.path(), "vision");
    let probe = Probe::new(&rp);

    // Step 2 under way, the robot moving: kill the robot's link.
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        assert!(
            Instant::now() < until,
            "watchdog: step 2 with the robot moving"
        );
        let mut in_step2 = false;
        while let Some(c) = probe.commands.receive().unwrap() {
            in_step2 = c.step == 2 && c.v_m_s.abs() > 0.05;
        }
        if in_step2 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let links = pids_of("vs-link", &rp);
    assert_eq!(links.len(), 1, "one link on the robot: {links:?}");
    kill(links[0], "-KILL");
    let killed_ns = monotonic_ns();

    // The robot stops on its own: control holds once its newest measurement is older
    // than measurement_timeout_s (0.2 s), and the drive applies the hold at once.
    let mut last_moving_command_ns = killed_ns;
    let until = Instant::now() + Duration::from_secs(5);
    let stopped_ns = loop {
        assert!(Instant::now() < until, "watchdog: the robot stops");
        while let Some(c) = probe.commands.receive().unwrap() {
            if !c.holding.is_true() && (c.v_m_s != 0.0 || c.omega_rad_s != 0.0) {
                last_moving_command_ns = monotonic_ns();
            }
        }
        let mut stopped_at = None;
        while let Some(s) = probe.states.receive().unwrap() {
            if stopped(&s) {
                stopped_at.get_or_insert(monotonic_ns());
            } else {
                stopped_at = None;
            }
        }
        if let Some(t) = stopped_at {
            break t;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let after_kill_ms = (stopped_ns - killed_ns) as f64 / 1e6;
    let after_last_command_ms = stopped_ns.saturating_sub(last_moving_command_ns) as f64 / 1e6;
    eprintln!(
        "link killed: robot stopped {after_kill_ms:.1} ms after the kill, {after_last_command_ms:.1} ms after the last moving command"
    );
    // 0.2 s of staleness, plus one 200 Hz tick and 10 ms drive states, with margin
    // for a shared machine.
    assert!(after_kill_ms <= 350.0, "{after_kill_ms} ms");
    // Issue 13's bound: stopped within 150 ms of the last command that moved it.
    assert!(
        after_last_command_ms <= 150.0,
        "{after_last_command_ms} ms after the last moving command"
    );

    // The supervisor restarts the link; the run resumes and converges.
    assert_eq!(
        wait(
            &mut robot,
            "the robot's supervisor",
            Duration::from_secs(120)
        ),
        0
    );
    assert_eq!(
        wait(&mut vision, "the PC's supervisor", Duration::from_secs(30)),
        0
    );
    let (r, v) = (summary(dir.path(), "robot"), summary(dir.path(), "vision"));
    assert_converged(&r, &v);
    assert!(
        r["restarts"]["link"].as_u64().unwrap() >= 1,
        "the link was restarted"
    );
    assert!(
        v["link"]["peer_losses"].as_u64().unwrap() >= 1,
        "the PC saw the loss"
    );
    assert!(
        v["link"]["peer_returns"].as_u64().unwrap() >= 1,
        "and the return"
    );
    probe.finish(&rp);
    let left = leftovers(&vp);
    assert!(left.is_empty(), "iceoryx2 resources left behind: {left:?}");
}

/// Two network namespaces joined by a veth pair, deleted on drop.
struct Namespaces {
    names: [String; 2],
}

impl Namespaces {
    const ROBOT_ADDR: &'static str = "10.213.0.1";
    const VISION_ADDR: &'static str = "10.213.0.2";

    /// The namespaces, or why they cannot be made here.
    fn create() -> Result<Self, String> {
        let pid = std::process::id() % 100_000;
        let ns = Self {
            names: [format!("vs2h_r{pid}"), format!("vs2h_v{pid}")],
        };
        let [r, v] = &ns.names;
        let (vr, vv) = (format!("vsr{pid}"), format!("vsv{pid}"));
        let steps: Vec<Vec<String>> = vec![
            vec!["netns".into(), "add".into(), r.clone()],
            vec!["netns".into(), "add".into(), v.clone()],
            vec![
                "link".into(),
                "add".into(),
                vr.clone(),
                "netns".into(),
                r.clone(),
                "type".into(),
                "veth".into(),
                "peer".into(),
                "name".into(),
                vv.clone(),
                "netns".into(),
                v.clone(),
            ],
            vec![
                "-n".into(),
                r.clone(),
                "addr".into(),
                "add".into(),
                format!("{}/30", Self::ROBOT_ADDR),
                "dev".into(),
                vr.clone(),
            ],
            vec![
                "-n".into(),
                v.clone(),
                "addr".into(),
                "add".into(),
                format!("{}/30", Self::VISION_ADDR),
                "dev".into(),
                vv.clone(),
            ],
            vec![
                "-n".into(),
                r.clone(),
                "link".into(),
                "set".into(),
                vr,
                "up".into(),
            ],
            vec![
                "-n".into(),
                v.clone(),
                "link".into(),
                "set".into(),
                vv,
                "up".into(),
            ],
            vec![
                "-n".into(),
                r.clone(),
                "link".into(),
                "set".into(),
                "lo".into(),
                "up".into(),
            ],
            vec![
                "-n".into(),
                v.clone(),
                "link".into(),
                "set".into(),
                "lo".into(),
                "up".into(),
            ],
        ];
        for step in steps {
            let out = Command::new("ip")
                .args(&step)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .output()
                .map_err(|e| format!("ip: {e}"))?;
            if !out.status.success() {
                return Err(format!(
                    "ip {}: {}",
                    step.join(" "),
                    String::from_utf8_lossy(&out.stderr).trim()
                ));
            }
        }
        Ok(ns)
    }

    /// The command prefix that runs a program in namespace `i` with its own
    /// `/dev/shm` and `/tmp/iceoryx2`: a host of its own for iceoryx2.
    fn wrapper(&self, i: usize) -> Vec<String> {
        let script = "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec \"$@\"";
        [
            "ip",
            "netns",
            "exec",
            &self.names[i],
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

impl Drop for Namespaces {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Command::new("ip").args(["netns", "del", n]).status();
        }
    }
}

#[test]
fn two_hosts_in_network_namespaces_converge() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ns = match Namespaces::create() {
        Ok(ns) => ns,
        Err(why) => {
            eprintln!("SKIPPED two_hosts_in_network_namespaces_converge: network namespaces cannot be made here: {why}");
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    // The robot listens on its own veth address; the PC connects to it from inside
    // its namespace. Nothing else is addressed.
    let endpoint = format!("tcp/{}:{}", Namespaces::ROBOT_ADDR, 7447);
    let (robot_cfg, vision_cfg) = two_host_configs(dir.path(), &endpoint, &endpoint);
    let pid = std::process::id();
    let (rp, vp) = (format!("vs_2n_r{pid}_"), format!("vs_2n_v{pid}_"));
    let mut robot = supervisor(&ns.wrapper(0), &robot_cfg, &rp, dir.path(), "robot");
    let mut vision = supervisor(&ns.wrapper(1), &vision_cfg, &vp, dir.path(), "vision");
    let robot_code = wait(
        &mut robot,
        "the robot's supervisor",
        Duration::from_secs(120),
    );
    let vision_code = wait(&mut vision, "the PC's supervisor", Duration::from_secs(30));
    let (r, v) = (summary(dir.path(), "robot"), summary(dir.path(), "vision"));
    assert_eq!((robot_code, vision_code), (0, 0));
    assert_converged(&r, &v);
    assert!(
        leftovers(&rp).is_empty() && leftovers(&vp).is_empty(),
        "the namespaces' iceoryx2 files are private: none here"
    );
}
