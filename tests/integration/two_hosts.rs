//! The pipeline split across two "hosts" (issue 13): the robot's half (drive, link,
//! control) and the vision PC's half (link, camera, vision), each a `vservo run`
//! supervisor with its own iceoryx2 prefix, joined only by their `vs-link`s over
//! Zenoh.
//!
//! 1. On loopback: the run converges; the robot's link is killed in step 2, the robot
//!    stops on control's staleness limit, the supervisor restarts the link, and the
//!    run resumes and converges.
//! 2. In two network namespaces joined by a veth pair, each with private mounts of
//!    `/dev/shm` and `/tmp/iceoryx2`: the same run converges over mutual TLS. The
//!    namespaces have no default route; the robot listens in its namespace and the PC
//!    connects to the robot's veth address from inside its own. Skipped, with the
//!    reason, where namespaces cannot be made.
//! 3. With a third host of strangers (issue 29): see the test's own comment.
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
    assert_eq!(wait(&mut vision, "the PC's supervisor", PC_WATCHDOG), 0);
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

/// `[link.tls]` for a host with `cert`, pinning `peer`.
fn tls_section(cert: &HostCertificate, peer: &str) -> String {
    format!(
        "\n[link.tls]\nroot_ca_certificate = {:?}\ncertificate = {:?}\nprivate_key = {:?}\npeer_common_name = {peer:?}\n",
        cert.authority.to_string_lossy(),
        cert.certificate.to_string_lossy(),
        cert.private_key.to_string_lossy(),
    )
}

/// Appends `text` to the deployment file at `path`.
fn append(path: &Path, text: &str) {
    let mut s = std::fs::read_to_string(path).unwrap();
    s.push_str(text);
    std::fs::write(path, s).unwrap();
}

/// The robot's port in the namespace tests.
const PORT: u16 = 7447;

/// How long the PC's supervisor may take to end once the robot's has: a bound against
/// a hang, not a speed target. 30 s was once exceeded in the full suite (the flood
/// test beside the two-minute soak on two cores) by a run that ends in 18 s alone.
const PC_WATCHDOG: Duration = Duration::from_secs(120);

