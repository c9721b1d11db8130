//! The noisy sweep of the three-step scheme with the paper's gains under controller
//! variants, for comparing design choices on the same starts and seeds (the figures
//! quoted in `vs_laws::config` for the paper-gains preset). The tuned laws have
//! their own: `tune_laws`.
//!
//! `cargo run --release -p vs-sim --example sweep_variants -- [RUNS]`

use vs_geometry::FeatureNorm;
use vs_laws::Strategy;
use vs_sim::{sweep, Outcome, Scenario, SweepConfig};

type Variant = (&'static str, fn(&mut Scenario));

const VARIANTS: [Variant; 6] = [
    ("defaults", |_| {}),
    ("g_t = 3000", |s| s.control.step3.g_t = 3000.0),
    ("convergence filter 1 s, settle 0.5 s", |s| {
        s.control.step3.filter_time_constant_s = 1.0;
        s.control.step3.settle_time_s = 0.5;
    }),
    ("D as printed (raw norms)", |s| {
        s.control.step3.feature_norm = FeatureNorm::Raw
    }),
    ("measurement filter, gain 0.3", |s| {
        s.control.measurement_gain = 0.3
    }),
    ("step-3 steering and heading hold", |s| {
        s.control.step3.lateral_correction = true
    }),
];

fn main() {
    let runs = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    println!(
        "| variant | successes | median time (s) | failures without FOV loss |\n|---|---|---|---|"
    );
    for (name, tweak) in VARIANTS {
        let mut sc = Scenario::paper(Strategy::ThreeStepPaperGains).expect("default scene");
        sc.sim.feature_noise_px = 0.5;
        sc.sim.epipole_noise_px = 0.5;
        tweak(&mut sc);
        let report = sweep(
            &SweepConfig {
                runs,
                ..SweepConfig::default()
            },
            &[sc],
            &|_, _| {},
        )
        .expect("sweep");
        let s = &report.strategies[0];
        let other = s
            .failures
            .iter()
            .filter(|f| f.outcome != Outcome::FeaturesLost)
            .count();
        println!(
            "| {name} | {}/{} | {} | {other} |",
            s.successes,
            s.runs,
            s.median_time_s.map_or("-".into(), |t| format!("{t:.1}"))
        );
    }
}
