//! What the drive process does with each input, without the ports: the backend behind
//! its command gate, the drive state it publishes, and the counts it logs. `main.rs`
//! receives from iceoryx2 and calls one handler per input; the clock comes in as
//! arguments (`now_ns`, ns of `CLOCK_MONOTONIC`).
//!
//! Commands are judged by their issue stamp (`control_out_ns`): one older than the
//! deadline is refused, so a queue that filled while the drive was frozen is not
//! replayed. With a session token ([`vs_ipc_types::session`]) only commands that
//! carry it are obeyed.

use crate::{Backend, DriveConfig, Verdict};
use vs_geometry::{Pose2, Twist};
use vs_ipc_types::{
    DriveFault, DriveState, MessageHeader, PoseMsg, RearmRequest, ServoCycleRequest, StageStamps,
    VelocityCommand,
};

/// Commands refused, by reason, for the drive state and the logs.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Refused {
    /// Issued longer ago than the deadline.
    pub stale: u64,
    /// Without this run's session token.
    pub foreign: u64,
    /// With a `holding` byte that is not a bool.
    pub malformed: u64,
}

/// Logs the first of a kind and then every `EVERY`th, so a flood stays readable.
fn log_every(count: u64) -> bool {
    const EVERY: u64 = 200;
    count == 1 || count.is_multiple_of(EVERY)
}

fn pose_msg(p: &Pose2) -> PoseMsg {
    PoseMsg {
        x_m: p.x_m,
        y_m: p.y_m,
        theta_rad: p.theta_rad,
    }
}

/// The drive process's state between wake-ups.
pub struct DriveNode {
    drive: Backend,
    cfg: DriveConfig,
    session_token: u64,
    header: MessageHeader,
    /// The stamps of the first command applied from the newest frame.
    frame_stamps: StageStamps,
    refused: Refused,
    steps: u64,
    last_step_ns: u64,
    deadline_misses: u64,
}

