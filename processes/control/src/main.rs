//! `vs-control`: the control process. Wires iceoryx2 to [`vs_control::ControlNode`]:
//! subscribes to vision's measurements and the drive's states, runs the three-step
//! controller (or the baseline), publishes velocity commands and signals each one to
//! the drive.
//!
//! Its WaitSet carries vision's measurement event and the control timer
//! (`[control] rate_hz`, a [`vs_ipc_types::PeriodicTimer`]). A measurement is acted on
//! the moment it arrives: the command computed from it is published within the same
//! wake-up. Between frames the interval ticks on, and the controller predicts the
//! epipoles forward (eqs. 19-20). Every command's `dt` is the time since the previous
//! one ([`ControlProcessConfig::command_dt_s`](vs_control::ControlProcessConfig::command_dt_s)),
//! and the timer's ticks are counted, with the ones that ran over half a period late
//! ([`vs_ipc_types::TickCounter`]), in the heartbeat.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use vs_control::{strategy_law, ControlFile, ControlNode};
use vs_deployment::{announce_ready, init_logging, Validate};
use vs_ipc_types::event_loop::{run_until_signal_or_error, LoopEnd};
use vs_ipc_types::services::{
    open_command_events, open_drive_state, open_epipole_measurements, open_measurement_events,
    open_servo_cycles, open_velocity_commands, process_node,
};
use vs_ipc_types::{
    monotonic_ns, DriveState, EpipoleMeasurement, HeartbeatSender, PeriodicTimer, ProcessRole,
    ServoCycleRequest, TickCounter, VelocityCommand,
};

#[derive(Parser)]
#[command(
    name = "vs-control",
    about = "Three-step visual-servoing control process"
)]
struct Args {
    /// Deployment file (`configs/sim.toml`); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Control rate, Hz, overriding `[control] rate_hz` (up to 1000).
    #[arg(long)]
    rate_hz: Option<f64>,
    /// `three-step` or `baseline` (with its defaults), overriding `[control.law]`.
    #[arg(long)]
    strategy: Option<String>,
    /// iceoryx2 resource prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Log one JSON object per line.
    #[arg(long)]
    log_json: bool,
}

/// Control's iceoryx2 ports.
struct Ports {
    measurements: Subscriber<ipc::Service, EpipoleMeasurement, ()>,
    measurement_events: Listener<ipc::Service>,
    drive_states: Subscriber<ipc::Service, DriveState, ()>,
    cycles: Subscriber<ipc::Service, ServoCycleRequest, ()>,
    commands: Publisher<ipc::Service, VelocityCommand, ()>,
    command_events: Notifier<ipc::Service>,
}

impl Ports {
    fn open(node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            measurements: open_epipole_measurements(node)?.subscriber_builder().create().map_err(|e| anyhow!("subscribe to measurements: {e:?}"))?,
            measurement_events: open_measurement_events(node)?.listener_builder().create().map_err(|e| anyhow!("listen to measurement events: {e:?}"))?,
            drive_states: open_drive_state(node)?.subscriber_builder().create().map_err(|e| anyhow!("subscribe to drive state: {e:?}"))?,
            cycles: open_servo_cycles(node)?.subscriber_builder().create().map_err(|e| anyhow!("subscribe to servo cycles: {e:?}"))?,
            commands: open_velocity_commands(node)?
                .publisher_builder()
                .create()
                .map_err(|e| anyhow!("publish velocity commands (is another vs-control running on this prefix?): {e:?}"))?,
            command_events: open_command_events(node)?.notifier_builder().create().map_err(|e| anyhow!("notify commands: {e:?}"))?,
        })
    }

    /// Publishes `cmd` and wakes the drive.
    fn send(&self, cmd: VelocityCommand) -> Result<()> {
        self.commands
            .send_copy(cmd)
            .map_err(|e| anyhow!("send command: {e:?}"))?;
        self.command_events
            .notify()
            .map_err(|e| anyhow!("notify command: {e:?}"))?;
        Ok(())
    }
}

