//! Table 1 (exact features) and the noisy sweep under variants of the tuned laws, each
//! given as a JSON patch of the controller configuration, for choosing the gains.
//!
//! `cargo run --release -p vs-sim --example tune_laws -- RUNS [NAME='{"step3":{"braking_gain_per_s":3}}' ...]`
//!
//! The first row is always the defaults (the tuned laws).

use serde_json::Value;
use vs_laws::{ControlConfig, Strategy};
use vs_sim::{simulate, sweep, Scenario, SweepConfig, TABLE1_STARTS};

fn merge(base: &mut Value, patch: &Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                merge(b.entry(k.clone()).or_insert(Value::Null), v);
            }
        }
        (b, p) => *b = p.clone(),
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(200);
    let mut variants = vec![("defaults".to_string(), Value::Object(Default::default()))];
    for a in args {
        let (name, json) = a.split_once('=').expect("NAME=JSON");
        variants.push((
            name.into(),
            serde_json::from_str(json).expect("a JSON patch"),
        ));
    }
    println!("| variant | Table 1 times (s) | Table 1 errors (mm, deg) | sweep successes | median (s) | failures |\n|---|---|---|---|---|---|");
    for (name, patch) in variants {
        let mut cfg = serde_json::to_value(ControlConfig::default()).expect("serialises");
        merge(&mut cfg, &patch);
        let control: ControlConfig = serde_json::from_value(cfg).expect("a valid patch");
        let mut sc = Scenario::paper(Strategy::ThreeStep).expect("default scene");
        sc.control = control;
        if let Ok(spec) = std::env::var("SCENE") {
            // SCENE="SEED HALF_WIDTH_M": the default region narrowed or widened.
            let v: Vec<f64> = spec
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            let mut region = vs_sim::PAPER_SCENE_REGION;
            region.min[0] = -v[1];
            region.max[0] = v[1];
            let mut views = vec![vs_geometry::DESIRED_POSE];
            views.extend_from_slice(&TABLE1_STARTS);
            sc.scene = vs_geometry::Scene::random_visible(
                v[0] as u64,
                10,
                &region,
                &sc.camera,
                &views,
                5.0,
            )
            .expect("scene");
        }
        let mut exact = sc.clone();
        exact.sim.enforce_fov = false;
        exact.sim.record = false;
        let t1: Vec<_> = TABLE1_STARTS
            .iter()
            .map(|s| simulate(&exact, *s).expect("run").summary)
            .collect();
        let times = t1
            .iter()
            .map(|r| {
                if r.converged {
                    format!("{:.2}", r.time_s)
                } else {
                    "-".into()
                }
            })
            .collect::<Vec<_>>()
            .join(", ");
        let errors = t1
            .iter()
            .map(|r| {
                format!(
                    "{:.1}/{:.3}",
                    1e3 * r.position_error_m,
                    r.heading_error_rad.to_degrees()
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        sc.sim.feature_noise_px = 0.5;
        sc.sim.epipole_noise_px = 0.5;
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
        let failures = s
            .failures
            .iter()
            .take(6)
            .map(|f| {
                let i = report
                    .starts
                    .iter()
                    .position(|s| *s == f.initial)
                    .unwrap_or(usize::MAX);
                format!(
                    "#{} ({:.4},{:.4},{:.4}) {:?} at ({:.3},{:.3}) {:.1}cm {:.2}deg",
                    report.config.seed.wrapping_add(i as u64),
                    f.initial[0],
                    f.initial[1],
                    f.initial[2].to_degrees(),
                    f.outcome,
                    f.r#final[0],
                    f.r#final[1],
                    100.0 * f.position_error_m,
                    f.heading_error_rad.to_degrees()
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        println!(
            "| {name} | {times} | {errors} | {}/{} | {} | {failures} |",
            s.successes,
            s.runs,
            s.median_time_s.map_or("-".into(), |t| format!("{t:.1}"))
        );
    }
}