impl DriveNode {
    /// The configured backend at `initial`, at rest; `now_ns` starts the integration.
    /// From here on the backend exists: every way out ends in [`DriveNode::stop_now`]
    /// or, on a panic, in the serial and ROS 2 backends' `Drop`. A ROS 2 base that
    /// cannot join the graph is the error.
    pub fn new(
        cfg: DriveConfig,
        initial: Pose2,
        session_token: u64,
        now_ns: u64,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            drive: Backend::new(&cfg, initial)?,
            cfg,
            session_token,
            header: MessageHeader::new(0),
            frame_stamps: StageStamps::default(),
            refused: Refused::default(),
            steps: 0,
            last_step_ns: now_ns,
            deadline_misses: 0,
        })
    }

    /// The backend.
    pub fn backend(&self) -> &Backend {
        &self.drive
    }

    /// Commands refused so far.
    pub fn refused(&self) -> Refused {
        self.refused
    }

    /// The drive state to publish now (stamped `now_ns`); the sequence number advances.
    pub fn next_state(&mut self, now_ns: u64) -> DriveState {
        let d = &self.drive;
        let state = DriveState {
            header: self.header,
            frame_stamps: self.frame_stamps,
            true_pose: pose_msg(&d.true_pose()),
            odometry: pose_msg(&d.odometry()),
            commanded_v_m_s: d.command().v_m_s,
            commanded_omega_rad_s: d.command().omega_rad_s,
            applied_v_m_s: d.applied().v_m_s,
            applied_omega_rad_s: d.applied().omega_rad_s,
            fault: d.fault().into(),
            published_ns: now_ns,
            stale_commands_refused: self.refused.stale,
            foreign_commands_refused: self.refused.foreign,
            malformed_commands_refused: self.refused.malformed,
        };
        self.header.sequence += 1;
        state
    }

    /// One velocity command, received at `now_ns`: obeyed, or refused and counted
    /// (foreign, malformed, stale). The newest command wins.
    pub fn on_command(&mut self, cmd: &VelocityCommand, now_ns: u64) {
        if self.session_token != 0 && cmd.session_token != self.session_token {
            self.refused.foreign += 1;
            if log_every(self.refused.foreign) {
                tracing::error!(refused = self.refused.foreign, "REFUSED: a velocity command without this run's session token; another vs-control holds the command service");
            }
            return;
        }
        let issued = cmd.header.stamps.control_out_ns;
        let verdict = match cmd.holding.get() {
            Some(true) => self.drive.on_hold(issued, now_ns),
            Some(false) => {
                self.drive
                    .on_command(Twist::new(cmd.v_m_s, cmd.omega_rad_s), issued, now_ns)
            }
            None => {
                self.refused.malformed += 1;
                if log_every(self.refused.malformed) {
                    tracing::error!(
                        refused = self.refused.malformed,
                        holding = cmd.holding.raw(),
                        "refused a velocity command whose `holding` is not a bool"
                    );
                }
                return;
            }
        };
        if verdict == Verdict::Stale {
            self.refused.stale += 1;
            if log_every(self.refused.stale) {
                tracing::warn!(
                    refused = self.refused.stale,
                    age_ms = now_ns.saturating_sub(issued) as f64 * 1e-6,
                    deadline_ms = self.cfg.deadline_ms,
                    "refused a velocity command issued longer ago than the deadline"
                );
            }
            return;
        }
        self.header.stamps = cmd.header.stamps;
        self.header.stamps.drive_applied_ns = now_ns;
        if self.header.stamps.capture_ns != self.frame_stamps.capture_ns {
            self.frame_stamps = self.header.stamps;
        }
    }

    /// No command within the deadline: the gate has stopped the robot; logged now
    /// and then.
    pub fn on_deadline_missed(&mut self) {
        self.deadline_misses += 1;
        if self.deadline_misses == 1 || self.deadline_misses.is_multiple_of(50) {
            tracing::warn!(
                deadline_ms = self.cfg.deadline_ms,
                misses = self.deadline_misses,
                "no command within the deadline: stopped"
            );
        }
    }

    /// A request to start a new servoing cycle (`vservo soak`): obeyed only if it is
    /// this run's and from now.
    pub fn on_cycle_request(&mut self, r: &ServoCycleRequest, now_ns: u64) {
        if !r.is_current(now_ns, self.session_token) {
            tracing::warn!("ignored a servo-cycle request that is not this run's or not from now");
            return;
        }
        let p = r.initial_pose;
        let pose = Pose2::new(p.x_m, p.y_m, p.theta_rad);
        match self.drive.start_cycle(pose) {
            Ok(()) => tracing::info!(cycle = r.cycle, ?pose, "new servoing cycle: placed at rest"),
            Err(why) => tracing::warn!(why, "servo-cycle request refused"),
        }
    }

    /// A re-arm request (`vservo rearm`): obeyed only if it is from now and, when the
    /// drive has a session token, carries it.
    pub fn on_rearm_request(&mut self, r: &RearmRequest, now_ns: u64) {
        if self.session_token != 0 && r.session_token != self.session_token {
            tracing::warn!(
                "ignored a re-arm request without this run's session token (vservo rearm --token-file)"
            );
            return;
        }
        let sent = r.header.stamps.control_out_ns;
        let age_ns = now_ns.saturating_sub(sent);
        let max_age_ns = (self.cfg.deadline_ms * 1_000_000).max(1_000_000_000);
        if sent > now_ns || age_ns > max_age_ns {
            tracing::warn!(
                age_ms = age_ns as f64 * 1e-6,
                "ignored a re-arm request that is not from now"
            );
            return;
        }
        match self.drive.rearm() {
            Ok(()) => tracing::warn!("re-armed by request: commands move the robot again"),
            Err(why) => tracing::warn!(?why, "re-arm refused"),
        }
    }

    /// One integration step at `now_ns` (`period_s` the nominal period); whether the
    /// state is due for publishing: every `publish_every` steps, and at once on a
    /// change of fault (a stop).
    ///
    /// `now_ns` is the time the gate judges the command's age at: the caller takes it
    /// after receiving, not at the wake-up, so that a freeze between the two (SIGSTOP,
    /// a stall) cannot let a command that was fresh at the wake-up reach the board
    /// afterwards (seen once in six runs of the freeze test in `tests/integration/safety.rs`:
    /// one non-zero wheel command after a 1 s freeze).
    pub fn step(&mut self, now_ns: u64, period_s: f64) -> bool {
        // The elapsed time, not the nominal period: a late wake-up must not slow the
        // simulated base. Bounded, so a stalled process does not teleport it.
        let dt_s = ((now_ns.saturating_sub(self.last_step_ns)) as f64 * 1e-9).min(5.0 * period_s);
        self.last_step_ns = now_ns;
        let fault_before = self.drive.fault();
        self.drive.step(dt_s, now_ns);
        self.steps += 1;
        let fault = self.drive.fault();
        if fault != fault_before {
            log_fault_change(fault_before, fault);
        }
        self.steps.is_multiple_of(self.cfg.publish_every) || fault != fault_before
    }

    /// Zero to the motors now: every way out of the process calls this.
    pub fn stop_now(&mut self) {
        self.drive.stop_now();
    }

    /// The counts at exit, in the log.
    pub fn log_counts(&self) {
        if let Backend::Serial(base) = &self.drive {
            tracing::info!(counters = ?base.counters(), "serial link");
        }
        tracing::info!(
            refused_stale = self.refused.stale,
            refused_foreign = self.refused.foreign,
            refused_malformed = self.refused.malformed,
            "commands refused"
        );
    }
}

fn log_fault_change(before: DriveFault, fault: DriveFault) {
    match fault {
        f if f.latches() => tracing::error!(fault = ?f, "motor board fault: stopped"),
        DriveFault::AwaitingRearm => {
            tracing::error!(was = ?before, "the board fault cleared; the drive stays stopped until re-armed (`vservo rearm`)")
        }
        DriveFault::LinkDown => {
            tracing::warn!("the base is silent (no valid board status, or no odometry): stopped")
        }
        _ if before.blocks_commands() => {
            tracing::warn!(?fault, was = ?before, "the motor board is ready again")
        }
        _ => {}
    }
}

/// Which process publishes the velocity commands: logged when the first appears, and
/// warned about when a different one takes over (iceoryx2's publisher id, or any id).
#[derive(Debug)]
pub struct PublisherWatch<P>(Option<P>);

impl<P> Default for PublisherWatch<P> {
    fn default() -> Self {
        Self(None)
    }
}

impl<P: PartialEq + std::fmt::Debug + Copy> PublisherWatch<P> {
    /// A command from `publisher`.
    pub fn note(&mut self, publisher: P) {
        if self.0 == Some(publisher) {
            return;
        }
        if self.0.is_some() {
            tracing::warn!(
                ?publisher,
                "a different process now publishes velocity commands"
            );
        } else {
            tracing::info!(?publisher, "velocity commands from a publisher");
        }
        self.0 = Some(publisher);
    }
}
