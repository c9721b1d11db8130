//! Chooses the chessboard placement of the pipeline's default deployment
//! (`configs/sim.toml`): runs the three-step scheme from `(2, 1, 0.3 pi)` with the
//! board's inner corners as the features, the field of view enforced, 0.3 px of
//! feature noise and `g_t = 3000`, and prints time, accuracy and the field-of-view
//! margin for each board size and distance.
//!
//! `cargo run --release -p vs-sim --example board_search`

use vs_geometry::{ChessboardTarget, Pose2};
use vs_laws::Strategy;
use vs_sim::Scenario;

fn main() {
    let start = Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
    let g_t = 3000.0;
    println!("| board | board y (m) | square (m) | converged | time (s) | steps (s) | position error (mm) | heading error (deg) | FOV margin (deg) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (cols, rows) in [(9, 6), (7, 5), (5, 4)] {
        for y_m in [10.0, 12.0, 14.0] {
            for square_m in [0.45, 0.55, 0.65] {
                let board = ChessboardTarget {
                    inner_columns: cols,
                    inner_rows: rows,
                    square_m,
                    margin_squares: 0.5,
                    centre_m: [0.0, y_m, 0.0],
                };
                let mut sc = Scenario::paper(Strategy::ThreeStep).expect("default scenario");
                sc.scene = board.scene();
                sc.sim.record = false;
                sc.sim.feature_noise_px = 0.3;
                sc.control.step3.g_t = g_t;
                let r = vs_sim::simulate(&sc, start).expect("run").summary;
                let steps: Vec<String> = r
                    .step_durations_s
                    .iter()
                    .map(|s| format!("{s:.1}"))
                    .collect();
                println!(
                    "| {cols}x{rows} | {y_m} | {square_m} | {} | {:.1} | {} | {:.1} | {:.2} | {:.1} |",
                    r.converged,
                    r.time_s,
                    steps.join(" / "),
                    r.position_error_m * 1e3,
                    r.heading_error_rad.to_degrees(),
                    r.min_fov_margin_deg
                );
            }
        }
    }
}
