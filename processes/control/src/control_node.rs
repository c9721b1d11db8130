//! What the control process does with each input, without the ports: the
//! [`Controller`] between vision's measurements and the drive's states, and the
//! velocity command it publishes on every wake-up. `main.rs` receives from iceoryx2 and
//! calls one handler per input; the clock comes in as arguments (`now_ns`, ns of
//! `CLOCK_MONOTONIC`).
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

use crate::{is_flagged, measurement_from_wire_in_view, ControlProcessConfig};
use vs_geometry::PinholeCamera;
use vs_ipc_types::{
    DriveFault, DriveState, EpipoleMeasurement, HoldSource, MessageHeader, ServoCycleRequest,
    VelocityCommand,
};
use vs_laws::{measurement_age_s, ConfigError, ControlConfig, Controller, HoldReason, Strategy};

/// After a new servoing cycle (`vservo soak`), control ignores the measurements of
/// frames captured up to this long after it reset, ns: the drive places the robot
/// within a tick and publishes its state every 10 ms, and the camera renders the pose
/// of the last state. Without it the new controller took the previous cycle's frames,
/// from the goal, for the new start: it skipped step 1 from (1.07, 3.33, 0.70 pi) and
/// step 2 drove the board out of view (`vservo soak --minutes 2 --seed 3`).
pub const CYCLE_FRAME_MARGIN_NS: u64 = 50_000_000;

/// The law `--strategy NAME` selects, with that strategy's defaults.
pub fn strategy_law(name: &str) -> Result<ControlConfig, String> {
    let strategy = match name {
        "three-step" => Strategy::ThreeStep,
        "three-step-paper-gains" => Strategy::ThreeStepPaperGains,
        "baseline" => Strategy::Baseline,
        other => {
            return Err(format!(
                "--strategy must be three-step, three-step-paper-gains or baseline, got {other:?}"
            ))
        }
    };
    Ok(ControlConfig::for_strategy(strategy))
}

/// The control process's state between wake-ups.
pub struct ControlNode {
    controller: Controller,
    cfg: ControlProcessConfig,
    camera: PinholeCamera,
    session_token: u64,
    header: MessageHeader,
    drive_fault: DriveFault,
    /// When the newest drive state was published (0: none yet).
    drive_state_ns: u64,
    /// When the previous command was computed (its `control_out_ns`).
    previous_command_ns: Option<u64>,
    /// Measurements of frames captured before this are of the previous servoing cycle.
    cycle_frames_from_ns: u64,
}

impl ControlNode {
    /// The configured law, before any measurement; `camera` is the scene's camera,
    /// whose `K` vision measures in.
    pub fn new(
        cfg: ControlProcessConfig,
        camera: PinholeCamera,
        session_token: u64,
    ) -> Result<Self, ConfigError> {
        Ok(Self {
            controller: Controller::new(cfg.law)?,
            cfg,
            camera,
            session_token,
            header: MessageHeader::new(0),
            drive_fault: DriveFault::None,
            drive_state_ns: 0,
            previous_command_ns: None,
            cycle_frames_from_ns: 0,
        })
    }

    /// A new servoing cycle (`vservo soak`), received at `now_ns`: the controller
    /// starts over, and the commands' sequence too, as after a restart (`vservo replay`
    /// knows that). Ignored unless it is this run's and from now.
    pub fn on_cycle_request(
        &mut self,
        r: &ServoCycleRequest,
        now_ns: u64,
    ) -> Result<(), ConfigError> {
        if !r.is_current(now_ns, self.session_token) {
            tracing::warn!("ignored a servo-cycle request that is not this run's or not from now");
            return Ok(());
        }
        self.controller = Controller::new(self.cfg.law)?;
        self.cycle_frames_from_ns =
            r.header.stamps.control_out_ns.max(now_ns) + CYCLE_FRAME_MARGIN_NS;
        self.header = MessageHeader::new(0);
        self.previous_command_ns = None;
        tracing::info!(
            cycle = r.cycle,
            "new servoing cycle: the controller starts over"
        );
        Ok(())
    }

    /// One measurement from vision, received at `now_ns`. A frame vision flagged as a
    /// jump ([`is_flagged`]) is skipped: the last good one ages on.
    pub fn on_measurement(&mut self, m: &EpipoleMeasurement, now_ns: u64) {
        if m.header.stamps.capture_ns < self.cycle_frames_from_ns || is_flagged(m) {
            return;
        }
        self.header.stamps = m.header.stamps;
        self.header.stamps.control_in_ns = now_ns;
        match measurement_from_wire_in_view(m, &self.camera) {
            Some(m) => self.controller.on_measurement(m),
            None => self.controller.on_invalid_measurement(),
        }
    }

    /// One state from the drive.
    pub fn on_drive_state(&mut self, state: &DriveState) {
        // A fault code that names no fault is garbage: hold as for a fault.
        let fault = state.fault.get().unwrap_or(DriveFault::MotorFault);
        if fault.blocks_commands() != self.drive_fault.blocks_commands() {
            tracing::warn!(?fault, "drive fault changed");
        }
        self.drive_fault = fault;
        self.drive_state_ns = state.published_ns;
    }

