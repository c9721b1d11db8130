//! The `ros2msg` schemas of a ROS 2 recording: each channel's message definition
//! followed by the definitions it uses, in the layout `ros2 bag record` writes to
//! MCAP (a line of 80 `=`, then `MSG: package/Name`, then the definition), which
//! rosbags, `mcap-ros2-support`, Foxglove and RViz parse.
//!
//! The standard definitions are Jazzy's `.msg` files without their comments; the
//! `vservo_msgs` ones are this project's messages field for field as
//! [`super::vservo_msgs`] encodes them, with the enum codes as constants.

use vs_ipc_types::wire::WireCode;
use vs_ipc_types::{DriveFault, HoldSource, MeasurementMethod, MeasurementStatus};

/// One message type's definition and the types it names.
struct Definition {
    /// `package/Name`.
    name: &'static str,
    /// The `.msg` text.
    text: String,
    /// `package/Name` of every type a field of this one has.
    uses: &'static [&'static str],
}

fn standard(name: &'static str, text: &str, uses: &'static [&'static str]) -> Definition {
    Definition {
        name,
        text: text.to_owned(),
        uses,
    }
}

/// `uint32 PREFIX_VARIANT=code` for every variant of `T`, UPPER_SNAKE as ROS 2 wants
/// constants.
fn constants<T: WireCode>(prefix: &str) -> String {
    T::VARIANTS
        .iter()
        .map(|(name, v)| format!("uint32 {prefix}_{}={}\n", upper_snake(name), v.code()))
        .collect()
}

fn upper_snake(camel: &str) -> String {
    let mut out = String::new();
    for (i, c) in camel.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

fn definitions() -> Vec<Definition> {
    vec![
        standard("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n", &[]),
        standard(
            "std_msgs/Header",
            "builtin_interfaces/Time stamp\nstring frame_id\n",
            &["builtin_interfaces/Time"],
        ),
        standard(
            "sensor_msgs/CompressedImage",
            "std_msgs/Header header\nstring format\nuint8[] data\n",
            &["std_msgs/Header"],
        ),
        standard("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n", &[]),
        standard(
            "geometry_msgs/Twist",
            "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
            &["geometry_msgs/Vector3"],
        ),
        standard(
            "geometry_msgs/TwistStamped",
            "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
            &["std_msgs/Header", "geometry_msgs/Twist"],
        ),
        standard("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n", &[]),
        standard(
            "geometry_msgs/Quaternion",
            "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
            &[],
        ),
        standard(
            "geometry_msgs/Pose",
            "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
            &["geometry_msgs/Point", "geometry_msgs/Quaternion"],
        ),
        standard(
            "geometry_msgs/PoseWithCovariance",
            "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
            &["geometry_msgs/Pose"],
        ),
        standard(
            "geometry_msgs/TwistWithCovariance",
            "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
            &["geometry_msgs/Twist"],
        ),
        standard(
            "nav_msgs/Odometry",
            "std_msgs/Header header\nstring child_frame_id\n\
             geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
            &[
                "std_msgs/Header",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/TwistWithCovariance",
            ],
        ),
        standard(
            "geometry_msgs/PoseStamped",
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
            &["std_msgs/Header", "geometry_msgs/Pose"],
        ),
        standard(
            "nav_msgs/Path",
            "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
            &["std_msgs/Header", "geometry_msgs/PoseStamped"],
        ),
        standard(
            "geometry_msgs/Transform",
            "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
            &["geometry_msgs/Vector3", "geometry_msgs/Quaternion"],
        ),
        standard(
            "geometry_msgs/TransformStamped",
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
            &["std_msgs/Header", "geometry_msgs/Transform"],
        ),
        standard(
            "tf2_msgs/TFMessage",
            "geometry_msgs/TransformStamped[] transforms\n",
            &["geometry_msgs/TransformStamped"],
        ),
        standard(
            "vservo_msgs/StageStamps",
            "# CLOCK_MONOTONIC ns of the host that stamped each stage; 0 where not reached.\n\
             uint64 capture_ns\nuint64 camera_out_ns\nuint64 vision_in_ns\nuint64 vision_out_ns\n\
             uint64 control_in_ns\nuint64 control_out_ns\nuint64 drive_applied_ns\n",
            &[],
        ),
        standard(
            "vservo_msgs/MessageHeader",
            "uint64 sequence\nvservo_msgs/StageStamps stamps\n",
            &["vservo_msgs/StageStamps"],
        ),
        standard(
            "vservo_msgs/PlanarPose",
            "float64 x_m\nfloat64 y_m\nfloat64 theta_rad\n",
            &[],
        ),
        Definition {
            name: "vservo_msgs/EpipoleMeasurement",
            text: format!(
                "{}{}\
                 # Booleans are bytes: 0 false, 1 true, anything else an invalid value as received.\n\
                 vservo_msgs/MessageHeader header\nuint32 status\nuint32 method\n\
                 uint8 epipoles_defined\nfloat64 e_au_m\nfloat64 e_du_m\n\
                 uint8 desired_centre_behind\nuint8 rotation_defined\n\
                 float64[9] rotation\nfloat64 heading_error_rad\nuint8 feature_error_defined\n\
                 float64 d_m2\nfloat64 desired_norm_sq_m2\nuint32 feature_count\nuint32 inliers\n\
                 float64 residual_px\n\
                 # [u0, v0, u1, v1, ...]: the first feature_count pairs are in use.\n\
                 float32[{}] features_px\n",
                constants::<MeasurementStatus>("STATUS"),
                constants::<MeasurementMethod>("METHOD"),
                2 * vs_ipc_types::MAX_FEATURES,
            ),
            uses: &["vservo_msgs/MessageHeader"],
        },
        Definition {
            name: "vservo_msgs/VelocityCommand",
            text: format!(
                "{}# The run's session token is not recorded.\n\
                 vservo_msgs/MessageHeader header\nfloat64 v_m_s\nfloat64 omega_rad_s\nuint32 step\n\
                 uint8 holding\nuint32 hold_source\n",
                constants::<HoldSource>("HOLD_SOURCE"),
            ),
            uses: &["vservo_msgs/MessageHeader"],
        },
        Definition {
            name: "vservo_msgs/DriveState",
            text: format!(
                "{}vservo_msgs/MessageHeader header\nvservo_msgs/StageStamps frame_stamps\n\
                 vservo_msgs/PlanarPose true_pose\nvservo_msgs/PlanarPose odometry\n\
                 float64 commanded_v_m_s\nfloat64 commanded_omega_rad_s\n\
                 float64 applied_v_m_s\nfloat64 applied_omega_rad_s\nuint32 fault\n\
                 uint64 published_ns\nuint64 stale_commands_refused\n\
                 uint64 foreign_commands_refused\nuint64 malformed_commands_refused\n",
                constants::<DriveFault>("FAULT"),
            ),
            uses: &[
                "vservo_msgs/MessageHeader",
                "vservo_msgs/StageStamps",
                "vservo_msgs/PlanarPose",
            ],
        },
    ]
}

/// The MCAP schema name of `package/Name`: `package/msg/Name`.
pub fn schema_name(name: &str) -> String {
    match name.split_once('/') {
        Some((package, ty)) => format!("{package}/msg/{ty}"),
        None => name.to_owned(),
    }
}

/// The `ros2msg` schema of `name` (`package/Name`): its definition, then every type
/// it uses, each once, depth first. `None` for a type not defined here.
pub fn schema(name: &str) -> Option<String> {
    let all = definitions();
    let find = |n: &str| all.iter().find(|d| d.name == n);
    let top = find(name)?;
    let mut out = top.text.clone();
    let mut seen = vec![top.name];
    let mut stack: Vec<&str> = top.uses.iter().rev().copied().collect();
    while let Some(n) = stack.pop() {
        if seen.contains(&n) {
            continue;
        }
        let d = find(n)?;
        seen.push(d.name);
        out.push_str(&"=".repeat(80));
        out.push_str(&format!("\nMSG: {}\n", d.name));
        out.push_str(&d.text);
        stack.extend(d.uses.iter().rev().copied());
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_that_a_definition_uses_is_defined_and_named_in_its_text() {
        let all = definitions();
        for d in &all {
            assert!(schema(d.name).is_some(), "{}", d.name);
            for used in d.uses {
                assert!(
                    all.iter().any(|x| x.name == *used),
                    "{} uses {used}",
                    d.name
                );
                assert!(d.text.contains(used), "{} does not name {used}", d.name);
            }
        }
    }

    #[test]
    fn a_schema_holds_each_type_it_needs_once() {
        let s = schema("nav_msgs/Odometry").unwrap();
        assert_eq!(s.matches("MSG: geometry_msgs/Twist\n").count(), 1, "{s}");
        assert_eq!(
            s.matches("MSG: builtin_interfaces/Time\n").count(),
            1,
            "{s}"
        );
        assert_eq!(s.matches("MSG: geometry_msgs/Vector3\n").count(), 1, "{s}");
        assert!(s.starts_with("std_msgs/Header header\n"), "{s}");
    }

    #[test]
    fn enum_codes_are_constants_in_upper_snake_case() {
        let s = schema("vservo_msgs/EpipoleMeasurement").unwrap();
        assert!(s.contains("uint32 STATUS_TOO_FEW_FEATURES=2\n"), "{s}");
        assert!(s.contains("uint32 METHOD_PURE_ROTATION=3\n"), "{s}");
        let d = schema("vservo_msgs/DriveState").unwrap();
        assert!(d.contains("uint32 FAULT_AWAITING_REARM=7\n"), "{d}");
    }
}
