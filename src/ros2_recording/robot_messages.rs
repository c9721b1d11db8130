//! The run in the standard messages a ROS 2 user's tools show: the frames, the
//! commands as a base takes them, the odometry, `/tf` and the path.

use vs_ipc_types::{DriveState, PoseMsg, VelocityCommand};
use vs_ros2::messages::{
    CompressedImage, Header, Odometry, Path, Point, Pose, PoseStamped, PoseWithCovariance,
    Quaternion, TfMessage, Time, Transform, TransformStamped, Twist, TwistStamped,
    TwistWithCovariance, Vector3,
};

/// The camera's frame.
pub const CAMERA_FRAME: &str = "camera";
/// The base's frame.
pub const BASE_FRAME: &str = "base_link";
/// The odometry's frame.
pub const ODOM_FRAME: &str = "odom";

/// Poses of the path at least this far apart in time, ns.
pub const PATH_POSE_SPACING_NS: u64 = 100_000_000;

/// How often the path is written, ns of log time (and once more at the end).
pub const PATH_PERIOD_NS: u64 = 1_000_000_000;

fn pose(p: &PoseMsg) -> Pose {
    Pose {
        position: Point {
            x: p.x_m,
            y: p.y_m,
            z: 0.0,
        },
        orientation: Quaternion::from_yaw(p.theta_rad),
    }
}

/// A frame already encoded as `format` (`jpeg` or `png`), stamped at its capture.
pub fn compressed_image(data: Vec<u8>, format: &str, capture_ns: u64) -> CompressedImage {
    CompressedImage {
        header: Header::new(Time::from_ns(capture_ns), CAMERA_FRAME),
        format: format.to_owned(),
        data,
    }
}

/// A command as `/cmd_vel` carries it, stamped when control issued it.
pub fn cmd_vel(c: &VelocityCommand) -> TwistStamped {
    TwistStamped {
        header: Header::new(Time::from_ns(c.header.stamps.control_out_ns), BASE_FRAME),
        twist: Twist::unicycle(c.v_m_s, c.omega_rad_s),
    }
}

/// The drive state's odometry and applied velocity, stamped when it was published.
pub fn odometry(s: &DriveState) -> Odometry {
    Odometry {
        header: Header::new(Time::from_ns(s.published_ns), ODOM_FRAME),
        child_frame_id: BASE_FRAME.to_owned(),
        pose: PoseWithCovariance {
            pose: pose(&s.odometry),
            ..PoseWithCovariance::default()
        },
        twist: TwistWithCovariance {
            twist: Twist::unicycle(s.applied_v_m_s, s.applied_omega_rad_s),
            ..TwistWithCovariance::default()
        },
    }
}

/// `odom` -> `base_link` from the drive state's odometry.
pub fn transform(s: &DriveState) -> TfMessage {
    let p = pose(&s.odometry);
    TfMessage {
        transforms: vec![TransformStamped {
            header: Header::new(Time::from_ns(s.published_ns), ODOM_FRAME),
            child_frame_id: BASE_FRAME.to_owned(),
            transform: Transform {
                translation: Vector3 {
                    x: p.position.x,
                    y: p.position.y,
                    z: 0.0,
                },
                rotation: p.orientation,
            },
        }],
    }
}

/// The path so far: a pose every [`PATH_POSE_SPACING_NS`], written every
/// [`PATH_PERIOD_NS`] of log time and at the end (Foxglove and RViz show the newest
/// `Path`).
#[derive(Default)]
pub struct PathSoFar {
    poses: Vec<PoseStamped>,
    last_pose_ns: Option<u64>,
    last_written_ns: Option<u64>,
    /// The newest state, to end the path on.
    newest: Option<PoseStamped>,
}

impl PathSoFar {
    /// Takes a drive state logged at `log_time_ns`; returns the path when it is due.
    pub fn add(&mut self, s: &DriveState, log_time_ns: u64) -> Option<Path> {
        let stamped = PoseStamped {
            header: Header::new(Time::from_ns(s.published_ns), ODOM_FRAME),
            pose: pose(&s.odometry),
        };
        let due_pose = self
            .last_pose_ns
            .is_none_or(|t| s.published_ns >= t.saturating_add(PATH_POSE_SPACING_NS));
        if due_pose {
            self.poses.push(stamped.clone());
            self.last_pose_ns = Some(s.published_ns);
        }
        self.newest = Some(stamped);
        let due = self
            .last_written_ns
            .is_none_or(|t| log_time_ns >= t.saturating_add(PATH_PERIOD_NS));
        if !due {
            return None;
        }
        self.last_written_ns = Some(log_time_ns);
        Some(self.path(false))
    }

    /// The whole path, ending on the newest pose, if any state came.
    pub fn finish(&mut self) -> Option<Path> {
        self.newest.as_ref()?;
        Some(self.path(true))
    }

    fn path(&self, to_newest: bool) -> Path {
        let mut poses = self.poses.clone();
        if let Some(n) = self.newest.as_ref().filter(|_| to_newest) {
            if poses.last() != Some(n) {
                poses.push(n.clone());
            }
        }
        Path {
            header: poses
                .last()
                .map_or_else(Header::default, |p| p.header.clone()),
            poses,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(t_ns: u64, x_m: f64) -> DriveState {
        DriveState {
            published_ns: t_ns,
            odometry: PoseMsg {
                x_m,
                y_m: 0.0,
                theta_rad: 0.0,
            },
            ..DriveState::default()
        }
    }

    #[test]
    fn the_path_keeps_a_pose_per_spacing_is_written_per_period_and_ends_on_the_newest() {
        let mut path = PathSoFar::default();
        let mut written = vec![];
        // 50 Hz for 3 s.
        for k in 0..150u64 {
            let t = 1_000_000_000 + k * 20_000_000;
            if let Some(p) = path.add(&state(t, k as f64), t) {
                written.push(p);
            }
        }
        assert_eq!(written.len(), 3, "at 0, 1 and 2 s");
        let last = path.finish().unwrap();
        assert_eq!(last.poses.len(), 31, "every 0.1 s for 3 s, then the newest");
        assert_eq!(last.poses.last().unwrap().pose.position.x, 149.0);
        assert_eq!(last.header.frame_id, ODOM_FRAME);
        assert!(PathSoFar::default().finish().is_none());
    }
}
