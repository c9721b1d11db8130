//! What every drive backend does with commands before they reach the motors: the
//! deadline, NaN rejection, holds, the hard velocity and acceleration limits, and the
//! motor board's faults, which latch until a re-arm.
//!
//! Time is the command's *issue* time (`control_out_ns`, stamped by control on the
//! shared `CLOCK_MONOTONIC`), not its arrival: a command that waited in a queue while
//! the drive was frozen is as old as it is, and one older than the deadline is refused.

use vs_geometry::Actuator;
use vs_geometry::{LimitsConfig, Twist};
use vs_ipc_types::DriveFault;

/// What the gate did with a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Accepted: it is what the motors execute until the next one (or the deadline).
    Accepted,
    /// Issued longer ago than the deadline, or stamped later than now: ignored.
    Stale,
    /// A NaN or infinite component: the robot stops.
    NonFinite,
}

/// Why a re-arm was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RearmRefused {
    /// The board still reports this fault.
    FaultActive(DriveFault),
    /// There is nothing to re-arm.
    NotLatched,
}

/// Commands in, the velocity the motors may apply out.
#[derive(Debug, Clone)]
pub struct CommandGate {
    actuator: Actuator,
    deadline_ns: u64,
    command: Twist,
    /// Issue time of the command in force.
    issued_ns: Option<u64>,
    rejected_non_finite: bool,
    /// What the motor board reports now (a fault flag, or its silence).
    board: Option<DriveFault>,
    /// A latching board fault happened; cleared only by [`CommandGate::rearm`].
    awaiting_rearm: bool,
    applied: Twist,
    fault: DriveFault,
}

impl CommandGate {
    /// At rest, stopping when the command in force was issued more than `deadline_ns`
    /// ago.
    pub fn new(limits: LimitsConfig, deadline_ns: u64) -> Self {
        Self {
            actuator: Actuator::new(limits),
            deadline_ns,
            command: Twist::ZERO,
            issued_ns: None,
            rejected_non_finite: false,
            board: None,
            awaiting_rearm: false,
            applied: Twist::ZERO,
            fault: DriveFault::CommandTimeout,
        }
    }

    fn is_fresh(&self, issued_ns: u64, now_ns: u64) -> bool {
        issued_ns <= now_ns && now_ns - issued_ns <= self.deadline_ns
    }

    /// A command issued at `issued_ns` arrived at `now_ns`. One issued longer ago than
    /// the deadline, or later than now, is ignored ([`Verdict::Stale`]); one with a
    /// NaN or infinite component stops the robot and sets
    /// [`DriveFault::NonFiniteCommand`] until the next valid command.
    pub fn on_command(&mut self, cmd: Twist, issued_ns: u64, now_ns: u64) -> Verdict {
        if !cmd.is_finite() {
            self.command = Twist::ZERO;
            self.issued_ns = None;
            self.rejected_non_finite = true;
            self.actuator.stop();
            return Verdict::NonFinite;
        }
        if !self.is_fresh(issued_ns, now_ns) {
            return Verdict::Stale;
        }
        self.command = cmd;
        self.issued_ns = Some(issued_ns);
        self.rejected_non_finite = false;
        Verdict::Accepted
    }

    /// A command flagged as holding (the controller has stale or invalid input): stop
    /// now, without the acceleration ramp, whatever its age (braking is always safe).
    /// A fresh one counts as a command for the deadline.
    pub fn on_hold(&mut self, issued_ns: u64, now_ns: u64) -> Verdict {
        self.command = Twist::ZERO;
        self.actuator.stop();
        if !self.is_fresh(issued_ns, now_ns) {
            self.issued_ns = None;
            return Verdict::Stale;
        }
        self.issued_ns = Some(issued_ns);
        self.rejected_non_finite = false;
        Verdict::Accepted
    }

    /// What the motor board reports: `None` when all is well, else the fault
    /// ([`DriveFault::MotorFault`], [`DriveFault::EmergencyStop`],
    /// [`DriveFault::OverCurrent`], which latch; [`DriveFault::LinkDown`], which does
    /// not: the host knows why it stopped, and nothing on the robot changed).
    pub fn set_board_fault(&mut self, fault: Option<DriveFault>) {
        if fault.is_some_and(DriveFault::latches) {
            self.awaiting_rearm = true;
        }
        if fault.is_some() {
            self.actuator.stop();
        }
        self.board = fault;
    }

    /// Re-arms after a latched board fault has cleared. The command in force is
    /// dropped: the motors move again only on a command issued after this.
    pub fn rearm(&mut self) -> Result<(), RearmRefused> {
        if let Some(f) = self.board {
            return Err(RearmRefused::FaultActive(f));
        }
        if !self.awaiting_rearm {
            return Err(RearmRefused::NotLatched);
        }
        self.awaiting_rearm = false;
        self.command = Twist::ZERO;
        self.issued_ns = None;
        self.actuator.stop();
        Ok(())
    }