/// The deployment file with the command line's overrides, checked.
fn deployment(args: &Args) -> Result<ControlFile> {
    let mut file: ControlFile = vs_deployment::load_or_default(args.config.as_deref())?;
    file.section.rate_hz = args.rate_hz.unwrap_or(file.section.rate_hz);
    if let Some(name) = args.strategy.as_deref() {
        file.section.law = strategy_law(name).map_err(|e| anyhow!(e))?;
    }
    file.validate()
        .map_err(|e| anyhow!("`{}` {}", e.key, e.reason))?;
    Ok(file)
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    // Only SIGINT and SIGTERM stop the process; SIGHUP is ignored.
    vs_ipc_types::shutdown::install()?;
    let file = deployment(&args)?;
    let session_token = vs_ipc_types::session::token_from_env().map_err(|e| anyhow!(e))?;
    let cfg = file.section;
    let mut control =
        ControlNode::new(cfg, file.scene.camera, session_token).context("control config")?;
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let ports = Ports::open(&node)?;
    let mut heartbeat =
        HeartbeatSender::new(&node, ProcessRole::Control).map_err(|e| anyhow!(e))?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create waitset: {e:?}"))?;
    let measurement_guard = waitset
        .attach_notification(&ports.measurement_events)
        .map_err(|e| anyhow!("attach measurement events: {e:?}"))?;
    let period = cfg.tick_period();
    // A timerfd, not `attach_interval`, whose wake-ups the WaitSet rounds up to the
    // next millisecond (`vs_ipc_types::PeriodicTimer`).
    let timer = PeriodicTimer::new(period).context("control timer")?;
    let tick_guard = waitset
        .attach_notification(&timer)
        .map_err(|e| anyhow!("attach control timer: {e:?}"))?;
    let mut ticks = TickCounter::new(period.as_nanos() as u64, timer.first_expiry_ns());
    announce_ready();
    tracing::info!(%prefix, rate_hz = cfg.rate_hz, strategy = %cfg.law.strategy, session = session_token != 0, "control ready");
    let end = run_until_signal_or_error(&waitset, |id| -> Result<()> {
        let ticked = id.has_event_from(&tick_guard) && timer.take_expirations() > 0;
        if !(ticked || id.has_event_from(&measurement_guard)) {
            return Ok(());
        }
        if ticked && ticks.on_tick(monotonic_ns()) > 0 {
            tracing::debug!(counts = ?ticks.counts(), "control tick late");
        }
        heartbeat
            .beat_if_due(ticks.counts())
            .map_err(|e| anyhow!(e))?;
        let now = monotonic_ns();
        while let Some(r) = ports
            .cycles
            .receive()
            .map_err(|e| anyhow!("receive servo cycle: {e:?}"))?
        {
            control
                .on_cycle_request(&r, now)
                .context("control config")?;
        }
        // Consume the notifications, then every queued measurement.
        let _ = ports.measurement_events.try_wait(|_| {});
        while let Some(m) = ports
            .measurements
            .receive()
            .map_err(|e| anyhow!("receive measurement: {e:?}"))?
        {
            control.on_measurement(&m, monotonic_ns());
        }
        while let Some(s) = ports
            .drive_states
            .receive()
            .map_err(|e| anyhow!("receive drive state: {e:?}"))?
        {
            control.on_drive_state(&s);
        }
        ports.send(control.command(monotonic_ns()))
    });
    if matches!(end, Ok(Ok(LoopEnd::Signal))) {
        tracing::info!(signal = ?vs_ipc_types::shutdown::signal(), "signal received, control stopping");
    }
    tracing::info!(counts = ?ticks.counts(), "control ticks");
    // Stop the robot first, whatever ended the loop: a last zero command, flagged as
    // holding.
    let stop = ports.send(control.stop_command(monotonic_ns()));
    end.map_err(|e| anyhow!("waitset: {e:?}"))??;
    stop
}
