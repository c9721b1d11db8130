use vs_control::Strategy;
use vs_sim::*;
use vs_geometry::Pose2;
fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let mut sc = Scenario::paper(Strategy::ThreeStep).unwrap();
    let start = Pose2::new(args[0], args[1], args[2] * std::f64::consts::PI);
    let every = args.get(3).copied().unwrap_or(100.0) as usize;
    let r = simulate(&sc, start).unwrap();
    for (i, s) in r.trajectory.iter().enumerate() {
        if i % every == 0 || i + 1 == r.trajectory.len() {
            println!("t={:6.2} {:?} pose=({:.3},{:.3},{:.2}deg) cmd=({:.3},{:.3}) e_true={:?} D={:?} dhat={:.2} hold={:?}", s.t_s, s.phase, s.pose.x_m, s.pose.y_m, s.pose.theta_rad.to_degrees(), s.command.v_m_s, s.command.omega_rad_s,
              s.epipoles_true.map(|e| (format!("{:.2e}", e.e_au_m), format!("{:.2e}", e.e_du_m))), s.d_m2.map(|d| format!("{:.2e}", d)), s.d_hat_m, s.hold);
        }
    }
    sc.sim.record = false;
}
