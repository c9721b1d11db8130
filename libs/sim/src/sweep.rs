//! Monte-Carlo sweep over random initial poses: success rate per strategy.

use crate::record::RunSummary;
use crate::run::{simulate, SimError};
use crate::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use vs_geometry::Pose2;

/// Where starts are drawn from and what counts as success.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// Number of runs (accepted starts) per strategy.
    pub runs: usize,
    /// Seed of the start generator; run `i` uses noise seed `seed + i`.
    pub seed: u64,
    /// `|x| <= x_max_m`. Default 2.5 m.
    pub x_max_m: f64,
    /// `y` range, metres. Default `[0.5, 5]`.
    pub y_range_m: [f64; 2],
    /// `theta` range, radians. Default `[0.25 pi, 0.75 pi]`.
    pub theta_range_rad: [f64; 2],
    /// Success: final position error at most this, metres. Default 0.02.
    pub max_position_error_m: f64,
    /// Success: final heading error at most this, radians. Default 0.5 degrees.
    pub max_heading_error_rad: f64,
    /// Worker threads. Default 2 (this machine's cores).
    pub threads: usize,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            runs: 1000,
            seed: 1,
            x_max_m: 2.5,
            y_range_m: [0.5, 5.0],
            theta_range_rad: [0.25 * PI, 0.75 * PI],
            max_position_error_m: 0.02,
            max_heading_error_rad: 0.5f64.to_radians(),
            threads: 2,
        }
    }
}

/// One strategy's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrategyReport {
    /// The strategy, as in `table1`.
    pub strategy: vs_laws::Strategy,
    /// Runs made.
    pub runs: usize,
    /// Runs that met the success criterion.
    pub successes: usize,
    /// `successes / runs`.
    pub success_rate: f64,
    /// Median servoing time of the successful runs, seconds.
    pub median_time_s: Option<f64>,
    /// Every failed run.
    pub failures: Vec<RunSummary>,
}

/// The sweep's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// The configuration used.
    pub config: SweepConfig,
    /// Starts drawn in total, including those rejected because part of the target
    /// was out of view.
    pub starts_drawn: usize,
    /// The accepted starts, in run order.
    pub starts: Vec<[f64; 3]>,
    /// One report per strategy.
    pub strategies: Vec<StrategyReport>,
}

/// Draws `cfg.runs` starts from which every scene point is inside the image, seeded.
/// Returns the starts and the number of draws.
pub fn draw_starts(cfg: &SweepConfig, scenario: &Scenario) -> (Vec<Pose2>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut starts = Vec::with_capacity(cfg.runs);
    let mut drawn = 0;
    while starts.len() < cfg.runs && drawn < 1000 * cfg.runs.max(1) {
        drawn += 1;
        let pose = Pose2::new(
            rng.random_range(-cfg.x_max_m..=cfg.x_max_m),
            rng.random_range(cfg.y_range_m[0]..=cfg.y_range_m[1]),
            rng.random_range(cfg.theta_range_rad[0]..=cfg.theta_range_rad[1]),
        );
        if scenario.scene.min_fov_margin_deg(&scenario.camera, &pose) >= 0.0 {
            starts.push(pose);
        }
    }
    (starts, drawn)
}

/// Runs every scenario (one per strategy) from the same starts. `progress` is called
/// with (runs done, runs total) as runs finish.
pub fn sweep(
    cfg: &SweepConfig,
    scenarios: &[Scenario],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepReport, SimError> {
    let Some(first) = scenarios.first() else {
        return Ok(SweepReport {
            config: *cfg,
            starts_drawn: 0,
            starts: vec![],
            strategies: vec![],
        });
    };
    let (starts, drawn) = draw_starts(cfg, first);
    let total = starts.len() * scenarios.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut strategies = Vec::new();
    for scenario in scenarios {
        let threads = cfg.threads.max(1);
        let chunks: Vec<Vec<(usize, Pose2)>> = (0..threads)
            .map(|t| {
                starts
                    .iter()
                    .copied()
                    .enumerate()
                    .skip(t)
                    .step_by(threads)
                    .collect()
            })
            .collect();
        let results: Result<Vec<Vec<(usize, RunSummary)>>, SimError> = std::thread::scope(|s| {
            let handles: Vec<_> = chunks
                .iter()
                .map(|chunk| {
                    let done = &done;
                    s.spawn(move || {
                        chunk
                            .iter()
                            .map(|(i, start)| {
                                let mut sc = scenario.clone();
                                sc.sim.record = false;
                                sc.sim.seed = cfg.seed.wrapping_add(*i as u64);
                                let r = simulate(&sc, *start).map(|r| (*i, r.summary));
                                progress(
                                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                                    total,
                                );
                                r
                            })
                            .collect::<Result<Vec<_>, _>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err(SimError::Timing("a sweep worker panicked".into())))
                })
                .collect()
        });
        let mut runs: Vec<(usize, RunSummary)> = results?.into_iter().flatten().collect();
        runs.sort_by_key(|(i, _)| *i);
        let ok = |r: &RunSummary| r.succeeded(cfg.max_position_error_m, cfg.max_heading_error_rad);
        let mut times: Vec<f64> = runs
            .iter()
            .filter(|(_, r)| ok(r))
            .map(|(_, r)| r.time_s)
            .collect();
        times.sort_by(f64::total_cmp);
        let successes = times.len();
        strategies.push(StrategyReport {
            strategy: scenario.control.strategy,
            runs: runs.len(),
            successes,
            success_rate: if runs.is_empty() {
                0.0
            } else {
                successes as f64 / runs.len() as f64
            },
            median_time_s: times.get(times.len() / 2).copied(),
            failures: runs
                .into_iter()
                .filter(|(_, r)| !ok(r))
                .map(|(_, r)| r)
                .collect(),
        });
    }
    Ok(SweepReport {
        config: *cfg,
        starts_drawn: drawn,
        starts: starts.iter().map(|p| [p.x_m, p.y_m, p.theta_rad]).collect(),
        strategies,
    })
}