    /// The velocity to apply for the next `dt_s`, at time `now_ns`: the command within
    /// the limits, or zero (braking at once) when it is stale, a fault is set, or a
    /// board fault awaits its re-arm.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let fresh = self.issued_ns.is_some_and(|t| self.is_fresh(t, now_ns));
        self.fault = if let Some(board) = self.board {
            board
        } else if self.awaiting_rearm {
            DriveFault::AwaitingRearm
        } else if self.rejected_non_finite {
            DriveFault::NonFiniteCommand
        } else if !fresh {
            DriveFault::CommandTimeout
        } else {
            DriveFault::None
        };
        self.applied = if self.fault == DriveFault::None {
            self.actuator.step(self.command, dt_s)
        } else {
            self.actuator.stop();
            Twist::ZERO
        };
        self.applied
    }

    /// Whether the command in force is still fresh at `now_ns` (the deadline only;
    /// [`CommandGate::step`] also weighs the faults).
    pub fn command_fresh_at(&self, now_ns: u64) -> bool {
        self.issued_ns.is_some_and(|t| self.is_fresh(t, now_ns))
    }

    /// The command last accepted.
    pub fn command(&self) -> Twist {
        self.command
    }

    /// The velocity of the last step.
    pub fn applied(&self) -> Twist {
        self.applied
    }

    /// The fault state, as of the last step.
    pub fn fault(&self) -> DriveFault {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn gate() -> CommandGate {
        CommandGate::new(
            LimitsConfig {
                dead_zone_v_m_s: 0.0,
                dead_zone_omega_rad_s: 0.0,
                ..LimitsConfig::default()
            },
            100 * MS,
        )
    }

    fn run(g: &mut CommandGate, cmd: Twist, from_ms: u64, to_ms: u64) -> Twist {
        let mut last = Twist::ZERO;
        for t in from_ms..to_ms {
            g.on_command(cmd, t * MS, t * MS);
            last = g.step(1e-3, t * MS);
        }
        last
    }

    #[test]
    fn a_command_issued_longer_ago_than_the_deadline_is_refused() {
        let mut g = gate();
        // Queued while the drive was frozen for a second: issued at 0, read at 1 s.
        assert_eq!(
            g.on_command(Twist::new(0.3, 0.0), 0, 1000 * MS),
            Verdict::Stale
        );
        assert_eq!(g.step(1e-3, 1000 * MS), Twist::ZERO);
        assert_eq!(g.fault(), DriveFault::CommandTimeout);
        // Stamped in the future: not from this clock.
        assert_eq!(
            g.on_command(Twist::new(0.3, 0.0), 1001 * MS, 1000 * MS),
            Verdict::Stale
        );
    }

    #[test]
    fn the_deadline_counts_from_the_issue_time_not_the_arrival() {
        let mut g = gate();
        assert!(run(&mut g, Twist::new(0.3, 0.0), 0, 500).v_m_s > 0.0);
        // Issued at 500 ms, read at 590 ms: accepted, but it expires at 600 ms.
        assert_eq!(
            g.on_command(Twist::new(0.3, 0.0), 500 * MS, 590 * MS),
            Verdict::Accepted
        );
        assert!(g.step(1e-3, 599 * MS).v_m_s > 0.0);
        assert_eq!(g.step(1e-3, 601 * MS), Twist::ZERO);
        assert_eq!(g.fault(), DriveFault::CommandTimeout);
    }

    #[test]
    fn after_a_board_fault_clears_nothing_moves_until_a_rearm() {
        for fault in [
            DriveFault::EmergencyStop,
            DriveFault::MotorFault,
            DriveFault::OverCurrent,
        ] {
            let mut g = gate();
            assert!(run(&mut g, Twist::new(0.3, 0.2), 0, 300).v_m_s > 0.0);
            g.set_board_fault(Some(fault));
            assert_eq!(run(&mut g, Twist::new(0.3, 0.2), 300, 400), Twist::ZERO);
            assert_eq!(g.fault(), fault);
            assert_eq!(g.rearm(), Err(RearmRefused::FaultActive(fault)));
            // Released: still stopped, however many fresh commands arrive.
            g.set_board_fault(None);
            assert_eq!(run(&mut g, Twist::new(0.3, 0.2), 400, 900), Twist::ZERO);
            assert_eq!(g.fault(), DriveFault::AwaitingRearm);
            // Re-armed: the command in force is dropped; the next one moves it.
            assert_eq!(g.rearm(), Ok(()));
            assert_eq!(g.step(1e-3, 900 * MS), Twist::ZERO);
            assert!(run(&mut g, Twist::new(0.3, 0.2), 901, 1000).v_m_s > 0.0);
            assert_eq!(g.fault(), DriveFault::None);
            assert_eq!(g.rearm(), Err(RearmRefused::NotLatched));
        }
    }

    #[test]
    fn a_lost_link_stops_the_robot_and_its_return_needs_no_rearm() {
        let mut g = gate();
        assert!(run(&mut g, Twist::new(0.3, 0.0), 0, 300).v_m_s > 0.0);
        g.set_board_fault(Some(DriveFault::LinkDown));
        assert_eq!(run(&mut g, Twist::new(0.3, 0.0), 300, 400), Twist::ZERO);
        assert_eq!(g.fault(), DriveFault::LinkDown);
        g.set_board_fault(None);
        assert!(run(&mut g, Twist::new(0.3, 0.0), 400, 500).v_m_s > 0.0);
    }

    #[test]
    fn a_hold_brakes_at_once_whatever_its_age() {
        let mut g = gate();
        assert!(run(&mut g, Twist::new(0.5, 0.0), 0, 800).v_m_s > 0.4);
        assert_eq!(g.on_hold(0, 800 * MS), Verdict::Stale);
        assert_eq!(g.step(1e-3, 800 * MS), Twist::ZERO);
    }
}
