//! Finds scene seeds whose points stay in view along all Table 1 three-step runs.
use vs_geometry::{Scene, DESIRED_POSE};
use vs_laws::Strategy;
use vs_sim::*;
fn main() {
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    sc.sim.record = false;
    let mut views = vec![DESIRED_POSE];
    views.extend_from_slice(&TABLE1_STARTS);
    let arg = |i: usize, d: f64| {
        std::env::args()
            .nth(i)
            .and_then(|a| a.parse().ok())
            .unwrap_or(d)
    };
    let region = vs_geometry::scene::Region {
        min: [arg(1, -2.0), 15.0, -4.0],
        max: [arg(2, 2.0), 19.0, 4.0],
    };
    for seed in 0..40u64 {
        let Ok(scene) = Scene::random_visible(seed, 10, &region, &sc.camera, &views, 5.0) else {
            continue;
        };
        sc.scene = scene;
        let runs: Vec<_> = TABLE1_STARTS
            .iter()
            .map(|s| simulate(&sc, *s).unwrap().summary)
            .collect();
        let mut base = Scenario::paper(Strategy::Baseline).unwrap();
        base.sim.record = false;
        base.scene = sc.scene.clone();
        let b = simulate(&base, TABLE1_STARTS[0]).unwrap().summary;
        let ok = runs
            .iter()
            .all(|r| r.converged && r.min_fov_margin_deg >= 2.0);
        let worst_pos = runs.iter().map(|r| r.position_error_m).fold(0.0, f64::max);
        let margin = runs
            .iter()
            .map(|r| r.min_fov_margin_deg)
            .fold(f64::INFINITY, f64::min);
        let t: Vec<_> = runs.iter().map(|r| format!("{:.1}", r.time_s)).collect();
        println!("seed {seed:3} ok={ok} baseline_margin={:.1} worst_pos={worst_pos:.4} margin={margin:.1} times={t:?}", b.min_fov_margin_deg);
    }
}
