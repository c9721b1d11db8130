//! `vservo sweep`.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;
use vs_control::Strategy;
use vs_sim::{sweep, Scenario, SweepConfig};

/// Runs both strategies from the same random starts and writes the report.
pub fn run(runs: usize, seed: u64, noise_px: f64, json: &Path) -> Result<()> {
    let scenarios = [Strategy::ThreeStep, Strategy::Baseline]
        .into_iter()
        .map(|s| {
            let mut sc = Scenario::paper(s)?;
            sc.sim.feature_noise_px = noise_px;
            sc.sim.epipole_noise_px = noise_px;
            Ok(sc)
        })
        .collect::<Result<Vec<_>, vs_geometry::SceneError>>()
        .context("build the default scene")?;
    let cfg = SweepConfig {
        runs,
        seed,
        ..SweepConfig::default()
    };
    let started = std::time::Instant::now();
    let step = (runs * scenarios.len() / 20).max(1);
    let progress = |done: usize, total: usize| {
        if done.is_multiple_of(step) || done == total {
            eprint!("\rsweep: {done}/{total} runs");
            let _ = std::io::stderr().flush();
        }
    };
    let report = sweep(&cfg, &scenarios, &progress).context("sweep")?;
    eprintln!();
    println!("| strategy | runs | successes | success rate | median time (s) |");
    println!("|---|---|---|---|---|");
    for s in &report.strategies {
        println!(
            "| {} | {} | {} | {:.1}% | {} |",
            s.strategy,
            s.runs,
            s.successes,
            100.0 * s.success_rate,
            s.median_time_s.map_or("-".into(), |t| format!("{t:.1}"))
        );
    }
    println!(
        "({} starts drawn, {} accepted; {:.1} s wall)",
        report.starts_drawn,
        report.starts.len(),
        started.elapsed().as_secs_f64()
    );
    std::fs::write(json, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("write {}", json.display()))?;
    Ok(())
}
