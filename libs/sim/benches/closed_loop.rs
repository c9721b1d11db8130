//! Simulator speed: a 30 s closed-loop run at 1 kHz and the 1000-run sweep, each
//! beside a baseline measured in the same run (bare exact integration of the same
//! 30,000 unicycle steps), reported as ratios at the end.
//!
//! `cargo bench -p vs-sim --bench closed_loop`

use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::time::Duration;
use vs_geometry::unicycle;
use vs_geometry::Pose2;
use vs_laws::Strategy;
use vs_sim::{simulate, sweep, Scenario, SweepConfig, TABLE1_STARTS};

fn thirty_second_run() -> Scenario {
    let mut sc = Scenario::paper(Strategy::ThreeStep).expect("default scene");
    sc.sim.record = false;
    sc.sim.max_time_s = 30.0;
    sc
}

fn bench_run(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_loop");
    g.bench_function("bare_unicycle_30k_steps", |b| {
        b.iter(|| {
            let mut p = Pose2::new(2.0, 4.0, 2.2);
            for k in 0..30_000u32 {
                p = unicycle::step(&p, black_box(0.3), black_box(f64::from(k % 7) * 0.01), 1e-3);
            }
            black_box(p)
        })
    });
    let sc = thirty_second_run();
    g.bench_function("run_30s_at_1khz", |b| {
        b.iter(|| black_box(simulate(&sc, TABLE1_STARTS[0]).expect("run").summary))
    });
    g.finish();
}

fn bench_sweep(c: &mut Criterion) {
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    let mut sc = Scenario::paper(Strategy::ThreeStep).expect("default scene");
    sc.sim.feature_noise_px = 0.5;
    sc.sim.epipole_noise_px = 0.5;
    let cfg = SweepConfig {
        runs: 1000,
        ..SweepConfig::default()
    };
    g.bench_function("three_step_1000_runs_0.5px", |b| {
        b.iter(|| {
            black_box(
                sweep(&cfg, std::slice::from_ref(&sc), &|_, _| {})
                    .expect("sweep")
                    .strategies[0]
                    .successes,
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_run, bench_sweep);

/// Mean time of a finished benchmark, from criterion's own estimates, nanoseconds.
fn mean_ns(id: &str) -> Option<f64> {
    let dir = std::env::var("CARGO_TARGET_DIR")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../target").into());
    let text = std::fs::read_to_string(format!("{dir}/criterion/{id}/new/estimates.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["mean"]["point_estimate"].as_f64()
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let base = mean_ns("closed_loop/bare_unicycle_30k_steps");
    let run = mean_ns("closed_loop/run_30s_at_1khz");
    let sweep = mean_ns("sweep/three_step_1000_runs_0.5px");
    println!("\n| measurement | mean | ratio to bare integration |\n|---|---|---|");
    if let Some(b) = base {
        println!("| bare unicycle, 30,000 steps | {:.3} ms | 1 |", b / 1e6);
        if let Some(r) = run {
            println!(
                "| closed loop, 30 s at 1 kHz | {:.3} ms | {:.1} |",
                r / 1e6,
                r / b
            );
        }
        if let Some(s) = sweep {
            println!(
                "| sweep, 1000 three-step runs, 0.5 px | {:.2} s | {:.0} |",
                s / 1e9,
                s / b
            );
        }
    }
}
