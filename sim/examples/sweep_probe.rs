use vs_control::Strategy;
use vs_sim::*;
fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let noise: f64 = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(0.5);
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    sc.sim.feature_noise_px = noise; sc.sim.epipole_noise_px = noise;
    let cfg = SweepConfig { runs: n, ..SweepConfig::default() };
    let t = std::time::Instant::now();
    let rep = sweep(&cfg, &[sc], &|_, _| {}).unwrap();
    let s = &rep.strategies[0];
    println!("{} runs in {:.2?}: success {}/{} median t {:?}", n, t.elapsed(), s.successes, s.runs, s.median_time_s);
    let mut hist = std::collections::BTreeMap::new();
    for f in &s.failures { *hist.entry(format!("{:?} fov<0:{} pos>2cm:{} head:{}", f.outcome, f.min_fov_margin_deg < 0.0, f.position_error_m > 0.02, f.heading_error_rad > 0.5f64.to_radians())).or_insert(0) += 1; }
    for (k, v) in hist { println!("  {v:4} {k}"); }
    for f in s.failures.iter().take(8) { println!("  {:.2?} final {:.3?} -> pos {:.3} head {:.2} fov {:.1} {:?} t {:.1}", f.initial, f.r#final, f.position_error_m, f.heading_error_rad.to_degrees(), f.min_fov_margin_deg, f.outcome, f.time_s); }
}
