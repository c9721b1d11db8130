//! `geometry_msgs/PoseStamped` and `nav_msgs/Path`: a robot's path, which RViz's Path
//! display and Foxglove's 3D panel draw without a plug-in.

use super::{ros_message, Header, Pose};
use serde::{Deserialize, Serialize};

/// `geometry_msgs/PoseStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}
ros_message!(PoseStamped, "geometry_msgs", "PoseStamped");

/// `nav_msgs/Path`: poses in order, each stamped, all in `header.frame_id`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Path {
    /// Stamp of the newest pose, and the path's frame.
    pub header: Header,
    /// The poses, oldest first.
    pub poses: Vec<PoseStamped>,
}
ros_message!(Path, "nav_msgs", "Path");
