//! Drive backend `ros2`: any base that takes `geometry_msgs/Twist` or `TwistStamped`
//! on `cmd_vel` and reports `nav_msgs/Odometry` (ros2_control's
//! `diff_drive_controller`, TurtleBot 3 and 4, Clearpath, Gazebo through ros_gz).
//!
//! The same [`CommandGate`] as the other backends decides the command; this backend
//! publishes it at a fixed rate (a base stops on its own command timeout, so
//! silence means stop, and a live publisher never repeats a command past the
//! drive's deadline), takes the pose from odometry, and faults (`LinkDown`) when
//! odometry falls silent. Dropping it publishes zero commands: every way out of the
//! drive process ends with a zero on `cmd_vel`.

pub mod config;

use crate::command_gate::{CommandGate, RearmRefused, Verdict};
use anyhow::Result;
pub use config::Ros2DriveConfig;
use std::time::{Duration, Instant};
use vs_geometry::{LimitsConfig, Pose2, Twist};
use vs_ipc_types::DriveFault;
use vs_ros2::messages::{self as msg, Header, Odometry, TwistStamped};
use vs_ros2::{qos, stamps, Publisher, Ros2Node, Subscription};

/// The command publisher, of the type the base takes.
enum CmdVel {
    Plain(Publisher<msg::Twist>),
    Stamped(Publisher<TwistStamped>, String),
}

impl CmdVel {
    fn send(&self, cmd: Twist) {
        let twist = msg::Twist::unicycle(cmd.v_m_s, cmd.omega_rad_s);
        let sent = match self {
            CmdVel::Plain(p) => p.publish(twist).map_err(|e| format!("{e:?}")),
            CmdVel::Stamped(p, frame) => p
                .publish(TwistStamped {
                    header: Header::new(stamps::ros_now(), frame),
                    twist,
                })
                .map_err(|e| format!("{e:?}")),
        };
        if let Err(e) = sent {
            tracing::warn!(error = %e, "publish cmd_vel");
        }
    }
}

/// Where odometry stands, and when it last spoke.
#[derive(Debug, Clone, Copy)]
struct OdometryTrack {
    /// The first odometry pose, in the base's `odom` frame: the run's start.
    origin: Option<Pose2>,
    /// The pose in the pipeline's world frame.
    pose: Pose2,
    /// When the last odometry arrived, ns of the monotonic clock.
    last_ns: Option<u64>,
    /// A non-finite pose was reported since the last valid one.
    non_finite_reported: bool,
    /// The drive said that odometry is silent, and has not heard it since.
    silence_reported: bool,
}

/// The ROS 2 drive.
pub struct Ros2Base {
    // The writer and reader drop before the node, whose participant owns them.
    cmd_vel: CmdVel,
    odom: Subscription<Odometry>,
    gate: CommandGate,
    cfg: Ros2DriveConfig,
    /// The pipeline's start pose: odometry's origin maps onto it.
    initial: Pose2,
    track: OdometryTrack,
    /// When the drive started, ns: odometry has until the timeout to speak first.
    started_ns: Option<u64>,
    next_publish_ns: u64,
    period_ns: u64,
    /// Held, not read: the participant lives as long as the base.
    _node: Ros2Node,
}

impl Ros2Base {
    /// Joins the graph and starts the pose at `initial`.
    pub fn new(
        cfg: Ros2DriveConfig,
        limits: LimitsConfig,
        initial: Pose2,
        deadline_ns: u64,
    ) -> Result<Self> {
        // As the serial base: the dead zone models simulated motors only, and control
        // already compensates for it.
        let limits = LimitsConfig {
            dead_zone_v_m_s: 0.0,
            dead_zone_omega_rad_s: 0.0,
            ..limits
        };
        let mut node = Ros2Node::open(&cfg.participant(), &cfg.namespace, &cfg.node_name)?;
        let q = qos::reliable(cfg.qos_depth);
        let cmd_vel = if cfg.stamped {
            CmdVel::Stamped(
                node.publisher(&cfg.cmd_vel_topic, q.clone())?,
                cfg.frame_id.clone(),
            )
        } else {
            CmdVel::Plain(node.publisher(&cfg.cmd_vel_topic, q.clone())?)
        };
        let odom = node.subscription(&cfg.odom_topic, q)?;
        tracing::info!(cmd_vel = %cfg.cmd_vel_topic, stamped = cfg.stamped, odom = %cfg.odom_topic, rate_hz = cfg.publish_rate_hz, "ROS 2 drive ready");
        Ok(Self {
            gate: CommandGate::new(limits, deadline_ns),
            cmd_vel,
            odom,
            period_ns: (1e9 / cfg.publish_rate_hz) as u64,
            cfg,
            initial,
            track: OdometryTrack {
                origin: None,
                pose: initial,
                last_ns: None,
                non_finite_reported: false,
                silence_reported: false,
            },
            started_ns: None,
            next_publish_ns: 0,
            _node: node,
        })
    }

