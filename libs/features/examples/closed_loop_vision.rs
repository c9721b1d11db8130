//! The closed loop on epipoles estimated from noisy image points, on the paper scene
//! and on the deep non-planar target: final errors and per-frame epipole errors near
//! the desired axis, over four noise seeds per Table 1 start.
//!
//! `cargo run --release -p vs-features --example closed_loop_vision`

#[path = "../tests/integration/sim_vision.rs"]
mod sim_vision;

use sim_vision::{median_abs, EstimatedVision};
use vs_laws::Strategy;
use vs_sim::{deep_target_scene, paper_scene, simulate_with, Scenario, TABLE1_STARTS};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut sc = Scenario::paper(Strategy::ThreeStep)?;
    sc.sim.record = false;
    sc.sim.feature_noise_px = 0.5;
    let scenes = [
        ("paper (10 points, 15-19 m)", paper_scene(&sc.camera)?),
        (
            "deep target (30 points, 15-40 m)",
            deep_target_scene(&sc.camera)?,
        ),
    ];
    println!("| scene | start | seed | converged | position error, cm | heading error, deg | median epipole error near the axis, e_au / e_du px | median heading error, deg |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, scene) in scenes {
        sc.scene = scene;
        let (mut worst_cm, mut worst_deg, mut all_converged) = (0f64, 0f64, true);
        for seed_round in 0..4u64 {
            for (i, start) in TABLE1_STARTS.iter().enumerate() {
                sc.sim.seed = i as u64 + 3 * seed_round;
                let mut vision = EstimatedVision::default();
                let r = simulate_with(&sc, *start, &mut vision)?.summary;
                let e = &vision.near_axis;
                println!(
                    "| {name} | ({}, {}, {:.2} pi) | {} | {} | {:.2} | {:.3} | {:.2} / {:.2} | {:.3} |",
                    start.x_m,
                    start.y_m,
                    start.theta_rad / std::f64::consts::PI,
                    sc.sim.seed,
                    r.converged,
                    100.0 * r.position_error_m,
                    r.heading_error_rad.to_degrees(),
                    median_abs(e.iter().map(|f| f.e_au_px)),
                    median_abs(e.iter().map(|f| f.e_du_px)),
                    median_abs(e.iter().map(|f| f.heading_rad)).to_degrees(),
                );
                worst_cm = worst_cm.max(100.0 * r.position_error_m);
                worst_deg = worst_deg.max(r.heading_error_rad.to_degrees());
                all_converged &= r.converged;
            }
        }
        eprintln!(
            "{name}: all converged {all_converged}, worst {worst_cm:.2} cm, {worst_deg:.3} deg"
        );
    }
    Ok(())
}
