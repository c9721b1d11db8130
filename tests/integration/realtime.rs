//! Real time under load and under faults (issue 14), end to end through `vservo run`
//! and the real binaries: processes that hang (SIGSTOP) are caught by their
//! heartbeat and replaced, a crash loop stops the robot and the run, and the
//! real-time settings are applied where permitted and fall back where not.
//!
//! Every wait is bounded by a watchdog. The time figures asserted are the limits the
//! code enforces, each with its margin stated: the heartbeat deadline (500 ms), the
//! drive's command deadline (100 ms), control's staleness limit (200 ms from the
//! frame's capture), the restart backoff (100 ms).

use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use vs_ipc_types::monotonic_ns;
use vs_test_support::*;

/// Waits until control commands step 2 and the robot moves.
fn until_step2_moving(probe: &Probe, timeout: Duration) {
    let until = Instant::now() + timeout;
    let mut step2 = false;
    loop {
        while let Some(c) = probe.commands.receive().unwrap() {
            step2 = c.step == 2 && !c.holding.is_true();
        }
        let mut moving_now = false;
        while let Some(s) = probe.states.receive().unwrap() {
            moving_now = moving(&s);
        }
        if step2 && moving_now {
            return;
        }
        assert!(Instant::now() < until, "watchdog: step 2 under way");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The first drive state published after `since_ns` that shows the robot stopped:
/// how long after `since_ns`, ns.
fn stopped_after(probe: &Probe, since_ns: u64, timeout: Duration) -> u64 {
    let until = Instant::now() + timeout;
    loop {
        while let Some(s) = probe.states.receive().unwrap() {
            if s.published_ns >= since_ns && stopped(&s) {
                return s.published_ns - since_ns;
            }
        }
        assert!(Instant::now() < until, "watchdog: the robot stops");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Polls until a process of `program` other than `old` runs: when, ns.
fn replaced_at(program: &str, prefix: &str, old: u32, timeout: Duration) -> (u32, u64) {
    let until = Instant::now() + timeout;
    loop {
        if let Some(&pid) = pids_of(program, prefix).iter().find(|&&p| p != old) {
            return (pid, monotonic_ns());
        }
        assert!(Instant::now() < until, "watchdog: {program} replaced");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// SIGSTOP of vision, then control, then the camera, each in step 2 and left
/// stopped: the robot stops within 250 ms (control holds on a measurement 200 ms
/// old; with control stopped, the drive's 100 ms deadline), the supervisor takes the
/// silent process for hung at its 500 ms heartbeat deadline, kills it and starts a
/// new one within 1 s of that deadline (a 100 ms backoff), and the run converges
/// with nothing of the killed processes left in shared memory.
#[test]
fn a_stopped_vision_control_or_camera_is_replaced_and_the_run_converges() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start("hang", true, |t| t);
    let probe = Probe::new(&run.prefix);
    for name in ["vs-vision", "vs-control", "vs-camera"] {
        until_step2_moving(&probe, Duration::from_secs(90));
        let pids = pids_of(name, &run.prefix);
        assert_eq!(pids.len(), 1, "{name}: {pids:?}");
        let t0 = monotonic_ns();
        kill(pids[0], "-STOP");
        let stop_ns = stopped_after(&probe, t0, Duration::from_secs(5));
        let (_, new_ns) = replaced_at(name, &run.prefix, pids[0], Duration::from_secs(10));
        let after_deadline_ms = (new_ns as f64 - t0 as f64) * 1e-6 - 500.0;
        eprintln!(
            "{name} stopped: robot stopped after {:.1} ms; replaced {after_deadline_ms:.1} ms after the heartbeat deadline",
            stop_ns as f64 * 1e-6
        );
        assert!(stop_ns <= 250_000_000, "{name}: stopped after {stop_ns} ns");
        assert!(
            after_deadline_ms <= 1000.0,
            "{name}: replaced {after_deadline_ms} ms after the deadline"
        );
    }
    let code = run.wait(Duration::from_secs(240));
    let s = run.summary();
    eprintln!("summary: {s:#}");
    assert_eq!(code, 0, "{s}");
    assert_eq!(s["outcome"], "converged");
    for name in ["vision", "control", "camera"] {
        assert_eq!(s["hangs"][name], 1, "{s}");
        assert_eq!(s["restarts"][name], 1, "{s}");
    }
    assert_eq!(s["hangs"]["drive"], 0, "{s}");
    assert!(s["position_error_m"].as_f64().unwrap() <= 0.03, "{s}");
    assert!(s["heading_error_deg"].as_f64().unwrap() <= 1.0, "{s}");
    assert!(s["control_ticks"].as_u64().unwrap() > 1000, "{s}");
    assert!(s["drive_ticks"].as_u64().unwrap() > 5000, "{s}");
    probe.finish(&run.prefix);
}

/// Vision killed (SIGKILL) each time it is back, five times: the fifth crash within
/// 10 s is a crash loop. The supervisor stops the robot and everything, exits 1, and
/// its error and the summary name vision and the last line of vision's log.
#[test]
fn a_crash_loop_stops_the_robot_and_the_run_naming_the_process_and_its_last_words() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let prefix = format!("vs_pipe_crashloop_{}_", std::process::id());
    let cfg = config(dir.path(), |t| t);
    let json = dir.path().join("summary.json");
    let out = dir.path().join("out");
    let child = Command::new(bin("vservo"))
        .args(["run", "--config"])
        .arg(&cfg)
        .args(["--prefix", &prefix, "--json"])
        .arg(&json)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let probe = Probe::new(&prefix);
    probe.until_state("the robot moves", Duration::from_secs(60), moving);
    let mut pid = pids_of("vs-vision", &prefix)[0];
    let started = Instant::now();
    for k in 0..5 {
        kill(pid, "-KILL");
        if k < 4 {
            pid = replaced_at("vs-vision", &prefix, pid, Duration::from_secs(10)).0;
        }
    }
    eprintln!("five kills in {:?}", started.elapsed());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    eprintln!("summary: {s:#}");
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert_eq!(s["outcome"], "crash-loop");
    let error = s["error"].as_str().unwrap();
    assert!(
        error.starts_with("vision crashed 5 times within 10 s"),
        "{error}"
    );
    let log = std::fs::read_to_string(out.join("logs/vision.log")).unwrap();
    let last = log
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap()
        .trim();
    assert!(error.ends_with(last), "{error} vs {last}");
    assert!(stderr.contains("Error: vision crashed 5 times"), "{stderr}");
    // The robot was stopped first: the drive's last state shows it at rest.
    let mut last_state = None;
    while let Some(st) = probe.states.receive().unwrap() {
        last_state = Some(*st);
    }
    let last_state = last_state.expect("drive states");
    assert!(stopped(&last_state), "{last_state:?}");
    for name in ["vs-camera", "vs-vision", "vs-control", "vs-drive"] {
        assert!(pids_of(name, &prefix).is_empty(), "{name} still runs");
    }
    probe.finish(&prefix);
}

/// Scheduling policy and real-time priority of every thread of `pid` (fields 41 and
/// 40 of `/proc/PID/task/TID/stat`), and its allowed CPUs.
fn scheduling(pid: u32) -> (Vec<(u32, i64)>, String) {
    let mut threads = vec![];
    for e in std::fs::read_dir(format!("/proc/{pid}/task"))
        .unwrap()
        .flatten()
    {
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap();
        // After the command name in parentheses, field 3 onwards.
        let rest: Vec<&str> = stat.rsplit_once(") ").unwrap().1.split(' ').collect();
        let rt_priority: i64 = rest[40 - 3].parse().unwrap();
        let policy: u32 = rest[41 - 3].parse().unwrap();
        threads.push((policy, rt_priority));
    }
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let cpus = status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .unwrap()
        .trim()
        .to_string();
    (threads, cpus)
}

/// Whether this test process may use SCHED_FIFO (tried on a throw-away thread).
fn fifo_permitted() -> bool {
    std::thread::spawn(|| {
        let param = libc::sched_param { sched_priority: 1 };
        // SAFETY: this thread's own scheduling.
        unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) == 0 }
    })
    .join()
    .unwrap()
}

const SCHED_FIFO: u32 = 1;

/// `[supervisor] realtime = true`: control and the drive run SCHED_FIFO at their
/// priorities (80, 85), every thread, pinned to the
/// last CPU; camera and vision keep the normal policy. And without CAP_SYS_NICE and
/// with an RLIMIT_RTPRIO of 0 (dropped for the supervisor, so for everything it
/// starts), the run goes on without them and says why.
#[test]
fn realtime_settings_are_applied_where_permitted_and_fall_back_where_not() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let edit = |t: String| t.replace("max_run_s = 120.0", "max_run_s = 120.0\nrealtime = true");
    let last_cpu = std::thread::available_parallelism().map_or(1, |n| n.get()) - 1;
    if fifo_permitted() {
        let mut run = Run::start("rt_on", false, edit);
        let probe = Probe::new(&run.prefix);
        probe.until_state("the robot moves", Duration::from_secs(60), moving);
        for (name, priority) in [("vs-control", 80), ("vs-drive", 85)] {
            let pid = pids_of(name, &run.prefix)[0];
            let (threads, cpus) = scheduling(pid);
            eprintln!("{name}: threads (policy, prio) {threads:?}, CPUs {cpus}");
            assert!(!threads.is_empty());
            assert!(
                threads.iter().all(|&t| t == (SCHED_FIFO, priority)),
                "{name}: {threads:?}"
            );
            assert_eq!(cpus, last_cpu.to_string(), "{name}");
        }
        for name in ["vs-camera", "vs-vision"] {
            let (threads, _) = scheduling(pids_of(name, &run.prefix)[0]);
            assert!(threads.iter().all(|&(p, _)| p == 0), "{name}: {threads:?}");
        }
        assert_eq!(run.terminate(), 0);
        let s = run.summary();
        assert_eq!(s["realtime"], "on", "{s}");
        assert!(s["control_ticks"].as_u64().unwrap() > 100, "{s}");
        probe.finish(&run.prefix);
    } else {
        eprintln!("SCHED_FIFO is not permitted to this test: only the fallback is checked");
    }

    // The fallback.
    let dir = tempfile::tempdir().unwrap();
    let prefix = format!("vs_pipe_rt_off_{}_", std::process::id());
    let cfg = config(dir.path(), edit);
    let json = dir.path().join("summary.json");
    let mut cmd = Command::new(bin("vservo"));
    cmd.args(["run", "--config"])
        .arg(&cfg)
        .args(["--prefix", &prefix, "--json"])
        .arg(&json)
        .arg("--out")
        .arg(dir.path().join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: between fork and exec, only async-signal-safe system calls.
    unsafe {
        cmd.pre_exec(|| {
            let none = libc::rlimit {
                rlim_cur: 0,
                rlim_max: 0,
            };
            libc::setrlimit(libc::RLIMIT_RTPRIO, &none);
            // CAP_SYS_NICE (23) out of the bounding set: after exec, not even root
            // has it.
            libc::prctl(libc::PR_CAPBSET_DROP, 23, 0, 0, 0);
            Ok(())
        });
    }
    let child = cmd.spawn().unwrap();
    let probe = Probe::new(&prefix);
    probe.until_state("the robot moves", Duration::from_secs(60), moving);
    for name in ["vs-control", "vs-drive"] {
        let (threads, _) = scheduling(pids_of(name, &prefix)[0]);
        assert!(threads.iter().all(|&(p, _)| p == 0), "{name}: {threads:?}");
    }
    kill(child.id(), "-TERM");
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("real-time settings not permitted"),
        "{stderr}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let realtime = s["realtime"].as_str().unwrap();
    assert!(realtime.starts_with("not permitted: "), "{realtime}");
    assert!(s["control_ticks"].as_u64().unwrap() > 100, "{s}");
    probe.finish(&prefix);
}
