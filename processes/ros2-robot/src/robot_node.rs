//! The simulated robot on the ROS 2 graph: `cmd_vel` in; `odom`, the camera's image
//! and `camera_info` out, each at its own rate, from one loop at the physics rate.
//!
//! Odometry is reported as a real base reports it: in an `odom` frame whose origin is
//! where the base started, so the drive's mapping of odometry onto the pipeline's
//! world frame is exercised as on a real robot.

use crate::base::SimBase;
use crate::camera_out::{RenderedImage, SimRobotCamera};
use crate::config::{ImageOut, Ros2RobotConfig};
use anyhow::Result;
use vs_deployment::SceneConfig;
use vs_geometry::{Pose2, Twist};
use vs_ros2::messages::{
    self as msg, CameraInfo, CompressedImage, Header, Image, Odometry, Point, Quaternion,
    TwistStamped,
};
use vs_ros2::{qos, stamps, Publisher, Ros2Node, Subscription};

enum CmdVelIn {
    Plain(Subscription<msg::Twist>),
    Stamped(Subscription<TwistStamped>),
}

impl CmdVelIn {
    /// The newest command since the last call.
    fn newest(&self) -> Option<Twist> {
        let mut last = None;
        loop {
            let taken = match self {
                CmdVelIn::Plain(s) => s.take().map(|m| m.map(|(t, _)| t)),
                CmdVelIn::Stamped(s) => s.take().map(|m| m.map(|(t, _)| t.twist)),
            };
            match taken {
                Ok(Some(t)) => last = Some(Twist::new(t.linear.x, t.angular.z)),
                Ok(None) => return last,
                Err(e) => {
                    tracing::warn!(error = ?e, "cmd_vel that does not decode");
                    return last;
                }
            }
        }
    }
}

enum ImagesOut {
    Raw(Publisher<Image>),
    Compressed(Publisher<CompressedImage>),
}

/// A rate divider: due every `period_ns`, never bursting after a late loop.
#[derive(Debug, Clone, Copy)]
struct Every {
    period_ns: u64,
    next_ns: u64,
}

impl Every {
    fn hz(rate_hz: f64) -> Self {
        Self {
            period_ns: (1e9 / rate_hz) as u64,
            next_ns: 0,
        }
    }

    fn due(&mut self, now_ns: u64) -> bool {
        if now_ns < self.next_ns {
            return false;
        }
        self.next_ns = (self.next_ns + self.period_ns).max(now_ns);
        true
    }
}

/// The robot and its ROS 2 ports.
pub struct Ros2Robot {
    // The readers and writers drop before the node, whose participant owns them.
    cmd_vel: CmdVelIn,
    odom: Publisher<Odometry>,
    images: ImagesOut,
    info: Publisher<CameraInfo>,
    base: SimBase,
    camera: SimRobotCamera,
    start: Pose2,
    odom_every: Every,
    camera_every: Every,
    last_ns: Option<u64>,
    /// Frames published.
    pub frames: u64,
    /// Odometry messages published.
    pub odometry: u64,
    _node: Ros2Node,
}

impl Ros2Robot {
    /// The robot at `start`, on the graph.
    pub fn new(cfg: &Ros2RobotConfig, scene: &SceneConfig, start: Pose2) -> Result<Self> {
        let camera = SimRobotCamera::new(scene, cfg)?;
        let mut node = Ros2Node::open(&cfg.participant(), &cfg.namespace, &cfg.node_name)?;
        let reliable = qos::reliable(10);
        let sensor = qos::sensor_data(2);
        let cmd_vel = if cfg.stamped {
            CmdVelIn::Stamped(node.subscription(&cfg.cmd_vel_topic, reliable.clone())?)
        } else {
            CmdVelIn::Plain(node.subscription(&cfg.cmd_vel_topic, reliable.clone())?)
        };
        let image_topic = cfg.published_image_topic();
        let images = match cfg.image_out {
            ImageOut::Rgb8 | ImageOut::Mono8 => {
                ImagesOut::Raw(node.publisher(&image_topic, sensor.clone())?)
            }
            ImageOut::Png | ImageOut::Jpeg => {
                ImagesOut::Compressed(node.publisher(&image_topic, sensor.clone())?)
            }
        };
        tracing::info!(cmd_vel = %cfg.cmd_vel_topic, stamped = cfg.stamped, odom = %cfg.odom_topic, image = %image_topic, image_out = ?cfg.image_out, camera_info = %cfg.camera_info_topic, ?start, "simulated ROS 2 robot ready");
        Ok(Self {
            cmd_vel,
            odom: node.publisher(&cfg.odom_topic, reliable)?,
            images,
            info: node.publisher(&cfg.camera_info_topic, sensor)?,
            base: SimBase::new(start, cfg.limits, cfg.cmd_timeout_ms),
            camera,
            start,
            odom_every: Every::hz(cfg.odom_rate_hz),
            camera_every: Every::hz(cfg.camera_rate_hz),
            last_ns: None,
            frames: 0,
            odometry: 0,
            _node: node,
        })
    }

    /// One loop at `now_ns` (monotonic): the newest command, a physics step, and
    /// odometry and a frame when they are due.
    pub fn tick(&mut self, now_ns: u64) -> Result<()> {
        if let Some(cmd) = self.cmd_vel.newest() {
            self.base.command(cmd, now_ns);
        }
        let dt_s = self
            .last_ns
            .map_or(0.0, |t| now_ns.saturating_sub(t) as f64 * 1e-9);
        self.last_ns = Some(now_ns);
        let velocity = self.base.step(dt_s, now_ns);
        let pose = self.base.pose();
        if self.odom_every.due(now_ns) {
            self.publish_odometry(&pose, velocity);
        }
        if self.camera_every.due(now_ns) {
            let header = Header::new(stamps::ros_now(), "camera_optical_frame");
            let frame = self.camera.render(&pose, &header)?;
            let sent = match (&self.images, frame) {
                (ImagesOut::Raw(p), RenderedImage::Raw(m)) => {
                    p.publish(m).map_err(|e| format!("{e:?}"))
                }
                (ImagesOut::Compressed(p), RenderedImage::Compressed(m)) => {
                    p.publish(m).map_err(|e| format!("{e:?}"))
                }
                _ => Err("the rendered image is not of the publisher's type".into()),
            };
            if let Err(e) = sent {
                tracing::warn!(error = %e, "publish image");
            }
            if let Err(e) = self.info.publish(self.camera.info(&header)) {
                tracing::warn!(error = ?e, "publish camera_info");
            }
            self.frames += 1;
        }
        Ok(())
    }

    fn publish_odometry(&mut self, pose: &Pose2, velocity: Twist) {
        let in_odom = self.start.relative(pose);
        let mut o = Odometry {
            header: Header::new(stamps::ros_now(), "odom"),
            child_frame_id: "base_link".into(),
            ..Default::default()
        };
        o.pose.pose.position = Point {
            x: in_odom.x_m,
            y: in_odom.y_m,
            z: 0.0,
        };
        o.pose.pose.orientation = Quaternion::from_yaw(in_odom.theta_rad);
        o.twist.twist = msg::Twist::unicycle(velocity.v_m_s, velocity.omega_rad_s);
        if let Err(e) = self.odom.publish(o) {
            tracing::warn!(error = ?e, "publish odometry");
        }
        self.odometry += 1;
    }

    /// Where the base is, in the pipeline's world frame.
    pub fn pose(&self) -> Pose2 {
        self.base.pose()
    }
}
