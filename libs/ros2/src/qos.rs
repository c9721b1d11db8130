//! The QoS profiles in use.

use ros2_client::qos::{Durability, History, WhenFull};
pub use ros2_client::QosProfile;
use std::time::Duration;

/// Commands and odometry: reliable, volatile, keep-last `depth` (ROS 2's default
/// profile, which `diff_drive_controller` and Nav2 use). A full send window waits
/// 10 ms at most: the drive's loop never blocks longer than a tick on the network.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Images and camera info: best effort, keep-last `depth`. A best-effort reader
/// matches both reliable and best-effort writers (a camera driver may be either).
pub fn sensor_data(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}
