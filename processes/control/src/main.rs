//! `vs-control`: the control process. Subscribes to vision's measurements, runs the
//! three-step controller (or the baseline), publishes velocity commands and signals
//! each one to the drive. All control logic is in the library; this file only wires
//! it to iceoryx2 and the clock.
//!
//! Its WaitSet carries vision's measurement event and the control timer
//! (`[control] rate_hz`, a [`vs_ipc_types::PeriodicTimer`]). A measurement is acted on the moment it arrives: the
//! command computed from it is published within the same wake-up. Between frames the
//! interval ticks on, and the controller predicts the epipoles forward (eqs. 19-20).
//! Every command's `dt` is the time since the previous one
//! ([`ControlProcessConfig::command_dt_s`](vs_control::ControlProcessConfig::command_dt_s)),
//! and the timer's ticks are counted, with the ones that ran over half a period
//! late ([`vs_ipc_types::TickCounter`]), in the heartbeat.
//!
//! Staleness is measured by the clock: each command passes the newest measurement's
//! age, `now - capture_ns`, to the controller, which holds the robot past
//! `measurement_timeout_s` however few ticks have run (a frozen process wakes up to a
//! measurement as old as it is). The clock reading is the command's
//! `control_out_ns`, so `vservo replay` recomputes the same age and `dt` from the
//! recording. While the drive reports any fault (a command timeout, a motor-board
//! fault, a pending re-arm), or publishes no state for `drive_state_timeout_ms`
//! (frozen or gone), control holds: the laws' states must not integrate commands
//! that move nothing.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use vs_control::{measurement_age_s, ControlFile, Controller, HoldReason, Measurement, Strategy};
use vs_deployment::{announce_ready, init_logging, Validate};
use vs_ipc_types::event_loop::{run_until_signal, LoopEnd};
use vs_ipc_types::services::{
    open_command_events, open_drive_state, open_epipole_measurements, open_measurement_events,
    open_servo_cycles, open_velocity_commands, process_node,
};
use vs_ipc_types::{
    monotonic_ns, DriveFault, HeartbeatSender, HoldSource, MessageHeader, PeriodicTimer,
    ProcessRole, TickCounter, VelocityCommand,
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

/// After a new servoing cycle (`vservo soak`), control ignores the measurements of
/// frames captured up to this long after it reset, ns: the drive places the robot
/// within a tick and publishes its state every 10 ms, and the camera renders the pose
/// of the last state. Without it the new controller took the previous cycle's frames,
/// from the goal, for the new start: it skipped step 1 from (1.07, 3.33, 0.70 pi) and
/// step 2 drove the board out of view (`vservo soak --minutes 2 --seed 3`).
const CYCLE_FRAME_MARGIN_NS: u64 = 50_000_000;

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    // Only SIGINT and SIGTERM stop the process; SIGHUP is ignored.
    vs_ipc_types::shutdown::install()?;
    let mut file: ControlFile = vs_deployment::load_or_default(args.config.as_deref())?;
    if let Some(rate) = args.rate_hz {
        file.control.rate_hz = rate;
    }
    match args.strategy.as_deref() {
        None => {}
        Some("three-step") => {
            file.control.law = vs_control::ControlConfig::for_strategy(Strategy::ThreeStep)
        }
        Some("three-step-paper-gains") => {
            file.control.law =
                vs_control::ControlConfig::for_strategy(Strategy::ThreeStepPaperGains)
        }
        Some("baseline") => {
            file.control.law = vs_control::ControlConfig::for_strategy(Strategy::Baseline)
        }
        Some(other) => anyhow::bail!(
            "--strategy must be three-step, three-step-paper-gains or baseline, got {other:?}"
        ),
    }
    file.validate()
        .map_err(|e| anyhow!("`{}` {}", e.key, e.reason))?;
    let session_token = vs_ipc_types::session::token_from_env().map_err(|e| anyhow!(e))?;
    let cfg = file.control;
    let camera = file.scene.camera;
    let mut controller = Controller::new(cfg.law).context("control config")?;
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let subscriber = open_epipole_measurements(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to measurements: {e:?}"))?;
    let drive_states = open_drive_state(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to drive state: {e:?}"))?;
    let publisher = open_velocity_commands(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            anyhow!(
                "publish velocity commands (is another vs-control running on this prefix?): {e:?}"
            )
        })?;
    let notifier = open_command_events(&node)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("notify commands: {e:?}"))?;
    let send = |cmd: VelocityCommand| -> Result<()> {
        publisher
            .send_copy(cmd)
            .map_err(|e| anyhow!("send command: {e:?}"))?;
        notifier
            .notify()
            .map_err(|e| anyhow!("notify command: {e:?}"))?;
        Ok(())
    };
    let measurement_events = open_measurement_events(&node)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("listen to measurement events: {e:?}"))?;
    let cycles = open_servo_cycles(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to servo cycles: {e:?}"))?;
    let mut heartbeat =
        HeartbeatSender::new(&node, ProcessRole::Control).map_err(|e| anyhow!(e))?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("create waitset: {e:?}"))?;
    let measurement_guard = waitset
        .attach_notification(&measurement_events)
        .map_err(|e| anyhow!("attach measurement events: {e:?}"))?;
    let period = cfg.tick_period();
    // A timerfd, not `attach_interval`, whose wake-ups the WaitSet rounds up to the
    // next millisecond (`vs_ipc_types::PeriodicTimer`).
    let timer = PeriodicTimer::new(period).context("control timer")?;
    let tick_guard = waitset
        .attach_notification(&timer)
        .map_err(|e| anyhow!("attach control timer: {e:?}"))?;
    let mut ticks = TickCounter::new(period.as_nanos() as u64, timer.first_expiry_ns());
    let mut header = MessageHeader::new(0);
    let mut drive_fault = DriveFault::None;
    // When the newest drive state was published (0: none yet).
    let mut drive_state_ns = 0u64;
    let drive_state_timeout_ns = cfg.drive_state_timeout_ms * 1_000_000;
    // When the previous command was computed (its `control_out_ns`).
    let mut previous_command_ns: Option<u64> = None;
    // Measurements of frames captured before this are of the previous servoing cycle.
    let mut cycle_frames_from_ns: u64 = 0;
    let mut failure: Option<anyhow::Error> = None;
    announce_ready();
    tracing::info!(%prefix, rate_hz = cfg.rate_hz, strategy = %cfg.law.strategy, session = session_token != 0, "control ready");
    let mut on_event = |id: WaitSetAttachmentId<ipc::Service>| {
        let ticked = id.has_event_from(&tick_guard) && timer.take_expirations() > 0;
        let measured = id.has_event_from(&measurement_guard);
        if !(ticked || measured) {
            return CallbackProgression::Continue;
        }
        let mut step = || -> Result<()> {
            if ticked && ticks.on_tick(monotonic_ns()) > 0 {
                tracing::debug!(counts = ?ticks.counts(), "control tick late");
            }
            heartbeat
                .beat_if_due(ticks.counts())
                .map_err(|e| anyhow!(e))?;
            // A new servoing cycle (`vservo soak`): the controller starts over, and the
            // commands' sequence too, as after a restart (`vservo replay` knows that).
            let now = monotonic_ns();
            while let Some(r) = cycles
                .receive()
                .map_err(|e| anyhow!("receive servo cycle: {e:?}"))?
            {
                if r.is_current(now, session_token) {
                    controller = Controller::new(cfg.law).context("control config")?;
                    cycle_frames_from_ns =
                        r.header.stamps.control_out_ns.max(now) + CYCLE_FRAME_MARGIN_NS;
                    header = MessageHeader::new(0);
                    previous_command_ns = None;
                    tracing::info!(
                        cycle = r.cycle,
                        "new servoing cycle: the controller starts over"
                    );
                } else {
                    tracing::warn!(
                        "ignored a servo-cycle request that is not this run's or not from now"
                    );
                }
            }
            // Consume the notifications, then every queued measurement.
            let _ = measurement_events.try_wait(|_| {});
            while let Some(sample) = subscriber
                .receive()
                .map_err(|e| anyhow!("receive measurement: {e:?}"))?
            {
                if sample.header.stamps.capture_ns < cycle_frames_from_ns {
                    continue;
                }
                header.stamps = sample.header.stamps;
                header.stamps.control_in_ns = monotonic_ns();
                match Measurement::from_wire_in_view(&sample, &camera) {
                    Some(m) => controller.on_measurement(m),
                    None => controller.on_invalid_measurement(),
                }
            }
            while let Some(state) = drive_states
                .receive()
                .map_err(|e| anyhow!("receive drive state: {e:?}"))?
            {
                // A fault code that names no fault is garbage: hold as for a fault.
                let fault = state.fault.get().unwrap_or(DriveFault::MotorFault);
                if fault.blocks_commands() != drive_fault.blocks_commands() {
                    tracing::warn!(?fault, "drive fault changed");
                }
                drive_fault = fault;
                drive_state_ns = state.published_ns;
            }
            let now = monotonic_ns();
            let drive_silent =
                drive_state_ns == 0 || now.saturating_sub(drive_state_ns) > drive_state_timeout_ns;
            // Any fault means the drive is not executing: it stopped, and its actuator
            // will ramp up from rest. Hold until it reports executing again (a hold is
            // a fresh command, which clears a command timeout at once), so that the
            // laws' states (the limiter, `d_hat`) restart from rest with it instead of
            // integrating velocities the robot never had.
            let (out, source) = if drive_fault != DriveFault::None {
                (
                    controller.hold_for(HoldReason::DriveFault),
                    HoldSource::DriveFault,
                )
            } else if drive_silent {
                (
                    controller.hold_for(HoldReason::DriveSilent),
                    HoldSource::DriveSilent,
                )
            } else {
                let out = controller.tick_with_measurement_age(
                    cfg.command_dt_s(previous_command_ns, now),
                    measurement_age_s(header.stamps.capture_ns, now),
                );
                let source = if out.hold.is_some() {
                    HoldSource::Controller
                } else {
                    HoldSource::None
                };
                (out, source)
            };
            header.stamps.control_out_ns = now;
            previous_command_ns = Some(now);
            send(VelocityCommand {
                header,
                v_m_s: out.command.v_m_s,
                omega_rad_s: out.command.omega_rad_s,
                step: u32::from(out.phase.step()),
                holding: out.hold.is_some().into(),
                hold_source: source.into(),
                session_token,
            })?;
            header.sequence += 1;
            Ok(())
        };
        match step() {
            Ok(()) => CallbackProgression::Continue,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        }
    };
    let end = run_until_signal(&waitset, &mut on_event).map_err(|e| anyhow!("waitset: {e:?}"));
    if matches!(end, Ok(LoopEnd::Signal)) {
        tracing::info!(signal = ?vs_ipc_types::shutdown::signal(), "signal received, control stopping");
    }
    tracing::info!(counts = ?ticks.counts(), "control ticks");
    // Stop the robot first, whatever ended the loop: a last zero command, flagged as
    // holding.
    header.stamps.control_out_ns = monotonic_ns();
    let stop = send(VelocityCommand {
        header,
        v_m_s: 0.0,
        omega_rad_s: 0.0,
        step: u32::from(controller.phase().step()),
        holding: true.into(),
        hold_source: HoldSource::Controller.into(),
        session_token,
    });
    end?;
    failure.map_or(stop, Err)
}