    /// A command issued at `issued_ns` arrived at `now_ns`.
    pub fn on_command(&mut self, cmd: Twist, issued_ns: u64, now_ns: u64) -> Verdict {
        self.gate.on_command(cmd, issued_ns, now_ns)
    }

    /// A holding command arrived.
    pub fn on_hold(&mut self, issued_ns: u64, now_ns: u64) -> Verdict {
        self.gate.on_hold(issued_ns, now_ns)
    }

    /// Re-arms after a latched fault.
    pub fn rearm(&mut self) -> Result<(), RearmRefused> {
        self.gate.rearm()
    }

    /// Brakes now and publishes zero commands, three 20 ms apart so that a reliable
    /// writer has sent them before the process goes (the publisher has no flush).
    pub fn stop_now(&mut self) {
        self.gate.on_hold(0, 0);
        self.gate.step(0.0, u64::MAX);
        for i in 0..3 {
            if i > 0 {
                std::thread::sleep(Duration::from_millis(20));
            }
            self.cmd_vel.send(Twist::ZERO);
        }
    }

    /// Takes in odometry, then publishes the gated command when one is due.
    pub fn step(&mut self, dt_s: f64, now_ns: u64) -> Twist {
        let entered = Instant::now();
        let started = *self.started_ns.get_or_insert(now_ns);
        self.take_odometry(now_ns);
        let heard_ns = self.track.last_ns.unwrap_or(started);
        let silent = now_ns.saturating_sub(heard_ns) > self.cfg.odom_timeout_ms * 1_000_000;
        let not_yet = self.track.last_ns.is_none();
        if silent && !self.track.silence_reported {
            self.track.silence_reported = true;
            tracing::error!(topic = %self.cfg.odom_topic, timeout_ms = self.cfg.odom_timeout_ms, heard_before = !not_yet, "no valid nav_msgs/Odometry within the timeout: the base is stopped and control holds (is the base up, on this topic and type?)");
        }
        self.gate
            .set_board_fault((silent || not_yet).then_some(DriveFault::LinkDown));
        let applied = self.gate.step(dt_s, now_ns);
        if now_ns >= self.next_publish_ns {
            // On the fixed schedule; a whole period behind (a late start), from now.
            self.next_publish_ns += self.period_ns;
            if self.next_publish_ns <= now_ns {
                self.next_publish_ns = now_ns + self.period_ns;
            }
            // Judged again on the time this step has taken, as the serial drive does.
            let send_ns = now_ns.saturating_add(entered.elapsed().as_nanos() as u64);
            let fresh = applied == Twist::ZERO || self.gate.command_fresh_at(send_ns);
            self.cmd_vel.send(if fresh { applied } else { Twist::ZERO });
        }
        applied
    }

    fn take_odometry(&mut self, now_ns: u64) {
        loop {
            match self.odom.take() {
                Ok(Some((o, _info))) => {
                    let p = &o.pose.pose;
                    let yaw = p.orientation.yaw_rad();
                    let in_odom = Pose2::new(p.position.x, p.position.y, yaw);
                    if !(in_odom.x_m.is_finite()
                        && in_odom.y_m.is_finite()
                        && in_odom.theta_rad.is_finite())
                    {
                        if !self.track.non_finite_reported {
                            self.track.non_finite_reported = true;
                            tracing::error!(topic = %self.cfg.odom_topic, x = in_odom.x_m, y = in_odom.y_m, yaw = in_odom.theta_rad, "odometry with a non-finite pose (NaN or infinity): ignored, as if odometry were silent");
                        }
                        continue;
                    }
                    let origin = *self.track.origin.get_or_insert(in_odom);
                    self.track.pose = self.initial.compose(&origin.relative(&in_odom));
                    self.track.last_ns = Some(now_ns);
                    if self.track.silence_reported || self.track.non_finite_reported {
                        tracing::info!(topic = %self.cfg.odom_topic, "valid odometry again");
                    }
                    self.track.silence_reported = false;
                    self.track.non_finite_reported = false;
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(topic = %self.cfg.odom_topic, error = ?e, "odometry that does not decode");
                    break;
                }
            }
        }
    }

    /// The pose from odometry, in the pipeline's world frame.
    pub fn odometry(&self) -> Pose2 {
        self.track.pose
    }

    /// The command last accepted.
    pub fn command(&self) -> Twist {
        self.gate.command()
    }

    /// The velocity published last.
    pub fn applied(&self) -> Twist {
        self.gate.applied()
    }

    /// The fault state (`LinkDown` while odometry is silent).
    pub fn fault(&self) -> DriveFault {
        self.gate.fault()
    }
}

impl Drop for Ros2Base {
    fn drop(&mut self) {
        self.stop_now();
    }
}