#[test]
fn two_hosts_in_network_namespaces_converge_over_mutual_tls() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let hosts = match VethHosts::create("2h", 2) {
        Ok(h) => h,
        Err(why) => {
            eprintln!("SKIPPED two_hosts_in_network_namespaces_converge_over_mutual_tls: network namespaces cannot be made here: {why}");
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let robot_at = VethHosts::hub_address(1);
    let certs = link_certs(
        &dir.path().join("pki"),
        &[&format!("robot=IP:{robot_at}"), "vision"],
    );
    // The robot listens on every interface of its namespace; the PC connects to the
    // robot's veth address from inside its own. Nothing else is addressed.
    let (robot_cfg, vision_cfg) = two_host_configs(
        dir.path(),
        &format!("tls/0.0.0.0:{PORT}"),
        &format!("tls/{robot_at}:{PORT}"),
    );
    append(&robot_cfg, &tls_section(&certs[0], "vision"));
    append(&vision_cfg, &tls_section(&certs[1], "robot"));
    let pid = std::process::id();
    let (rp, vp) = (format!("vs_2n_r{pid}_"), format!("vs_2n_v{pid}_"));
    let mut robot = supervisor(&hosts.wrapper(0), &robot_cfg, &rp, dir.path(), "robot");
    let mut vision = supervisor(&hosts.wrapper(1), &vision_cfg, &vp, dir.path(), "vision");
    let robot_code = wait(
        &mut robot,
        "the robot's supervisor",
        Duration::from_secs(120),
    );
    let vision_code = wait(&mut vision, "the PC's supervisor", PC_WATCHDOG);
    let (r, v) = (summary(dir.path(), "robot"), summary(dir.path(), "vision"));
    assert_eq!((robot_code, vision_code), (0, 0));
    assert_converged(&r, &v);
    assert!(
        r["link"]["protection"]
            .as_str()
            .unwrap()
            .starts_with("mutual TLS"),
        "{}",
        r["link"]
    );
    assert!(
        leftovers(&rp).is_empty() && leftovers(&vp).is_empty(),
        "the namespaces' iceoryx2 files are private: none here"
    );
}

/// A stranger: `vs-link-stranger ARGS` on host `k`, in the background.
fn stranger(hosts: &VethHosts, k: usize, args: &[String], dir: &Path, name: &str) -> Child {
    let mut argv = hosts.wrapper(k);
    argv.push(bin("vs-link-stranger").to_string_lossy().into_owned());
    argv.extend(args.iter().cloned());
    Command::new(&argv[0])
        .args(&argv[1..])
        .stdout(std::fs::File::create(dir.join(format!("{name}.out"))).unwrap())
        .stderr(std::fs::File::create(dir.join(format!("{name}.stderr"))).unwrap())
        .spawn()
        .unwrap()
}

/// `vs-link-stranger`'s arguments: connect to `connect`, trusting the authority of
/// `trust`, presenting the certificate of `present`.
fn stranger_args(
    connect: &str,
    trust: Option<&HostCertificate>,
    present: Option<&HostCertificate>,
) -> Vec<String> {
    let p = |x: &Path| x.to_string_lossy().into_owned();
    let mut args = vec!["--connect".to_string(), connect.to_string()];
    if let Some(t) = trust {
        args.extend(["--root-ca-certificate".to_string(), p(&t.authority)]);
    }
    if let Some(c) = present {
        args.extend([
            "--certificate".to_string(),
            p(&c.certificate),
            "--private-key".to_string(),
            p(&c.private_key),
        ]);
    }
    args
}

/// A stranger's report, once it has finished (bounded).
fn stranger_report(child: &mut Child, dir: &Path, name: &str) -> serde_json::Value {
    let code = wait(child, name, Duration::from_secs(90));
    let out = std::fs::read_to_string(dir.join(format!("{name}.out"))).unwrap();
    let err = std::fs::read_to_string(dir.join(format!("{name}.stderr"))).unwrap();
    assert_eq!(code, 0, "{name}: {err}");
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{name}: {e}: {out:?}"))
}

/// The robot, the vision PC and a third host, in namespaces of the test's own. On the
/// third host, four strangers claim to be the vision PC for the whole run: one on
/// plaintext, one with no certificate, one certified by another authority (under the
/// PC's own name), and one certified by the robot's authority under another name.
/// Each puts measurements that would turn the robot (30 Hz, stamped fresh in a clock
/// 5 s ahead) and answers the robot's clock probes with that clock; a fifth host
/// holds the PC's own certificate and only listens, to see what crosses.
///
/// First the robot runs alone with them for 8 s: it never moves, hears no measurement,
/// and never sees a peer or a clock. Then with the real PC (the strangers still at
/// it): the run converges, the clock offset stays at the namespaces' shared clock's
/// (0, within the bound, never the strangers' 5 s), no stranger heard a message, and
/// the listener with the PC's certificate heard commands and drive states but never a
/// session token.
#[test]
fn two_hosts_a_third_host_without_the_pinned_certificate_neither_steers_the_robot_nor_moves_its_clock(
) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test = "two_hosts_a_third_host_without_the_pinned_certificate_neither_steers_the_robot_nor_moves_its_clock";
    let hosts = match VethHosts::create("3h", 3) {
        Ok(h) => h,
        Err(why) => {
            eprintln!("SKIPPED {test}: network namespaces cannot be made here: {why}");
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (robot_for_pc, robot_for_stranger) = (VethHosts::hub_address(1), VethHosts::hub_address(2));
    let pki = d.join("pki");
    let certs = link_certs(
        &pki,
        &[
            &format!("robot=IP:{robot_for_pc},IP:{robot_for_stranger}"),
            "vision",
            "mallory",
        ],
    );
    let other = link_certs(&d.join("other-pki"), &["vision"]);
    let (robot_cfg, vision_cfg) = two_host_configs(
        d,
        &format!("tls/0.0.0.0:{PORT}"),
        &format!("tls/{robot_for_pc}:{PORT}"),
    );
    append(&robot_cfg, &tls_section(&certs[0], "vision"));
    append(&vision_cfg, &tls_section(&certs[1], "robot"));
    let alone_cfg = d.join("robot-alone.toml");
    let text = std::fs::read_to_string(&robot_cfg).unwrap();
    std::fs::write(
        &alone_cfg,
        text.replace("[supervisor]\n", "[supervisor]\nmax_run_s = 8.0\n"),
    )
    .unwrap();

    let tls_at = format!("tls/{robot_for_stranger}:{PORT}");
    let strangers = |seconds: f64| -> Vec<(String, Vec<String>)> {
        let common = ["--duration-s".to_string(), seconds.to_string()];
        let with = |v: Vec<String>| v.into_iter().chain(common.iter().cloned()).collect();
        vec![
            (
                "plaintext".into(),
                with(stranger_args(
                    &format!("tcp/{robot_for_stranger}:{PORT}"),
                    None,
                    None,
                )),
            ),
            (
                "no-certificate".into(),
                with(stranger_args(&tls_at, Some(&certs[0]), None)),
            ),
            (
                "other-authority".into(),
                with(stranger_args(&tls_at, Some(&certs[0]), Some(&other[0]))),
            ),
            (
                "not-pinned".into(),
                with(stranger_args(&tls_at, Some(&certs[2]), Some(&certs[2]))),
            ),
        ]
    };
    let pid = std::process::id();

    // 1. The robot alone with the strangers.
    let rp = format!("vs_3a_r{pid}_");
    let mut running: Vec<(String, Child)> = strangers(12.0)
        .into_iter()
        .map(|(name, args)| {
            let name = format!("alone-{name}");
            (name.clone(), stranger(&hosts, 2, &args, d, &name))
        })
        .collect();
    let mut robot = supervisor(&hosts.wrapper(0), &alone_cfg, &rp, d, "robot-alone");
    // --until-converged, ended by its time limit: exit code 1.
    assert_eq!(
        wait(&mut robot, "the robot alone", Duration::from_secs(60)),
        1
    );
    let alone = summary(d, "robot-alone");
    eprintln!(
        "robot alone: {} final pose {} link {}",
        alone["outcome"], alone["final_pose"], alone["link"]
    );
    assert_eq!(alone["outcome"], "time-limit");
    assert_eq!(alone["valid_measurements"], 0, "no measurement was taken");
    assert_eq!(alone["link"]["received"], 0);
    assert_eq!(alone["link"]["peer_returns"], 0);
    assert!(
        alone["link"]["clock_offset_ns"].is_null(),
        "no clock was estimated"
    );
    let start = [2.0, 1.0, 0.3 * std::f64::consts::PI];
    let end: Vec<f64> = alone["final_pose"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (a, b) in end.iter().zip(start) {
        assert!((a - b).abs() < 1e-9, "the robot moved: {end:?}");
    }
    for (name, mut child) in running.drain(..) {
        let r = stranger_report(&mut child, d, &name);
        eprintln!("{name}: {r}");
        assert!(
            r["measurements_put"].as_u64().unwrap() > 0,
            "{name} put nothing"
        );
        assert_eq!(r["messages_heard"], 0, "{name} heard the robot");
        assert_eq!(r["clock_probes_answered"], 0, "{name} was asked the time");
    }

    // 2. With the real PC; the strangers at it throughout, and a listener with the
    //    PC's certificate.
    let (rp, vp) = (format!("vs_3b_r{pid}_"), format!("vs_3b_v{pid}_"));
    let mut running: Vec<(String, Child)> = strangers(45.0)
        .into_iter()
        .map(|(name, args)| {
            let name = format!("with-pc-{name}");
            (name.clone(), stranger(&hosts, 2, &args, d, &name))
        })
        .collect();
    let mut listener_args = stranger_args(&tls_at, Some(&certs[1]), Some(&certs[1]));
    listener_args.extend(["--listen-only", "--duration-s", "20"].map(String::from));
    let mut listener = stranger(&hosts, 2, &listener_args, d, "listener");
    let mut robot = supervisor(&hosts.wrapper(0), &robot_cfg, &rp, d, "robot");
    let mut vision = supervisor(&hosts.wrapper(1), &vision_cfg, &vp, d, "vision");
    let robot_code = wait(
        &mut robot,
        "the robot's supervisor",
        Duration::from_secs(120),
    );
    let vision_code = wait(&mut vision, "the PC's supervisor", PC_WATCHDOG);
    let (r, v) = (summary(d, "robot"), summary(d, "vision"));
    assert_eq!((robot_code, vision_code), (0, 0));
    assert_converged(&r, &v);
    let (lo, hi) = (
        r["link"]["clock_offset_range_ns"][0].as_i64().unwrap(),
        r["link"]["clock_offset_range_ns"][1].as_i64().unwrap(),
    );
    eprintln!(
        "robot's clock offset over the run: [{lo}, {hi}] ns, error bound {} ns, probes discarded {}",
        r["link"]["clock_error_ns"], r["link"]["clock_probes_discarded"]
    );
    // The namespaces share one CLOCK_MONOTONIC: the true offset is 0. A probe's
    // round trip is at most clock_max_rtt_ms (40 ms), so the estimate is within
    // 20 ms of it; the strangers' clock is 5 s off.
    assert!(lo >= -20_000_000 && hi <= 20_000_000, "[{lo}, {hi}]");
    let l = stranger_report(&mut listener, d, "listener");
    eprintln!("listener with the PC's certificate: {l}");
    assert!(
        l["messages_heard"].as_u64().unwrap() > 100,
        "the PC's certificate hears the robot"
    );
    assert_eq!(l["session_tokens_heard"], 0, "no session token crosses");
    for (name, mut child) in running.drain(..) {
        let s = stranger_report(&mut child, d, &name);
        eprintln!("{name}: {s}");
        assert_eq!(s["messages_heard"], 0, "{name} heard the robot");
        assert_eq!(s["clock_probes_answered"], 0, "{name} was asked the time");
    }
}

/// A process's resident memory now, KiB (`VmRSS`), if it is there.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Issue 29, defect 7: a host certified by the robot's own authority, but not the
/// pinned peer, floods the robot's link with 10,000 measurements a second for 10 s
/// while the real PC servoes; a second floods handshakes without a certificate. The
/// robot's link stays within a few MiB of its resident memory before the flood
/// (sampled every 100 ms), control keeps one command per tick, and the run converges.
#[test]
fn two_hosts_a_flood_from_a_third_host_leaves_the_links_memory_bounded_and_the_run_converges() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let test =
        "two_hosts_a_flood_from_a_third_host_leaves_the_links_memory_bounded_and_the_run_converges";
    let hosts = match VethHosts::create("fl", 3) {
        Ok(h) => h,
        Err(why) => {
            eprintln!("SKIPPED {test}: network namespaces cannot be made here: {why}");
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (for_pc, for_stranger) = (VethHosts::hub_address(1), VethHosts::hub_address(2));
    let certs = link_certs(
        &d.join("pki"),
        &[
            &format!("robot=IP:{for_pc},IP:{for_stranger}"),
            "vision",
            "mallory",
        ],
    );
    let (robot_cfg, vision_cfg) = two_host_configs(
        d,
        &format!("tls/0.0.0.0:{PORT}"),
        &format!("tls/{for_pc}:{PORT}"),
    );
    append(&robot_cfg, &tls_section(&certs[0], "vision"));
    append(&vision_cfg, &tls_section(&certs[1], "robot"));
    let pid = std::process::id();
    let (rp, vp) = (format!("vs_fl_r{pid}_"), format!("vs_fl_v{pid}_"));
    let mut robot = supervisor(&hosts.wrapper(0), &robot_cfg, &rp, d, "robot");
    // The link's memory before the flood: once it has run a second.
    let until = Instant::now() + Duration::from_secs(30);
    let link = loop {
        assert!(Instant::now() < until, "watchdog: the robot's link");
        if let Some(&p) = pids_of("vs-link", &rp).first() {
            break p;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    std::thread::sleep(Duration::from_secs(1));
    let before_kib = rss_kib(link).expect("the link's memory");
    let mut vision = supervisor(&hosts.wrapper(1), &vision_cfg, &vp, d, "vision");
    let tls_at = format!("tls/{for_stranger}:{PORT}");
    let mut flood = stranger_args(&tls_at, Some(&certs[2]), Some(&certs[2]));
    flood.extend(["--rate-hz", "10000", "--duration-s", "10"].map(String::from));
    let mut handshakes = stranger_args(&tls_at, None, None);
    handshakes.extend(["--rate-hz", "10000", "--duration-s", "10"].map(String::from));
    let mut flooder = stranger(&hosts, 2, &flood, d, "flood");
    let mut knocker = stranger(&hosts, 2, &handshakes, d, "handshakes");
    let mut peak_kib = before_kib;
    let mut samples = 0u32;
    while flooder.try_wait().unwrap().is_none() {
        if let Some(k) = rss_kib(link) {
            peak_kib = peak_kib.max(k);
            samples += 1;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let f = stranger_report(&mut flooder, d, "flood");
    let k = stranger_report(&mut knocker, d, "handshakes");
    let after_kib = rss_kib(link).unwrap_or(0);
    let robot_code = wait(
        &mut robot,
        "the robot's supervisor",
        Duration::from_secs(120),
    );
    let vision_code = wait(&mut vision, "the PC's supervisor", PC_WATCHDOG);
    let (r, v) = (summary(d, "robot"), summary(d, "vision"));
    let (ticks, missed) = (
        r["control_ticks"].as_u64().unwrap(),
        r["control_missed_ticks"].as_u64().unwrap(),
    );
    eprintln!(
        "flood: {} measurements put in 10 s; handshakes: {}; robot's link RSS {before_kib} KiB before, peak {peak_kib} KiB over {samples} samples, {after_kib} KiB after; control ticks {ticks}, missed {missed}",
        f["measurements_put"], k
    );
    assert_eq!((robot_code, vision_code), (0, 0));
    assert_converged(&r, &v);
    assert!(
        f["measurements_put"].as_u64().unwrap() >= 50_000,
        "the flood reached 5,000 a second"
    );
    assert_eq!(f["messages_heard"], 0);
    assert!(samples >= 50, "the link was sampled through the flood");
    assert!(
        peak_kib <= before_kib + 16 * 1024,
        "the link grew from {before_kib} KiB to {peak_kib} KiB"
    );
    assert!(
        missed * 100 <= ticks,
        "control missed {missed} of {ticks} ticks"
    );
}
