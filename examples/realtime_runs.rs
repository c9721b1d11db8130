//! The real-time figures of `docs/REALTIME.md`: `vservo run --until-converged` a
//! number of times with a deployment file, optionally with busy-loop CPU hogs (one
//! thread per core, at the normal policy) running through every run, and optionally
//! with `[supervisor] realtime = true`; prints one table row per run: the outcome,
//! the errors, each latency stage's p99 and the tick counts.
//!
//! ```text
//! cargo build --release --workspace --bins
//! cargo run --release --example realtime_runs -- --runs 5
//! cargo run --release --example realtime_runs -- --runs 1 --hogs 2 --realtime
//! cargo run --release --example realtime_runs -- --runs 1 --hogs 2
//! ```
//!
//! Options: `--runs N` (5), `--config FILE` (`configs/sim.toml`), `--hogs K` (0),
//! `--realtime`, `--out DIR` (`out/realtime-runs`).

mod support;

use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use support::arg;
use vs_test_support::bin;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = arg(&args, "--runs", 5);
    let hogs: usize = arg(&args, "--hogs", 0);
    let realtime = args.iter().any(|a| a == "--realtime");
    let config: PathBuf = arg(&args, "--config", PathBuf::from("configs/sim.toml"));
    let out: PathBuf = arg(&args, "--out", PathBuf::from("out/realtime-runs"));
    std::fs::create_dir_all(&out).expect("create the output folder");
    let mut text = std::fs::read_to_string(&config).expect("read the deployment file");
    if realtime {
        if !text.contains("[supervisor]") {
            text.push_str("\n[supervisor]\n");
        }
        text = text.replace("[supervisor]", "[supervisor]\nrealtime = true");
    }
    let cfg = out.join("deployment.toml");
    std::fs::write(&cfg, text).expect("write the deployment file");
    let stop = Arc::new(AtomicBool::new(false));
    let hog_threads: Vec<_> = (0..hogs)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let vservo = bin("vservo");
    println!(
        "config {} | hogs {hogs} | realtime {realtime}\n",
        config.display()
    );
    println!("| run | outcome | error (cm / deg) | wall (s) | camera | camera_to_vision | vision | vision_to_control | control | control_to_drive | end_to_end | control ticks (missed) | drive ticks (missed) | realtime |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for k in 0..runs {
        let json = out.join(format!("run-{k}.json"));
        let status = Command::new(&vservo)
            .args(["run", "--until-converged", "--config"])
            .arg(&cfg)
            .arg("--json")
            .arg(&json)
            .arg("--out")
            .arg(out.join(format!("run-{k}")))
            .args([
                "--prefix",
                &format!("vs_rtruns_{}_{k}_", std::process::id()),
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .expect("start vservo (build it first: cargo build --release --workspace --bins)");
        let s: serde_json::Value = match std::fs::read_to_string(&json)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
        {
            Some(s) => s,
            None => {
                println!("| {k} | no summary ({status}) |");
                continue;
            }
        };
        let p99 = |stage: &str| {
            s["latency"]
                .as_array()
                .and_then(|a| a.iter().find(|f| f["stage"] == stage))
                .and_then(|f| f["p99_ms"].as_f64())
                .map_or("-".to_string(), |v| format!("{v:.3}"))
        };
        let ticks = |name: &str| {
            let (t, m) = (
                s[format!("{name}_ticks")].as_u64().unwrap_or(0),
                s[format!("{name}_missed_ticks")].as_u64().unwrap_or(0),
            );
            format!("{t} ({m}, {:.3}%)", 100.0 * m as f64 / t.max(1) as f64)
        };
        println!(
            "| {k} | {} | {:.2} / {:.3} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            s["outcome"].as_str().unwrap_or("?"),
            s["position_error_m"].as_f64().unwrap_or(f64::NAN) * 100.0,
            s["heading_error_deg"].as_f64().unwrap_or(f64::NAN),
            s["wall_time_s"].as_f64().unwrap_or(f64::NAN),
            p99("camera"),
            p99("camera_to_vision"),
            p99("vision"),
            p99("vision_to_control"),
            p99("control"),
            p99("control_to_drive"),
            p99("end_to_end"),
            ticks("control"),
            ticks("drive"),
            s["realtime"].as_str().unwrap_or("?"),
        );
    }
    println!("\n(latency columns: p99, ms)");
    stop.store(true, Ordering::Relaxed);
    for h in hog_threads {
        let _ = h.join();
    }
}
