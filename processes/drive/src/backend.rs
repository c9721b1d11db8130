//! The drive process's backend, chosen by `[drive] backend`.

use crate::config::{DriveBackend, DriveConfig};
use crate::{DriveSim, RearmRefused, Ros2Base, SerialBase, Verdict};
use vs_geometry::Pose2;
use vs_geometry::Twist;
use vs_ipc_types::DriveFault;

/// A simulated or a real base, behind one interface.
pub enum Backend {
    /// The simulated unicycle.
    Sim(DriveSim),
    /// The serial motor controller.
    Serial(Box<SerialBase>),
    /// A ROS 2 base (`cmd_vel`, `odom`).
    Ros2(Box<Ros2Base>),
}

impl Backend {
    /// The backend `cfg` asks for, starting at `initial` (the simulation's pose, the
    /// serial base's odometry origin).
    /// A ROS 2 base that cannot join the graph is the error.
    pub fn new(cfg: &DriveConfig, initial: Pose2) -> anyhow::Result<Self> {
        let deadline_ns = cfg.deadline_ms * 1_000_000;
        Ok(match (cfg.backend, &cfg.serial) {
            (DriveBackend::Serial, Some(s)) => Backend::Serial(Box::new(SerialBase::new(
                s.clone(),
                cfg.limits,
                initial,
                deadline_ns,
            ))),
            (DriveBackend::Ros2, _) => Backend::Ros2(Box::new(Ros2Base::new(
                cfg.ros2.clone(),
                cfg.limits,
                initial,
                deadline_ns,
            )?)),
            // Validation requires `[drive.serial]` with the serial backend.
            _ => Backend::Sim(DriveSim::new(cfg.limits, initial, deadline_ns)),
        })
    }

    /// A command issued at `issued_ns` arrived at `now_ns`.
    pub fn on_command(&mut self, cmd: Twist, issued_ns: u64, now_ns: u64) -> Verdict {
        match self {
            Backend::Sim(d) => d.on_command(cmd, issued_ns, now_ns),
            Backend::Serial(d) => d.on_command(cmd, issued_ns, now_ns),
            Backend::Ros2(d) => d.on_command(cmd, issued_ns, now_ns),
        }
    }

    /// A holding command arrived: brake now.
    pub fn on_hold(&mut self, issued_ns: u64, now_ns: u64) -> Verdict {
        match self {
            Backend::Sim(d) => d.on_hold(issued_ns, now_ns),
            Backend::Serial(d) => d.on_hold(issued_ns, now_ns),
            Backend::Ros2(d) => d.on_hold(issued_ns, now_ns),
        }
    }

    /// A re-arm request (after a latched board fault).
    pub fn rearm(&mut self) -> Result<(), RearmRefused> {
        match self {
            Backend::Sim(d) => d.rearm(),
            Backend::Serial(d) => d.rearm(),
            Backend::Ros2(d) => d.rearm(),
        }
    }

    /// Brakes now and, on hardware, writes a zero wheel command to the board: the
    /// last thing the drive does on every way out.
    pub fn stop_now(&mut self) {
        match self {
            Backend::Sim(d) => d.stop_now(),
            Backend::Serial(d) => d.stop_now(),
            Backend::Ros2(d) => d.stop_now(),
        }
    }

    /// A new servoing cycle at `pose` (`vservo soak`): the simulated robot is put
    /// there at rest; a real base refuses, since nothing can carry it there.
    pub fn start_cycle(&mut self, pose: Pose2) -> Result<(), &'static str> {
        match self {
            Backend::Sim(d) => {
                d.place_at_rest(pose);
                Ok(())
            }
            Backend::Serial(_) | Backend::Ros2(_) => {
                Err("a real base cannot be placed at a new start")
            }
        }
    }

    /// One step.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        match self {
            Backend::Sim(d) => d.step(dt_s, now_ns),
            Backend::Serial(d) => d.step(dt_s, now_ns),
            Backend::Ros2(d) => d.step(dt_s, now_ns),
        }
    }

    /// The ground-truth pose in simulation; odometry on hardware.
    pub fn true_pose(&self) -> Pose2 {
        match self {
            Backend::Sim(d) => d.pose(),
            Backend::Serial(d) => d.odometry(),
            Backend::Ros2(d) => d.odometry(),
        }
    }

    /// The pose from odometry (exact in simulation).
    pub fn odometry(&self) -> Pose2 {
        self.true_pose()
    }

    /// The command last accepted.
    pub fn command(&self) -> Twist {
        match self {
            Backend::Sim(d) => d.command(),
            Backend::Serial(d) => d.command(),
            Backend::Ros2(d) => d.command(),
        }
    }

    /// The velocity of the last step.
    pub fn applied(&self) -> Twist {
        match self {
            Backend::Sim(d) => d.applied(),
            Backend::Serial(d) => d.applied(),
            Backend::Ros2(d) => d.applied(),
        }
    }

    /// The fault state.
    pub fn fault(&self) -> DriveFault {
        match self {
            Backend::Sim(d) => d.fault(),
            Backend::Serial(d) => d.fault(),
            Backend::Ros2(d) => d.fault(),
        }
    }
}
