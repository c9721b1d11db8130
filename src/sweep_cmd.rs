//! `vservo sweep`.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;
use vs_laws::Strategy;
use vs_sim::{sweep, Scenario, SweepConfig};

/// Runs every strategy from the same random starts, prints the table and every failure
/// with its cause, and writes the report.
pub fn run(runs: usize, seed: u64, noise_px: f64, json: &Path) -> Result<()> {
    let scenarios = [
        Strategy::ThreeStep,
        Strategy::ThreeStepReverse,
        Strategy::ThreeStepPaperGains,
        Strategy::Baseline,
    ]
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
    for s in report
        .strategies
        .iter()
        .filter(|s| s.strategy != Strategy::Baseline && !s.failures.is_empty())
    {
        println!("\n{} failures:\n", s.strategy);
        println!("| start (x m, y m, theta deg) | cause | final error |");
        println!("|---|---|---|");
        for f in &s.failures {
            println!(
                "| ({:.3}, {:.3}, {:.1}) | {} | {:.1} cm, {:.2} deg |",
                f.initial[0],
                f.initial[1],
                f.initial[2].to_degrees(),
                failure_cause(f, &cfg),
                100.0 * f.position_error_m,
                f.heading_error_rad.to_degrees()
            );
        }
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

/// Why a run failed, in words: how it ended, and in which step.
fn failure_cause(r: &vs_sim::RunSummary, cfg: &SweepConfig) -> String {
    let step = r
        .step_durations_s
        .iter()
        .rposition(|d| *d > 0.0)
        .map_or(1, |i| i + 1);
    match r.outcome {
        vs_sim::Outcome::Converged => {
            if r.position_error_m > cfg.max_position_error_m {
                format!(
                    "converged beyond {:.0} cm (x {:+.1} cm, y {:+.1} cm)",
                    100.0 * cfg.max_position_error_m,
                    100.0 * r.r#final[0],
                    100.0 * r.r#final[1]
                )
            } else {
                format!(
                    "converged beyond {:.1} deg of heading",
                    cfg.max_heading_error_rad.to_degrees()
                )
            }
        }
        vs_sim::Outcome::FeaturesLost => format!("a feature left the view in step {step}"),
        vs_sim::Outcome::TimedOut => format!("timed out in step {step}"),
        vs_sim::Outcome::Held => format!("held in step {step}"),
    }
}
