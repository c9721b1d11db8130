//! `vs-ros2-robot`: the simulated robot as a ROS 2 robot (`/cmd_vel` in; `/odom`,
//! `/camera/image_raw` or `/camera/image_raw/compressed`, `/camera/camera_info`
//! out). Wires [`vs_ros2_robot::Ros2Robot`] to a loop at the physics rate, beating
//! to the supervisor over iceoryx2.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vs_deployment::{announce_ready, init_logging};
use vs_ipc_types::services::process_node;
use vs_ipc_types::{monotonic_ns, HeartbeatSender, ProcessRole, TickCounts};
use vs_ros2_robot::{Ros2Robot, Ros2RobotFile};

#[derive(Parser)]
#[command(
    name = "vs-ros2-robot",
    about = "The simulated robot as a ROS 2 robot: cmd_vel in; odom, camera images and camera_info out"
)]
struct Args {
    /// Deployment file (`configs/ros2-sim.toml`); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Initial pose `X,Y,THETA` (metres, radians), overriding `[scene] initial_pose`.
    #[arg(long, value_parser = vs_geometry::parse_pose, allow_hyphen_values = true)]
    initial: Option<vs_geometry::Pose2>,
    /// iceoryx2 resource prefix (for the heartbeat), overriding `[iceoryx] prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Log one JSON object per line.
    #[arg(long)]
    log_json: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    vs_ipc_types::shutdown::install()?;
    let file: Ros2RobotFile = vs_deployment::load_or_default(args.config.as_deref())?;
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let mut heartbeat =
        HeartbeatSender::new(&node, ProcessRole::Ros2Robot).map_err(|e| anyhow!(e))?;
    let start = args.initial.unwrap_or(file.scene.initial_pose.pose());
    let cfg = &file.section;
    let mut robot = Ros2Robot::new(cfg, &file.scene, start)?;
    let period = Duration::from_secs_f64(1.0 / cfg.physics_rate_hz);
    announce_ready();
    let mut next = Instant::now();
    loop {
        robot.tick(monotonic_ns())?;
        heartbeat
            .beat_if_due(TickCounts::default())
            .map_err(|e| anyhow!(e))?;
        next = (next + period).max(Instant::now());
        if !vs_ipc_types::shutdown::sleep_until(&node, next) {
            let p = robot.pose();
            tracing::info!(
                frames = robot.frames,
                odometry = robot.odometry,
                x_m = p.x_m,
                y_m = p.y_m,
                theta_rad = p.theta_rad,
                "signal received, simulated robot stopping"
            );
            return Ok(());
        }
    }
}
