//! What a connected Foxglove viewer costs the pipeline (issue 13): `vservo run
//! --until-converged` from one start, alternately without the live view and with
//! `--live` and a viewer that subscribes to every channel and reads all it is sent.
//! Alternating (A B A B ...) spreads the machine's drift over both arms. Each run's
//! `end_to_end` p99 comes from its summary; the ratio is the median with the viewer
//! over the median without. The target is at most 1.1.
//!
//! ```text
//! cargo build --release --workspace --bins
//! cargo run --release --example live_view_overhead -- --pairs 3
//! ```
//!
//! Options: `--pairs N` (3), `--config FILE` (`configs/sim.toml`), `--initial X,Y,THETA`
//! (`2,1,0.3pi`), `--out DIR` (`out/live-view-overhead`).

mod support;

use vs_test_support::foxglove_client;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::{arg, median};
use vs_test_support::{bin, free_port};

/// One run's figures from its summary.
struct RunFigures {
    outcome: String,
    error_cm: f64,
    wall_s: f64,
    end_to_end_p50_ms: f64,
    end_to_end_p99_ms: f64,
    end_to_end_samples: u64,
    viewer_messages: u64,
}

fn figures(json: &Path, viewer_messages: u64) -> Option<RunFigures> {
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).ok()?).ok()?;
    let e2e = s["latency"]
        .as_array()?
        .iter()
        .find(|l| l["stage"] == "end_to_end")?
        .clone();
    Some(RunFigures {
        outcome: s["outcome"].as_str().unwrap_or("?").to_string(),
        error_cm: s["position_error_m"].as_f64()? * 100.0,
        wall_s: s["wall_time_s"].as_f64()?,
        end_to_end_p50_ms: e2e["p50_ms"].as_f64()?,
        end_to_end_p99_ms: e2e["p99_ms"].as_f64()?,
        end_to_end_samples: e2e["count"].as_u64().unwrap_or(0),
        viewer_messages,
    })
}

/// One run; with `live`, a viewer reads everything until the run ends (bounded: the
/// run itself is bounded by `--until-converged`, and the viewer stops when it does).
fn run(k: usize, live: bool, config: &Path, initial: &str, out: &Path) -> Option<RunFigures> {
    let name = format!("{}-{k}", if live { "viewer" } else { "none" });
    let json = out.join(format!("{name}.json"));
    let _ = std::fs::remove_file(&json);
    let mut cmd = Command::new(bin("vservo"));
    cmd.args(["run", "--until-converged", "--initial", initial, "--config"])
        .arg(config)
        .arg("--json")
        .arg(&json)
        .arg("--out")
        .arg(out.join(&name))
        .args([
            "--prefix",
            &format!("vs_lvo_{}_{name}_", std::process::id()),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    let addr = format!("127.0.0.1:{}", free_port());
    if live {
        cmd.args(["--live", &addr]);
    }
    let mut child = cmd
        .spawn()
        .expect("start vservo (build it first: cargo build --release --workspace --bins)");
    let done = Arc::new(AtomicBool::new(false));
    let reader = live.then(|| {
        let done = done.clone();
        std::thread::spawn(move || {
            let mut viewer =
                foxglove_client::Viewer::connect(&addr, Duration::from_secs(60), 5, None);
            viewer.subscribe_all();
            let mut n = 0u64;
            while !done.load(Ordering::Relaxed) && !viewer.closed {
                match viewer.read_one() {
                    Some(_) => n += 1,
                    None => std::thread::sleep(Duration::from_millis(1)),
                }
            }
            n
        })
    });
    let until = Instant::now() + Duration::from_secs(300);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for vservo") {
            break Some(s);
        }
        if Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    done.store(true, Ordering::Relaxed);
    let n = reader.map_or(0, |r| r.join().unwrap_or(0));
    if status.is_none() {
        eprintln!("run {name}: no end within 300 s, killed");
    }
    figures(&json, n)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let pairs: usize = arg(&args, "--pairs", 3);
    let config: PathBuf = arg(&args, "--config", PathBuf::from("configs/sim.toml"));
    let initial: String = arg(&args, "--initial", "2,1,0.3pi".to_string());
    let out: PathBuf = arg(&args, "--out", PathBuf::from("out/live-view-overhead"));
    std::fs::create_dir_all(&out).expect("create the output folder");
    println!(
        "config {} | start {initial} | {pairs} pairs\n",
        config.display()
    );
    println!("| run | viewer | outcome | error (cm) | wall (s) | end_to_end samples | end_to_end p50 (ms) | end_to_end p99 (ms) | messages read |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let (mut without, mut with) = (Vec::new(), Vec::new());
    for k in 0..pairs {
        for live in [false, true] {
            match run(k, live, &config, &initial, &out) {
                Some(f) => {
                    println!(
                        "| {k} | {} | {} | {:.2} | {:.1} | {} | {:.3} | {:.3} | {} |",
                        if live { "yes" } else { "no" },
                        f.outcome,
                        f.error_cm,
                        f.wall_s,
                        f.end_to_end_samples,
                        f.end_to_end_p50_ms,
                        f.end_to_end_p99_ms,
                        f.viewer_messages
                    );
                    if f.outcome == "converged" {
                        if live { &mut with } else { &mut without }.push(f.end_to_end_p99_ms);
                    }
                }
                None => println!("| {k} | {live} | no summary |"),
            }
        }
    }
    let (a, b) = (median(without), median(with));
    println!(
        "\nend_to_end p99, median over converged runs: without a viewer {a:.3} ms, with {b:.3} ms, ratio {:.3} (target <= 1.1)",
        b / a
    );
}
