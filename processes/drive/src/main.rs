//! `vs-drive`: the motor-driver process (backend `sim`, `serial` or `ros2`). Wires iceoryx2 to
//! [`vs_drive::DriveNode`], whose handlers do the work: a WaitSet with a timer at the
//! integration rate and the command events attached with the command deadline, so a
//! silent controller is noticed by the WaitSet itself. Publishes the drive state.
//!
//! Every way out (a signal, an error, a panic: the serial and ROS 2 backends' `Drop`) ends with
//! the motors commanded to zero.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::Duration;
use vs_deployment::{announce_ready, init_logging, Validate};
use vs_drive::{DriveFile, DriveNode, PublisherWatch};
use vs_ipc_types::event_loop::{run_until_signal_or_error, LoopEnd};
use vs_ipc_types::services::{
    open_command_events, open_drive_state, open_rearm_requests, open_servo_cycles,
    open_velocity_commands, process_node,
};
use vs_ipc_types::{
    monotonic_ns, DriveState, HeartbeatSender, PeriodicTimer, ProcessRole, RearmRequest,
    ServoCycleRequest, TickCounter, VelocityCommand,
};

#[derive(Parser)]
#[command(
    name = "vs-drive",
    about = "Motor-driver process: simulated or serial backend"
)]
struct Args {
    /// Deployment file (`configs/sim.toml`); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Initial pose `X,Y,THETA` (metres, radians), overriding `[scene] initial_pose`.
    #[arg(long, value_parser = vs_geometry::parse_pose, allow_hyphen_values = true)]
    initial: Option<vs_geometry::Pose2>,
    /// Stop when no command has arrived for this long, ms, overriding `[drive] deadline_ms`.
    #[arg(long)]
    deadline_ms: Option<u64>,
    /// iceoryx2 resource prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Log one JSON object per line.
    #[arg(long)]
    log_json: bool,
}

/// The drive's iceoryx2 ports.
struct Ports {
    commands: Subscriber<ipc::Service, VelocityCommand, ()>,
    command_events: Listener<ipc::Service>,
    rearm_requests: Subscriber<ipc::Service, RearmRequest, ()>,
    cycles: Subscriber<ipc::Service, ServoCycleRequest, ()>,
    state: Publisher<ipc::Service, DriveState, ()>,
}

impl Ports {
    fn open(node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            commands: open_velocity_commands(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("subscribe to velocity commands: {e:?}"))?,
            command_events: open_command_events(node)?
                .listener_builder()
                .create()
                .map_err(|e| anyhow!("listen to command events: {e:?}"))?,
            rearm_requests: open_rearm_requests(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("subscribe to re-arm requests: {e:?}"))?,
            cycles: open_servo_cycles(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("subscribe to servo cycles: {e:?}"))?,
            state: open_drive_state(node)?
                .publisher_builder()
                .create()
                .map_err(|e| anyhow!("publish drive state: {e:?}"))?,
        })
    }

    /// Publishes the drive's state now.
    fn publish_state(&self, drive: &mut DriveNode) -> Result<()> {
        self.state
            .send_copy(drive.next_state(monotonic_ns()))
            .map_err(|e| anyhow!("send drive state: {e:?}"))?;
        Ok(())
    }
}

/// Receives every sample waiting on `sub` and hands each to `each`; the first
/// receive error, named by `what`.
fn drain<T: std::fmt::Debug + ZeroCopySend>(
    sub: &Subscriber<ipc::Service, T, ()>,
    what: &str,
    mut each: impl FnMut(&T),
) -> Result<()> {
    while let Some(sample) = sub
        .receive()
        .map_err(|e| anyhow!("receive {what}: {e:?}"))?
    {
        each(&sample);
    }
    Ok(())
}

/// The deployment file with the command line's overrides, checked.
fn deployment(args: &Args) -> Result<DriveFile> {
    let mut file: DriveFile = vs_deployment::load_or_default(args.config.as_deref())?;
    file.section.deadline_ms = args.deadline_ms.unwrap_or(file.section.deadline_ms);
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
    let (cfg, initial) = (
        file.section,
        args.initial.unwrap_or(file.scene.initial_pose.pose()),
    );
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let ports = Ports::open(&node)?;
    let mut heartbeat = HeartbeatSender::new(&node, ProcessRole::Drive).map_err(|e| anyhow!(e))?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create waitset: {e:?}"))?;
    let command_guard = waitset
        .attach_deadline(
            &ports.command_events,
            Duration::from_millis(cfg.deadline_ms),
        )
        .map_err(|e| anyhow!("attach command deadline: {e:?}"))?;
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    // A timerfd, not `attach_interval`: the WaitSet's own timeouts have a resolution
    // of a millisecond, a whole period at 1 kHz (`vs_ipc_types::PeriodicTimer`).
    let timer = PeriodicTimer::new(period).context("integration timer")?;
    let tick_guard = waitset
        .attach_notification(&timer)
        .map_err(|e| anyhow!("attach integration timer: {e:?}"))?;
    let mut ticks = TickCounter::new(period.as_nanos() as u64, timer.first_expiry_ns());
    let mut drive = DriveNode::new(cfg.clone(), initial, session_token, monotonic_ns())?;
    // Publish the initial pose at once, so the simulated camera can render.
    ports.publish_state(&mut drive)?;
    announce_ready();
    tracing::info!(%prefix, rate_hz = cfg.rate_hz, deadline_ms = cfg.deadline_ms, ?initial, session = session_token != 0, "drive ready");
    let mut publishers = PublisherWatch::default();
    let end = run_until_signal_or_error(&waitset, |id| -> Result<()> {
        if id.has_event_from(&command_guard) {
            let _ = ports.command_events.try_wait(|_| {});
            // Newest command wins; older ones queued since are superseded.
            while let Some(cmd) = ports
                .commands
                .receive()
                .map_err(|e| anyhow!("receive command: {e:?}"))?
            {
                publishers.note(cmd.header().publisher_id());
                drive.on_command(&cmd, monotonic_ns());
            }
        } else if id.has_missed_deadline(&command_guard) {
            drive.on_deadline_missed();
        }
        if id.has_event_from(&tick_guard) && timer.take_expirations() > 0 {
            let now = monotonic_ns();
            ticks.on_tick(now);
            heartbeat
                .beat_if_due(ticks.counts())
                .map_err(|e| anyhow!(e))?;
            drain(&ports.cycles, "servo cycle", |r| {
                drive.on_cycle_request(r, now)
            })?;
            drain(&ports.rearm_requests, "re-arm request", |r| {
                drive.on_rearm_request(r, now)
            })?;
            if drive.step(monotonic_ns(), period.as_secs_f64()) {
                ports.publish_state(&mut drive)?;
            }
        }
        Ok(())
    });
    // Whatever ended the loop: zero to the motors first, then say so.
    drive.stop_now();
    let _ = ports.publish_state(&mut drive);
    if matches!(end, Ok(Ok(LoopEnd::Signal))) {
        tracing::info!(signal = ?vs_ipc_types::shutdown::signal(), "signal received, drive stopped");
    }
    tracing::info!(counts = ?ticks.counts(), "drive ticks");
    drive.log_counts();
    end.map_err(|e| anyhow!("waitset: {e:?}"))??;
    Ok(())
}
