//! `vs-drive`: the motor-driver process (backend `sim` or `serial`). Integrates the simulated base in
//! an iceoryx2 WaitSet: a timer at the integration rate, and the command events
//! attached with the command deadline, so a silent controller is noticed by the
//! WaitSet itself. Publishes the drive state.
//!
//! Commands are judged by their issue stamp (`control_out_ns`): one older than the
//! deadline is refused, so a queue that filled while the drive was frozen is not
//! replayed. With a session token ([`vs_ipc_types::session`]) only commands that
//! carry it are obeyed. Every way out (a signal, an error, a panic: the serial
//! backend's `Drop`) ends with the motors commanded to zero.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::Duration;
use vs_control::Twist;
use vs_deployment::{announce_ready, init_logging, Validate};
use vs_drive::Verdict;
use vs_drive::{Backend, DriveFile};
use vs_ipc_types::event_loop::{run_until_signal, LoopEnd};
use vs_ipc_types::services::{
    open_command_events, open_drive_state, open_rearm_requests, open_servo_cycles,
    open_velocity_commands, process_node,
};
use vs_ipc_types::{
    monotonic_ns, DriveFault, DriveState, HeartbeatSender, MessageHeader, PeriodicTimer, PoseMsg,
    ProcessRole, StageStamps, TickCounter,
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
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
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

fn parse_pose(s: &str) -> Result<vs_geometry::Pose2, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("not a number in `{s}`"))
        })
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, t] if v.iter().all(|c| c.is_finite()) => Ok(vs_geometry::Pose2::new(*x, *y, *t)),
        _ => Err(format!("expected X,Y,THETA, got `{s}`")),
    }
}

fn pose_msg(p: &vs_geometry::Pose2) -> PoseMsg {
    PoseMsg {
        x_m: p.x_m,
        y_m: p.y_m,
        theta_rad: p.theta_rad,
    }
}

/// Commands refused, by reason, for the drive state and the logs.
#[derive(Debug, Default, Clone, Copy)]
struct Refused {
    stale: u64,
    foreign: u64,
    malformed: u64,
}

