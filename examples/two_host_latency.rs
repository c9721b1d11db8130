//! Vision-to-control latency across the Zenoh link beside the same stage on one host
//! (issue 13), in one session: alternately a one-host `vservo run --until-converged`
//! (`configs/sim.toml`) and the two-host split (`configs/two-host-robot.toml` and
//! `configs/two-host-vision.toml`, two supervisors with their own iceoryx2 prefixes,
//! joined by their `vs-link`s on loopback). Each row is one run's summary; for the
//! split, the robot's summary, where control receives the measurements and the stamps
//! have been moved to its clock.
//!
//! ```text
//! cargo build --release --workspace --bins
//! cargo run --release --example two_host_latency -- --pairs 3
//! ```
//!
//! Options: `--pairs N` (3), `--initial X,Y,THETA` (`2,1,0.3pi`), `--out DIR`
//! (`out/two-host-latency`).

mod support;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use support::{arg, median};
use vs_test_support::{bin, free_port};

/// The split's two deployment files in `dir`, beside the `sim.toml` they extend, on
/// loopback port `port`.
fn two_host_configs(dir: &Path, port: u16) -> (PathBuf, PathBuf) {
    std::fs::copy("configs/sim.toml", dir.join("sim.toml")).expect("copy configs/sim.toml");
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let write = |name: &str| {
        let text = std::fs::read_to_string(Path::new("configs").join(name))
            .unwrap_or_else(|e| panic!("read configs/{name}: {e}"));
        let path = dir.join(name);
        std::fs::write(&path, text.replace("tcp/127.0.0.1:7447", &endpoint))
            .expect("write a deployment file");
        path
    };
    (write("two-host-robot.toml"), write("two-host-vision.toml"))
}

fn start(config: &Path, initial: &str, dir: &Path, name: &str) -> Child {
    Command::new(bin("vservo"))
        .args(["run", "--until-converged", "--initial", initial, "--config"])
        .arg(config)
        .arg("--json")
        .arg(dir.join(format!("{name}.json")))
        .arg("--out")
        .arg(dir.join(name))
        .args([
            "--prefix",
            &format!("vs_2hl_{}_{name}_", std::process::id()),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start vservo (build it first: cargo build --release --workspace --bins)")
}

/// Waits up to 300 s for every child; kills those still running then.
fn wait_all(children: &mut [Child]) {
    let until = Instant::now() + Duration::from_secs(300);
    for c in children.iter_mut() {
        loop {
            if c.try_wait().expect("wait for vservo").is_some() {
                break;
            }
            if Instant::now() > until {
                eprintln!("a run did not end within 300 s: killed");
                let _ = c.kill();
                let _ = c.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

fn row(k: usize, layout: &str, json: &Path) -> Option<(f64, f64)> {
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).ok()?).ok()?;
    let stage = |name: &str, q: &str| {
        s["latency"]
            .as_array()
            .and_then(|a| a.iter().find(|l| l["stage"] == name))
            .and_then(|l| l[q].as_f64())
            .unwrap_or(f64::NAN)
    };
    println!(
        "| {k} | {layout} | {} | {:.2} / {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} |",
        s["outcome"].as_str().unwrap_or("?"),
        s["position_error_m"].as_f64().unwrap_or(f64::NAN) * 100.0,
        s["heading_error_deg"].as_f64().unwrap_or(f64::NAN),
        stage("vision_to_control", "count"),
        stage("vision_to_control", "p50_ms"),
        stage("vision_to_control", "p99_ms"),
        stage("end_to_end", "p50_ms"),
        stage("end_to_end", "p99_ms"),
    );
    (s["outcome"] == "converged").then(|| {
        (
            stage("vision_to_control", "p50_ms"),
            stage("vision_to_control", "p99_ms"),
        )
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let pairs: usize = arg(&args, "--pairs", 3);
    let initial: String = arg(&args, "--initial", "2,1,0.3pi".to_string());
    let out: PathBuf = arg(&args, "--out", PathBuf::from("out/two-host-latency"));
    std::fs::create_dir_all(&out).expect("create the output folder");
    println!("start {initial} | {pairs} pairs\n");
    println!("| run | layout | outcome | error (cm / deg) | vision_to_control count | vision_to_control p50 (ms) | p99 (ms) | end_to_end p50 (ms) | p99 (ms) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let (mut one, mut two) = (Vec::new(), Vec::new());
    for k in 0..pairs {
        let dir = out.join(format!("pair-{k}"));
        std::fs::create_dir_all(&dir).expect("create a run folder");
        let mut single = [start(
            Path::new("configs/sim.toml"),
            &initial,
            &dir,
            "one-host",
        )];
        wait_all(&mut single);
        one.extend(row(k, "one host", &dir.join("one-host.json")));
        let (robot, vision) = two_host_configs(&dir, free_port());
        let mut split = [
            start(&robot, &initial, &dir, "robot"),
            start(&vision, &initial, &dir, "vision"),
        ];
        wait_all(&mut split);
        two.extend(row(k, "two hosts (robot)", &dir.join("robot.json")));
    }
    let m = |v: &[(f64, f64)], i: usize| {
        median(v.iter().map(|p| if i == 0 { p.0 } else { p.1 }).collect())
    };
    println!(
        "\nvision_to_control, median over converged runs: one host p50 {:.3} / p99 {:.3} ms; two hosts p50 {:.3} / p99 {:.3} ms",
        m(&one, 0),
        m(&one, 1),
        m(&two, 0),
        m(&two, 1)
    );
}
