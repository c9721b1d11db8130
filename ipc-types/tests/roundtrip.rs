//! Every message survives serde (for logs) and a real iceoryx2 shared-memory hop.

use iceoryx2::prelude::*;
use vs_ipc_types::services::{
    open_drive_state, open_epipole_measurements, open_image_frames, open_velocity_commands,
};
use vs_ipc_types::*;

fn header(seq: u64) -> MessageHeader {
    let mut h = MessageHeader::new(seq);
    h.stamps.capture_ns = 1_000 + seq;
    h.stamps.control_out_ns = 9_000;
    h
}

fn measurement() -> EpipoleMeasurement {
    let mut m = EpipoleMeasurement {
        header: header(3),
        epipoles_defined: true.into(),
        e_au_m: 0.01,
        e_du_m: -0.02,
        desired_centre_behind: true.into(),
        feature_count: 2,
        inliers: 2,
        ..Default::default()
    };
    m.features_px[0] = [1.5, 2.5];
    m.features_px[63] = [639.0, 479.0];
    m
}

fn drive_state() -> DriveState {
    DriveState {
        header: header(5),
        true_pose: PoseMsg {
            x_m: 1.0,
            y_m: 2.0,
            theta_rad: 0.3,
        },
        applied_v_m_s: 0.1,
        fault: DriveFault::CommandTimeout.into(),
        ..Default::default()
    }
}

#[test]
fn small_messages_round_trip_through_serde() {
    let cmd = VelocityCommand {
        header: header(1),
        v_m_s: -0.3,
        omega_rad_s: 1.2,
        step: 3,
        holding: true.into(),
        hold_source: Default::default(),
        session_token: 0x1234,
    };
    assert_eq!(
        serde_json::from_str::<VelocityCommand>(&serde_json::to_string(&cmd).unwrap()).unwrap(),
        cmd
    );
    let m = measurement();
    assert_eq!(
        serde_json::from_str::<EpipoleMeasurement>(&serde_json::to_string(&m).unwrap()).unwrap(),
        m
    );
    let invalid = EpipoleMeasurement::invalid(header(4), MeasurementStatus::NoTarget);
    let back: EpipoleMeasurement =
        serde_json::from_str(&serde_json::to_string(&invalid).unwrap()).unwrap();
    assert_eq!(back.status, MeasurementStatus::NoTarget);
    let d = drive_state();
    assert_eq!(
        serde_json::from_str::<DriveState>(&serde_json::to_string(&d).unwrap()).unwrap(),
        d
    );
}

#[test]
fn an_image_frame_round_trips_through_serde_on_the_heap() {
    let mut frame = ImageFrame::new_boxed();
    frame.header = header(9);
    frame.fx_px = 620.7;
    for (i, p) in frame.pixels.iter_mut().enumerate() {
        *p = (i % 251) as u8;
    }
    let json = serde_json::to_string(&*frame).unwrap();
    let back: Box<ImageFrame> = serde_json::from_str(&json).unwrap();
    assert_eq!(back.header, frame.header);
    assert_eq!(back.fx_px, 620.7);
    // The pixels in use travel; the rest of the capacity does not.
    let used = frame.used_bytes();
    assert!(back.pixels[..used] == frame.pixels[..used]);
    assert!(back.pixels[used..].iter().all(|&p| p == 0));
}

#[test]
fn a_frame_whose_pixels_do_not_match_its_size_is_rejected() {
    let mut frame = ImageFrame::new_boxed();
    frame.width_px = 10;
    frame.height_px = 10;
    let json = serde_json::to_string(&*frame)
        .unwrap()
        .replace("\"width_px\":10", "\"width_px\":11");
    let err = serde_json::from_str::<Box<ImageFrame>>(&json)
        .unwrap_err()
        .to_string();
    assert!(err.contains("do not match"), "{err}");
}

fn isolated_config() -> (Config, String) {
    let prefix = format!("vs_ipc_test_{}_", std::process::id());
    (
        vs_ipc_types::services::config_with_prefix(&prefix).unwrap(),
        prefix,
    )
}

#[test]
fn messages_cross_shared_memory_unchanged_and_frames_are_written_in_place() {
    let (config, prefix) = isolated_config();
    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .unwrap();
    let cmds = open_velocity_commands(&node).unwrap();
    let (cmd_tx, cmd_rx) = (
        cmds.publisher_builder().create().unwrap(),
        cmds.subscriber_builder().create().unwrap(),
    );
    let cmd = VelocityCommand {
        header: header(1),
        v_m_s: 0.25,
        omega_rad_s: -0.5,
        step: 2,
        holding: false.into(),
        hold_source: Default::default(),
        session_token: 0,
    };
    cmd_tx
        .loan_uninit()
        .unwrap()
        .write_payload(cmd)
        .send()
        .unwrap();
    assert_eq!(*cmd_rx.receive().unwrap().unwrap(), cmd);

    let meas = open_epipole_measurements(&node).unwrap();
    let (m_tx, m_rx) = (
        meas.publisher_builder().create().unwrap(),
        meas.subscriber_builder().create().unwrap(),
    );
    m_tx.loan_uninit()
        .unwrap()
        .write_payload(measurement())
        .send()
        .unwrap();
    assert_eq!(*m_rx.receive().unwrap().unwrap(), measurement());

    let states = open_drive_state(&node).unwrap();
    let (s_tx, s_rx) = (
        states.publisher_builder().create().unwrap(),
        states.subscriber_builder().create().unwrap(),
    );
    s_tx.loan_uninit()
        .unwrap()
        .write_payload(drive_state())
        .send()
        .unwrap();
    assert_eq!(*s_rx.receive().unwrap().unwrap(), drive_state());

    let frames = open_image_frames(&node).unwrap();
    let (f_tx, f_rx) = (
        frames.publisher_builder().create().unwrap(),
        frames.subscriber_builder().create().unwrap(),
    );
    let mut slot = f_tx.loan_uninit().unwrap();
    let frame = ImageFrame::init_in_place(slot.payload_mut());
    frame.header = header(42);
    frame.pixels[IMAGE_CAPACITY_BYTES - 1] = 7;
    // SAFETY: init_in_place initialised the whole payload.
    let sample = unsafe { slot.assume_init() };
    sample.send().unwrap();
    let got = f_rx.receive().unwrap().unwrap();
    assert_eq!(got.header.sequence, 42);
    assert_eq!(
        (
            got.width_px,
            got.pixels[IMAGE_CAPACITY_BYTES - 1],
            got.pixels[0]
        ),
        (DEFAULT_WIDTH_PX, 7, 0)
    );
    drop((
        got, f_tx, f_rx, frames, s_tx, s_rx, states, m_tx, m_rx, meas, cmd_tx, cmd_rx, cmds, node,
    ));
    // SAFETY: this prefix is the test's own and its only node is gone (the condition of
    // iceoryx2's hidden testing helper for its per-prefix global segment).
    unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) }.unwrap();
    let left = vs_ipc_types::event_loop::resources_with_prefix(&prefix);
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
}