/// Logs the first of a kind and then every `EVERY`th, so a flood stays readable.
fn log_every(count: u64) -> bool {
    const EVERY: u64 = 200;
    count == 1 || count.is_multiple_of(EVERY)
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    // Only SIGINT and SIGTERM stop the process; SIGHUP is ignored.
    vs_ipc_types::shutdown::install()?;
    let mut file: DriveFile = vs_deployment::load_or_default(args.config.as_deref())?;
    if let Some(d) = args.deadline_ms {
        file.drive.deadline_ms = d;
    }
    file.validate()
        .map_err(|e| anyhow!("`{}` {}", e.key, e.reason))?;
    let session_token = vs_ipc_types::session::token_from_env().map_err(|e| anyhow!(e))?;
    let cfg = file.drive;
    let initial = args.initial.unwrap_or(file.scene.initial_pose.pose());
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let subscriber = open_velocity_commands(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to velocity commands: {e:?}"))?;
    let listener = open_command_events(&node)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("listen to command events: {e:?}"))?;
    let rearm_requests = open_rearm_requests(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to re-arm requests: {e:?}"))?;
    let publisher = open_drive_state(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("publish drive state: {e:?}"))?;
    let cycles = open_servo_cycles(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to servo cycles: {e:?}"))?;
    let mut heartbeat = HeartbeatSender::new(&node, ProcessRole::Drive).map_err(|e| anyhow!(e))?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create waitset: {e:?}"))?;
    let deadline = Duration::from_millis(cfg.deadline_ms);
    let deadline_ns = cfg.deadline_ms * 1_000_000;
    let command_guard = waitset
        .attach_deadline(&listener, deadline)
        .map_err(|e| anyhow!("attach command deadline: {e:?}"))?;
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    // A timerfd, not `attach_interval`: the WaitSet's own timeouts have a resolution
    // of a millisecond, a whole period at 1 kHz (`vs_ipc_types::PeriodicTimer`).
    let timer = PeriodicTimer::new(period).context("integration timer")?;
    let tick_guard = waitset
        .attach_notification(&timer)
        .map_err(|e| anyhow!("attach integration timer: {e:?}"))?;
    let mut ticks = TickCounter::new(period.as_nanos() as u64, timer.first_expiry_ns());

    // From here on the backend exists: every way out of `main` ends in `stop_now`
    // (below) or, on a panic, in the serial backend's `Drop`.
    let mut drive = Backend::new(&cfg, initial);
    let mut header = MessageHeader::new(0);
    let mut steps = 0u64;
    let mut last_step_ns = monotonic_ns();
    let mut deadline_misses = 0u64;
    let mut refused = Refused::default();
    let mut publisher_id = None;
    let mut failure: Option<anyhow::Error> = None;
    // The stamps of the first command applied from the newest frame.
    let mut frame_stamps = StageStamps::default();
    let state =
        |drive: &Backend, header: MessageHeader, frame_stamps, refused: Refused| DriveState {
            header,
            frame_stamps,
            true_pose: pose_msg(&drive.true_pose()),
            odometry: pose_msg(&drive.odometry()),
            commanded_v_m_s: drive.command().v_m_s,
            commanded_omega_rad_s: drive.command().omega_rad_s,
            applied_v_m_s: drive.applied().v_m_s,
            applied_omega_rad_s: drive.applied().omega_rad_s,
            fault: drive.fault().into(),
            published_ns: monotonic_ns(),
            stale_commands_refused: refused.stale,
            foreign_commands_refused: refused.foreign,
            malformed_commands_refused: refused.malformed,
        };
    // Publish the initial pose at once, so the simulated camera can render.
    publisher
        .send_copy(state(&drive, header, frame_stamps, refused))
        .map_err(|e| anyhow!("send drive state: {e:?}"))?;
    header.sequence += 1;
    announce_ready();
    tracing::info!(%prefix, rate_hz = cfg.rate_hz, deadline_ms = cfg.deadline_ms, ?initial, session = session_token != 0, "drive ready");
    let mut on_event = |id: WaitSetAttachmentId<ipc::Service>| {
        if id.has_event_from(&command_guard) {
            let _ = listener.try_wait(|_| {});
            // Newest command wins; older ones queued since are superseded.
            loop {
                let cmd = match subscriber.receive() {
                    Ok(Some(cmd)) => cmd,
                    Ok(None) => break,
                    Err(e) => {
                        failure = Some(anyhow!("receive command: {e:?}"));
                        return CallbackProgression::Stop;
                    }
                };
                let from = cmd.header().publisher_id();
                if publisher_id != Some(from) {
                    if publisher_id.is_some() {
                        tracing::warn!(publisher = ?from, "a different process now publishes velocity commands");
                    } else {
                        tracing::info!(publisher = ?from, "velocity commands from a publisher");
                    }
                    publisher_id = Some(from);
                }
                let now = monotonic_ns();
                if session_token != 0 && cmd.session_token != session_token {
                    refused.foreign += 1;
                    if log_every(refused.foreign) {
                        tracing::error!(refused = refused.foreign, publisher = ?from, "REFUSED: a velocity command without this run's session token; another vs-control holds the command service");
                    }
                    continue;
                }
                let issued = cmd.header.stamps.control_out_ns;
                let verdict = match cmd.holding.get() {
                    Some(true) => drive.on_hold(issued, now),
                    Some(false) => {
                        drive.on_command(Twist::new(cmd.v_m_s, cmd.omega_rad_s), issued, now)
                    }
                    None => {
                        refused.malformed += 1;
                        if log_every(refused.malformed) {
                            tracing::error!(
                                refused = refused.malformed,
                                holding = cmd.holding.raw(),
                                "refused a velocity command whose `holding` is not a bool"
                            );
                        }
                        continue;
                    }
                };
                if verdict == Verdict::Stale {
                    refused.stale += 1;
                    if log_every(refused.stale) {
                        tracing::warn!(
                            refused = refused.stale,
                            age_ms = now.saturating_sub(issued) as f64 * 1e-6,
                            deadline_ms = cfg.deadline_ms,
                            "refused a velocity command issued longer ago than the deadline"
                        );
                    }
                    continue;
                }
                header.stamps = cmd.header.stamps;
                header.stamps.drive_applied_ns = now;
                if header.stamps.capture_ns != frame_stamps.capture_ns {
                    frame_stamps = header.stamps;
                }
            }
        } else if id.has_missed_deadline(&command_guard) {
            deadline_misses += 1;
            if deadline_misses == 1 || deadline_misses.is_multiple_of(50) {
                tracing::warn!(
                    deadline_ms = cfg.deadline_ms,
                    misses = deadline_misses,
                    "no command within the deadline: stopped"
                );
            }
        }
        if id.has_event_from(&tick_guard) && timer.take_expirations() > 0 {
            let now = monotonic_ns();
            ticks.on_tick(now);
            if let Err(e) = heartbeat.beat_if_due(ticks.counts()) {
                failure = Some(anyhow!(e));
                return CallbackProgression::Stop;
            }
            loop {
                match cycles.receive() {
                    Ok(Some(r)) if r.is_current(now, session_token) => {
                        let p = r.initial_pose;
                        let pose = vs_geometry::Pose2::new(p.x_m, p.y_m, p.theta_rad);
                        match drive.start_cycle(pose) {
                            Ok(()) => tracing::info!(
                                cycle = r.cycle,
                                ?pose,
                                "new servoing cycle: placed at rest"
                            ),
                            Err(why) => tracing::warn!(why, "servo-cycle request refused"),
                        }
                    }
                    Ok(Some(_)) => tracing::warn!(
                        "ignored a servo-cycle request that is not this run's or not from now"
                    ),
                    Ok(None) => break,
                    Err(e) => {
                        failure = Some(anyhow!("receive servo cycle: {e:?}"));
                        return CallbackProgression::Stop;
                    }
                }
            }
            loop {
                match rearm_requests.receive() {
                    Ok(Some(r)) => {
                        let age_ns = now.saturating_sub(r.header.stamps.control_out_ns);
                        if r.header.stamps.control_out_ns > now
                            || age_ns > deadline_ns.max(1_000_000_000)
                        {
                            tracing::warn!(
                                age_ms = age_ns as f64 * 1e-6,
                                "ignored a re-arm request that is not from now"
                            );
                            continue;
                        }
                        match drive.rearm() {
                            Ok(()) => {
                                tracing::warn!("re-armed by request: commands move the robot again")
                            }
                            Err(why) => tracing::warn!(?why, "re-arm refused"),
                        }
                    }
                    Ok(None) => break,
                    Err(e) => {
                        failure = Some(anyhow!("receive re-arm request: {e:?}"));
                        return CallbackProgression::Stop;
                    }
                }
            }
            // The time the gate judges the command's age at: taken again here, not at
            // the wake-up, so that a freeze between the two (SIGSTOP, a stall) cannot
            // let a command that was fresh at the wake-up reach the board afterwards
            // (seen once in six runs of the freeze test in `tests/safety.rs`: one
            // non-zero wheel command after a 1 s freeze).
            let now = monotonic_ns();
            // The elapsed time, not the nominal period: a late wake-up must not slow the
            // simulated base. Bounded, so a stalled process does not teleport it.
            let dt_s = ((now - last_step_ns) as f64 * 1e-9).min(5.0 * period.as_secs_f64());
            last_step_ns = now;
            let fault_before = drive.fault();
            drive.step(dt_s, now);
            steps += 1;
            let fault = drive.fault();
            if fault != fault_before {
                match fault {
                    f if f.latches() => tracing::error!(fault = ?f, "motor board fault: stopped"),
                    DriveFault::AwaitingRearm => {
                        tracing::error!(was = ?fault_before, "the board fault cleared; the drive stays stopped until re-armed (`vservo rearm`)")
                    }
                    DriveFault::LinkDown => {
                        tracing::warn!("no valid status from the motor board: stopped")
                    }
                    _ if fault_before.blocks_commands() => {
                        tracing::warn!(?fault, was = ?fault_before, "the motor board is ready again")
                    }
                    _ => {}
                }
            }
            // A change of fault (a stop) is published at once, not at the next period.
            if steps.is_multiple_of(cfg.publish_every) || fault != fault_before {
                if let Err(e) = publisher.send_copy(state(&drive, header, frame_stamps, refused)) {
                    failure = Some(anyhow!("send drive state: {e:?}"));
                    return CallbackProgression::Stop;
                }
                header.sequence += 1;
            }
        }
        CallbackProgression::Continue
    };
    let end = run_until_signal(&waitset, &mut on_event).map_err(|e| anyhow!("waitset: {e:?}"));
    // Whatever ended the loop: zero to the motors first, then say so.
    drive.stop_now();
    let _ = publisher.send_copy(state(&drive, header, frame_stamps, refused));
    if matches!(end, Ok(LoopEnd::Signal)) {
        tracing::info!(signal = ?vs_ipc_types::shutdown::signal(), "signal received, drive stopped");
    }
    tracing::info!(counts = ?ticks.counts(), "drive ticks");
    if let Backend::Serial(base) = &drive {
        tracing::info!(counters = ?base.counters(), "serial link");
    }
    tracing::info!(
        refused_stale = refused.stale,
        refused_foreign = refused.foreign,
        refused_malformed = refused.malformed,
        "commands refused"
    );
    end?;
    failure.map_or(Ok(()), Err)
}
