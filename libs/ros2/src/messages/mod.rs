//! ROS 2 standard messages, field for field as their `.msg` files (Jazzy). CDR
//! follows the declaration order, so the order of the fields is the wire format.

pub mod builtin;
pub mod geometry;
pub mod nav;
pub mod path;
pub mod sensor;
pub mod tf;

pub use builtin::{Header, Time};
pub use geometry::{Point, Pose, Quaternion, Twist, TwistStamped, Vector3};
pub use nav::{Covariance6, Odometry, PoseWithCovariance, TwistWithCovariance};
pub use path::{Path, PoseStamped};
pub use sensor::{CameraInfo, CompressedImage, Image, RegionOfInterest};
pub use tf::{TfMessage, Transform, TransformStamped};

/// A message's ROS 2 type: package and name (`geometry_msgs`, `Twist`).
pub trait RosMessage {
    /// The package (`geometry_msgs`).
    const PACKAGE: &'static str;
    /// The type's name in the package (`Twist`).
    const NAME: &'static str;
}

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl $crate::messages::RosMessage for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}
pub(crate) use ros_message;
