//! Prints a three-step run's trajectory, one line every N control ticks, for debugging.
//!
//! `cargo run --release -p vs-sim --example trace -- X Y THETA_OVER_PI [EVERY]`

use vs_control::Strategy;
use vs_geometry::Pose2;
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
    if let Some(noise) = std::env::var("NOISE_PX").ok().and_then(|v| v.parse().ok()) {
        sc.sim.feature_noise_px = noise;
        sc.sim.epipole_noise_px = noise;
        sc.sim.seed = 5;
    }
    let run = simulate(
        &sc,
        Pose2::new(*x, *y, theta_over_pi * std::f64::consts::PI),
    )
    .expect("run");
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
