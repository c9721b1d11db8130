//! The pipeline's own messages as `vservo_msgs` ROS 2 messages (definitions in
//! [`super::definitions`]): every field as the pipeline has it, booleans and enums as
//! their wire bytes and codes, so that a value read back is bit for bit the value
//! recorded, an invalid one included. Only the run's session token is left out (it
//! reads back as 0): it is what lets a process command the drive.

use serde::{Deserialize, Serialize};
use vs_ipc_types::wire::{WireBool, WireEnum};
use vs_ipc_types::{
    DriveState, EpipoleMeasurement, MessageHeader, PoseMsg, StageStamps, VelocityCommand,
    MAX_FEATURES,
};

/// `vservo_msgs/StageStamps`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct Stamps([u64; 7]);

impl From<&StageStamps> for Stamps {
    fn from(s: &StageStamps) -> Self {
        Self([
            s.capture_ns,
            s.camera_out_ns,
            s.vision_in_ns,
            s.vision_out_ns,
            s.control_in_ns,
            s.control_out_ns,
            s.drive_applied_ns,
        ])
    }
}

impl From<Stamps> for StageStamps {
    fn from(Stamps(s): Stamps) -> Self {
        Self {
            capture_ns: s[0],
            camera_out_ns: s[1],
            vision_in_ns: s[2],
            vision_out_ns: s[3],
            control_in_ns: s[4],
            control_out_ns: s[5],
            drive_applied_ns: s[6],
        }
    }
}

/// `vservo_msgs/MessageHeader`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct Header {
    sequence: u64,
    stamps: Stamps,
}

impl From<&MessageHeader> for Header {
    fn from(h: &MessageHeader) -> Self {
        Self {
            sequence: h.sequence,
            stamps: (&h.stamps).into(),
        }
    }
}

impl From<Header> for MessageHeader {
    fn from(h: Header) -> Self {
        Self {
            sequence: h.sequence,
            stamps: h.stamps.into(),
        }
    }
}

/// `vservo_msgs/PlanarPose`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct PlanarPose {
    x_m: f64,
    y_m: f64,
    theta_rad: f64,
}

impl From<&PoseMsg> for PlanarPose {
    fn from(p: &PoseMsg) -> Self {
        Self {
            x_m: p.x_m,
            y_m: p.y_m,
            theta_rad: p.theta_rad,
        }
    }
}

impl From<PlanarPose> for PoseMsg {
    fn from(p: PlanarPose) -> Self {
        Self {
            x_m: p.x_m,
            y_m: p.y_m,
            theta_rad: p.theta_rad,
        }
    }
}

/// `vservo_msgs/EpipoleMeasurement`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Measurement {
    header: Header,
    status: u32,
    method: u32,
    epipoles_defined: u8,
    e_au_m: f64,
    e_du_m: f64,
    desired_centre_behind: u8,
    rotation_defined: u8,
    rotation: [f64; 9],
    heading_error_rad: f64,
    feature_error_defined: u8,
    d_m2: f64,
    desired_norm_sq_m2: f64,
    feature_count: u32,
    inliers: u32,
    residual_px: f64,
    #[serde(with = "serde_big_array::BigArray")]
    features_px: [f32; 2 * MAX_FEATURES],
}

impl From<&EpipoleMeasurement> for Measurement {
    fn from(m: &EpipoleMeasurement) -> Self {
        let mut rotation = [0.0; 9];
        for (i, row) in m.rotation.iter().enumerate() {
            rotation[3 * i..3 * i + 3].copy_from_slice(row);
        }
        let mut features_px = [0.0; 2 * MAX_FEATURES];
        for (i, p) in m.features_px.iter().enumerate() {
            features_px[2 * i..2 * i + 2].copy_from_slice(p);
        }
        Self {
            header: (&m.header).into(),
            status: m.status.raw(),
            method: m.method.raw(),
            epipoles_defined: m.epipoles_defined.raw(),
            e_au_m: m.e_au_m,
            e_du_m: m.e_du_m,
            desired_centre_behind: m.desired_centre_behind.raw(),
            rotation_defined: m.rotation_defined.raw(),
            rotation,
            heading_error_rad: m.heading_error_rad,
            feature_error_defined: m.feature_error_defined.raw(),
            d_m2: m.d_m2,
            desired_norm_sq_m2: m.desired_norm_sq_m2,
            feature_count: m.feature_count,
            inliers: m.inliers,
            residual_px: m.residual_px,
            features_px,
        }
    }
}