    /// The command of this wake-up, computed at `now_ns` (its `control_out_ns`).
    ///
    /// Any drive fault means the drive is not executing: it stopped, and its actuator
    /// will ramp up from rest. Hold until it reports executing again (a hold is a fresh
    /// command, which clears a command timeout at once), so that the laws' states (the
    /// limiter, `d_hat`) restart from rest with it instead of integrating velocities
    /// the robot never had.
    pub fn command(&mut self, now_ns: u64) -> VelocityCommand {
        let drive_silent = self.drive_state_ns == 0
            || now_ns.saturating_sub(self.drive_state_ns)
                > self.cfg.drive_state_timeout_ms * 1_000_000;
        let (out, source) = if self.drive_fault != DriveFault::None {
            (
                self.controller.hold_for(HoldReason::DriveFault),
                HoldSource::DriveFault,
            )
        } else if drive_silent {
            (
                self.controller.hold_for(HoldReason::DriveSilent),
                HoldSource::DriveSilent,
            )
        } else {
            let out = self.controller.tick_with_measurement_age(
                self.cfg.command_dt_s(self.previous_command_ns, now_ns),
                measurement_age_s(self.header.stamps.capture_ns, now_ns),
            );
            let source = if out.hold.is_some() {
                HoldSource::Controller
            } else {
                HoldSource::None
            };
            (out, source)
        };
        self.previous_command_ns = Some(now_ns);
        self.stamped(
            now_ns,
            out.command.v_m_s,
            out.command.omega_rad_s,
            u32::from(out.phase.step()),
            out.hold.is_some(),
            source,
        )
    }

    /// The last command, whatever ended the loop: zero, flagged as holding.
    pub fn stop_command(&mut self, now_ns: u64) -> VelocityCommand {
        let step = u32::from(self.controller.phase().step());
        self.stamped(now_ns, 0.0, 0.0, step, true, HoldSource::Controller)
    }

    fn stamped(
        &mut self,
        now_ns: u64,
        v_m_s: f64,
        omega_rad_s: f64,
        step: u32,
        holding: bool,
        source: HoldSource,
    ) -> VelocityCommand {
        self.header.stamps.control_out_ns = now_ns;
        let cmd = VelocityCommand {
            header: self.header,
            v_m_s,
            omega_rad_s,
            step,
            holding: holding.into(),
            hold_source: source.into(),
            session_token: self.session_token,
        };
        self.header.sequence += 1;
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_geometry::{epipoles, Pose2};
    use vs_ipc_types::{DriveState, MeasurementStatus};

    const MS: u64 = 1_000_000;

    fn node() -> ControlNode {
        let camera = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480, 0.04).unwrap();
        ControlNode::new(ControlProcessConfig::default(), camera, 7).unwrap()
    }

    fn measured(pose: &Pose2, capture_ns: u64, status: MeasurementStatus) -> EpipoleMeasurement {
        let e = epipoles::by_projection(pose, 0.04).unwrap();
        let mut m = EpipoleMeasurement {
            status: status.into(),
            epipoles_defined: true.into(),
            e_au_m: e.e_au_m,
            e_du_m: e.e_du_m,
            desired_centre_behind: e.desired_centre_behind.into(),
            rotation_defined: true.into(),
            heading_error_rad: pose.heading_error_rad(),
            ..Default::default()
        };
        m.header.stamps.capture_ns = capture_ns;
        m
    }

    fn drive_state(published_ns: u64) -> DriveState {
        DriveState {
            published_ns,
            ..Default::default()
        }
    }

    /// A frame vision flagged as a heading jump neither moves the robot nor stops it:
    /// control acts on the last good frame until that is 0.2 s old, exactly as with no
    /// new frame at all; a frame with no target instead holds at once.
    #[test]
    fn a_flagged_frame_is_skipped_and_the_last_good_one_ages_on() {
        let pose = Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI);
        let t0 = 1_000 * MS;
        let run = |second: MeasurementStatus| {
            let mut n = node();
            n.on_drive_state(&drive_state(t0));
            n.on_measurement(&measured(&pose, t0, MeasurementStatus::Valid), t0);
            let first = n.command(t0 + 5 * MS);
            let mut wild = measured(&pose, t0 + 33 * MS, second);
            wild.heading_error_rad += 1.0;
            n.on_measurement(&wild, t0 + 34 * MS);
            n.on_drive_state(&drive_state(t0 + 35 * MS));
            let after = n.command(t0 + 40 * MS);
            n.on_drive_state(&drive_state(t0 + 205 * MS));
            let stale = n.command(t0 + 210 * MS);
            (first, after, stale)
        };
        let (first, after, stale) = run(MeasurementStatus::Inconsistent);
        assert!(!first.holding.is_true(), "{first:?}");
        assert!(
            !after.holding.is_true(),
            "acting on the good frame: {after:?}"
        );
        assert_eq!(
            after.header.stamps.capture_ns, t0,
            "the good frame's stamps"
        );
        assert!(
            stale.holding.is_true(),
            "the good frame is 0.21 s old: {stale:?}"
        );
        let (_, after, _) = run(MeasurementStatus::NoTarget);
        assert!(
            after.holding.is_true(),
            "no target holds at once: {after:?}"
        );
    }
}
