//! `vs-control`: the control process. Subscribes to vision's measurements, runs the
//! three-step controller (or the baseline) at a fixed rate, publishes velocity commands.
//! All control logic is in the library; this file only wires it to iceoryx2 and the clock.

use anyhow::{Context, Result};
use clap::Parser;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use vs_control::{ControlConfig, Controller, FeatureError, Measurement, Strategy};
use vs_geometry::Epipoles;
use vs_ipc_types::services::{open_epipole_measurements, open_velocity_commands};
use vs_ipc_types::{EpipoleMeasurement, MeasurementStatus, MessageHeader, VelocityCommand};

#[derive(Parser)]
#[command(name = "vs-control", about = "Three-step visual-servoing control process")]
struct Args {
    /// Control rate, Hz (200 by default; up to 1000).
    #[arg(long, default_value_t = 200.0)]
    rate_hz: f64,
    /// `three-step` or `baseline`.
    #[arg(long, default_value = "three-step")]
    strategy: String,
    /// iceoryx2 resource prefix (isolates deployments and tests).
    #[arg(long, default_value = "iox2_")]
    prefix: String,
}

/// The controller's view of a valid wire measurement; `None` if vision flagged it
/// invalid.
fn to_measurement(m: &EpipoleMeasurement) -> Option<Measurement> {
    if m.status != MeasurementStatus::Valid {
        return None;
    }
    Some(Measurement {
        epipoles: m.epipoles_defined.then_some(Epipoles { e_au_m: m.e_au_m, e_du_m: m.e_du_m, desired_centre_behind: m.desired_centre_behind }),
        heading_error_rad: m.rotation_defined.then_some(m.heading_error_rad),
        features: m.feature_error_defined.then_some(FeatureError { d_m2: m.d_m2, desired_norm_sq_m2: m.desired_norm_sq_m2 }),
    })
}

fn main() -> Result<()> {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into())).with_writer(std::io::stderr).init();
    let args = Args::parse();
    anyhow::ensure!(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1000.0, "--rate-hz must be in (0, 1000], got {}", args.rate_hz);
    let strategy = match args.strategy.as_str() {
        "three-step" => Strategy::ThreeStep,
        "baseline" => Strategy::Baseline,
        other => anyhow::bail!("--strategy must be three-step or baseline, got {other:?}"),
    };
    let mut controller = Controller::new(ControlConfig::for_strategy(strategy)).context("control config")?;
    let config = vs_ipc_types::services::config_with_prefix(&args.prefix).context("--prefix")?;
    let node = NodeBuilder::new().config(&config).create::<ipc::Service>().map_err(|e| anyhow::anyhow!("create node: {e:?}"))?;
    let subscriber = open_epipole_measurements(&node).context("open measurements")?.subscriber_builder().create().map_err(|e| anyhow::anyhow!("subscribe to measurements: {e:?}"))?;
    let publisher = open_velocity_commands(&node).context("open velocity commands")?.publisher_builder().create().map_err(|e| anyhow::anyhow!("publish velocity commands: {e:?}"))?;
    let start = Instant::now();
    let now_ns = || start.elapsed().as_nanos() as u64;
    let period = Duration::from_secs_f64(1.0 / args.rate_hz);
    let mut header = MessageHeader::new(0);
    let mut next = Instant::now();
    tracing::info!(prefix = %args.prefix, rate_hz = args.rate_hz, %strategy, "control ready");
    loop {
        while let Some(sample) = subscriber.receive().map_err(|e| anyhow::anyhow!("receive measurement: {e:?}"))? {
            header.stamps = sample.header.stamps;
            header.stamps.control_in_ns = now_ns();
            match to_measurement(&sample) {
                Some(m) => controller.on_measurement(m),
                None => controller.on_invalid_measurement(),
            }
        }
        let out = controller.tick(period.as_secs_f64());
        header.stamps.control_out_ns = now_ns();
        let cmd = VelocityCommand { header, v_m_s: out.command.v_m_s, omega_rad_s: out.command.omega_rad_s, step: u32::from(out.phase.step()), holding: out.hold.is_some() };
        publisher.loan_uninit().map_err(|e| anyhow::anyhow!("loan command: {e:?}"))?.write_payload(cmd).send().map_err(|e| anyhow::anyhow!("send command: {e:?}"))?;
        header.sequence += 1;
        next += period;
        if node.wait(next.saturating_duration_since(Instant::now())).is_err() {
            tracing::info!("signal received, control stopping");
            break;
        }
    }
    // Stop the robot first: a last zero command, flagged as holding.
    header.stamps.control_out_ns = now_ns();
    let stop = VelocityCommand { header, v_m_s: 0.0, omega_rad_s: 0.0, step: u32::from(controller.phase().step()), holding: true };
    publisher.loan_uninit().map_err(|e| anyhow::anyhow!("loan stop command: {e:?}"))?.write_payload(stop).send().map_err(|e| anyhow::anyhow!("send stop command: {e:?}"))?;
    Ok(())
}