impl From<Measurement> for EpipoleMeasurement {
    fn from(m: Measurement) -> Self {
        let mut rotation = [[0.0; 3]; 3];
        for (i, row) in rotation.iter_mut().enumerate() {
            row.copy_from_slice(&m.rotation[3 * i..3 * i + 3]);
        }
        let mut features_px = [[0.0; 2]; MAX_FEATURES];
        for (i, p) in features_px.iter_mut().enumerate() {
            p.copy_from_slice(&m.features_px[2 * i..2 * i + 2]);
        }
        Self {
            header: m.header.into(),
            status: WireEnum::from_raw(m.status),
            method: WireEnum::from_raw(m.method),
            epipoles_defined: WireBool::from_raw(m.epipoles_defined),
            e_au_m: m.e_au_m,
            e_du_m: m.e_du_m,
            desired_centre_behind: WireBool::from_raw(m.desired_centre_behind),
            rotation_defined: WireBool::from_raw(m.rotation_defined),
            rotation,
            heading_error_rad: m.heading_error_rad,
            feature_error_defined: WireBool::from_raw(m.feature_error_defined),
            d_m2: m.d_m2,
            desired_norm_sq_m2: m.desired_norm_sq_m2,
            feature_count: m.feature_count,
            inliers: m.inliers,
            residual_px: m.residual_px,
            features_px,
        }
    }
}

/// `vservo_msgs/VelocityCommand`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Command {
    header: Header,
    v_m_s: f64,
    omega_rad_s: f64,
    step: u32,
    holding: u8,
    hold_source: u32,
}

impl From<&VelocityCommand> for Command {
    fn from(c: &VelocityCommand) -> Self {
        Self {
            header: (&c.header).into(),
            v_m_s: c.v_m_s,
            omega_rad_s: c.omega_rad_s,
            step: c.step,
            holding: c.holding.raw(),
            hold_source: c.hold_source.raw(),
        }
    }
}

impl From<Command> for VelocityCommand {
    fn from(c: Command) -> Self {
        Self {
            header: c.header.into(),
            v_m_s: c.v_m_s,
            omega_rad_s: c.omega_rad_s,
            step: c.step,
            holding: WireBool::from_raw(c.holding),
            hold_source: WireEnum::from_raw(c.hold_source),
            session_token: 0,
        }
    }
}

/// `vservo_msgs/DriveState`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct State {
    header: Header,
    frame_stamps: Stamps,
    true_pose: PlanarPose,
    odometry: PlanarPose,
    commanded_v_m_s: f64,
    commanded_omega_rad_s: f64,
    applied_v_m_s: f64,
    applied_omega_rad_s: f64,
    fault: u32,
    published_ns: u64,
    stale_commands_refused: u64,
    foreign_commands_refused: u64,
    malformed_commands_refused: u64,
}

impl From<&DriveState> for State {
    fn from(s: &DriveState) -> Self {
        Self {
            header: (&s.header).into(),
            frame_stamps: (&s.frame_stamps).into(),
            true_pose: (&s.true_pose).into(),
            odometry: (&s.odometry).into(),
            commanded_v_m_s: s.commanded_v_m_s,
            commanded_omega_rad_s: s.commanded_omega_rad_s,
            applied_v_m_s: s.applied_v_m_s,
            applied_omega_rad_s: s.applied_omega_rad_s,
            fault: s.fault.raw(),
            published_ns: s.published_ns,
            stale_commands_refused: s.stale_commands_refused,
            foreign_commands_refused: s.foreign_commands_refused,
            malformed_commands_refused: s.malformed_commands_refused,
        }
    }
}

impl From<State> for DriveState {
    fn from(s: State) -> Self {
        Self {
            header: s.header.into(),
            frame_stamps: s.frame_stamps.into(),
            true_pose: s.true_pose.into(),
            odometry: s.odometry.into(),
            commanded_v_m_s: s.commanded_v_m_s,
            commanded_omega_rad_s: s.commanded_omega_rad_s,
            applied_v_m_s: s.applied_v_m_s,
            applied_omega_rad_s: s.applied_omega_rad_s,
            fault: WireEnum::from_raw(s.fault),
            published_ns: s.published_ns,
            stale_commands_refused: s.stale_commands_refused,
            foreign_commands_refused: s.foreign_commands_refused,
            malformed_commands_refused: s.malformed_commands_refused,
        }
    }
}
