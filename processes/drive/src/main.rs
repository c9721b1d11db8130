//! `vs-drive`: the motor-driver process (sim backend). Subscribes to velocity commands,
//! integrates the simulated base at its own rate, publishes the drive state.

use anyhow::{Context, Result};
use clap::Parser;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use vs_control::{LimitsConfig, Twist};
use vs_drive::DriveSim;
use vs_ipc_types::services::{open_drive_state, open_velocity_commands};
use vs_ipc_types::{DriveState, MessageHeader, PoseMsg};

#[derive(Parser)]
#[command(name = "vs-drive", about = "Motor-driver process, simulated backend")]
struct Args {
    /// Initial pose `X,Y,THETA` (metres, radians).
    #[arg(long, default_value = "2,1,0.9424777960769379", value_parser = parse_pose, allow_hyphen_values = true)]
    initial: vs_geometry::Pose2,
    /// Integration and control rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    /// Stop when no command has arrived for this long, ms.
    #[arg(long, default_value_t = 100)]
    deadline_ms: u64,
    /// Publish the state every N steps.
    #[arg(long, default_value_t = 10)]
    publish_every: u64,
    /// iceoryx2 resource prefix (isolates deployments and tests).
    #[arg(long, default_value = "iox2_")]
    prefix: String,
}

fn parse_pose(s: &str) -> Result<vs_geometry::Pose2, String> {
    let v: Vec<f64> = s.split(',').map(|x| x.trim().parse::<f64>().map_err(|_| format!("not a number in `{s}`"))).collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, t] if v.iter().all(|c| c.is_finite()) => Ok(vs_geometry::Pose2::new(*x, *y, *t)),
        _ => Err(format!("expected X,Y,THETA, got `{s}`")),
    }
}

fn pose_msg(p: &vs_geometry::Pose2) -> PoseMsg {
    PoseMsg { x_m: p.x_m, y_m: p.y_m, theta_rad: p.theta_rad }
}

fn main() -> Result<()> {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into())).with_writer(std::io::stderr).init();
    let args = Args::parse();
    anyhow::ensure!(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 10_000.0, "--rate-hz must be in (0, 10000], got {}", args.rate_hz);
    let config = vs_ipc_types::services::config_with_prefix(&args.prefix).context("--prefix")?;
    let node = NodeBuilder::new().config(&config).create::<ipc::Service>().map_err(|e| anyhow::anyhow!("create node: {e:?}"))?;
    let commands = open_velocity_commands(&node).context("open velocity commands")?;
    let subscriber = commands.subscriber_builder().create().map_err(|e| anyhow::anyhow!("subscribe to velocity commands: {e:?}"))?;
    let states = open_drive_state(&node).context("open drive state")?;
    let publisher = states.publisher_builder().create().map_err(|e| anyhow::anyhow!("publish drive state: {e:?}"))?;

    let start = Instant::now();
    let now_ns = || start.elapsed().as_nanos() as u64;
    let mut drive = DriveSim::new(LimitsConfig::default(), args.initial, args.deadline_ms * 1_000_000);
    let period = Duration::from_secs_f64(1.0 / args.rate_hz);
    let mut header = MessageHeader::new(0);
    let mut next = Instant::now();
    tracing::info!(prefix = %args.prefix, rate_hz = args.rate_hz, deadline_ms = args.deadline_ms, "drive ready");
    for step in 0u64.. {
        // Newest command wins; older ones queued since the last step are superseded.
        while let Some(sample) = subscriber.receive().map_err(|e| anyhow::anyhow!("receive command: {e:?}"))? {
            drive.on_command(Twist::new(sample.v_m_s, sample.omega_rad_s), now_ns());
            header.stamps = sample.header.stamps;
        }
        let applied = drive.step(period.as_secs_f64(), now_ns());
        if step % args.publish_every.max(1) == 0 {
            header.stamps.drive_applied_ns = now_ns();
            let state = DriveState {
                header,
                true_pose: pose_msg(&drive.pose()),
                odometry: pose_msg(&drive.pose()),
                commanded_v_m_s: drive.command().v_m_s,
                commanded_omega_rad_s: drive.command().omega_rad_s,
                applied_v_m_s: applied.v_m_s,
                applied_omega_rad_s: applied.omega_rad_s,
                fault: drive.fault(),
            };
            publisher.loan_uninit().map_err(|e| anyhow::anyhow!("loan drive state: {e:?}"))?.write_payload(state).send().map_err(|e| anyhow::anyhow!("send drive state: {e:?}"))?;
            header.sequence += 1;
        }
        next += period;
        let wait = next.saturating_duration_since(Instant::now());
        // node.wait returns an error on SIGINT/SIGTERM: stop cleanly.
        if node.wait(wait).is_err() {
            tracing::info!("signal received, drive stopping");
            break;
        }
    }
    Ok(())
}
