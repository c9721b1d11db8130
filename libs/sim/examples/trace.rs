//! Prints a three-step run's trajectory, one line every N control ticks, for debugging.
//!
//! `cargo run --release -p vs-sim --example trace -- X Y THETA_OVER_PI [EVERY]`
//!
//! Environment: `NOISE_PX` (pixel noise), `SEED`, `THETA_DEG` (overrides the heading),
//! `CONTROL_PATCH` (a JSON patch of the controller configuration), `ENFORCE_FOV=0`,
//! `SCENE=board` (`configs/sim.toml`'s board, [`vs_sim::default_board_scene`], instead
//! of the paper scene).

use vs_geometry::Pose2;
use vs_laws::Strategy;
use vs_sim::{simulate, Scenario};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let [x, y, theta_over_pi, rest @ ..] = args.as_slice() else {
        eprintln!("usage: trace X Y THETA_OVER_PI [EVERY]");
        std::process::exit(2);
    };
    let every = rest.first().map_or(100, |e| e.max(1.0) as usize);
    let mut sc = Scenario::paper(Strategy::ThreeStep).expect("default scene");
    if std::env::var("SCENE").is_ok_and(|v| v == "board") {
        sc.scene = vs_sim::default_board_scene();
    }
    if let Some(noise) = std::env::var("NOISE_PX").ok().and_then(|v| v.parse().ok()) {
        sc.sim.feature_noise_px = noise;
        sc.sim.epipole_noise_px = noise;
        sc.sim.seed = std::env::var("SEED")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(5);
    }
    if let Ok(patch) = std::env::var("CONTROL_PATCH") {
        let mut cfg = serde_json::to_value(sc.control).expect("serialises");
        let patch: serde_json::Value = serde_json::from_str(&patch).expect("JSON");
        merge(&mut cfg, &patch);
        sc.control = serde_json::from_value(cfg).expect("a valid patch");
    }
    if std::env::var("ENFORCE_FOV").is_ok_and(|v| v == "0") {
        sc.sim.enforce_fov = false;
    }
    let theta = std::env::var("THETA_DEG")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(theta_over_pi * std::f64::consts::PI, f64::to_radians);
    let run = simulate(&sc, Pose2::new(*x, *y, theta)).expect("run");
    for (i, s) in run.trajectory.iter().enumerate() {
        if i % every == 0 || i + 1 == run.trajectory.len() {
            let e = s
                .epipoles_true
                .map(|e| format!("e_au {:+.2e} e_du {:+.2e}", e.e_au_m, e.e_du_m))
                .unwrap_or_else(|| "epipoles undefined".into());
            println!(
                "t {:6.2} {:?} pose ({:.3}, {:.3}, {:.2} deg) cmd ({:.3}, {:.3}) {e} d_hat {:.2} hold {:?}",
                s.t_s, s.phase, s.pose.x_m, s.pose.y_m, s.pose.theta_rad.to_degrees(), s.command.v_m_s, s.command.omega_rad_s, s.d_hat_m, s.hold
            );
        }
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&run.summary).expect("summary serialises")
    );
}

fn merge(base: &mut serde_json::Value, patch: &serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p)) => {
            for (k, v) in p {
                merge(b.entry(k.clone()).or_insert(serde_json::Value::Null), v);
            }
        }
        (b, p) => *b = p.clone(),
    }
}
