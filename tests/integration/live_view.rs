//! `vservo run --live` (issue 13): a real WebSocket viewer speaking Foxglove's
//! `foxglove.sdk.v1` connects to the running pipeline, checks the advertised channels
//! and their schemas, and receives messages of each; a viewer that stops reading does
//! not stall the pipeline.
//!
//! `cargo test --release --workspace -- live_view` selects them.

use vs_test_support::foxglove_client;

use base64::Engine;
use foxglove_client::Viewer;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use vs_test_support::*;

/// Every topic the live view serves, with its schema's name.
const TOPICS: [(&str, &str); 5] = [
    ("/camera/image", "foxglove.CompressedImage"),
    ("/vision/epipoles", "vs.EpipoleMeasurement"),
    ("/control/velocity", "vs.VelocityCommand"),
    ("/drive/state", "vs.DriveState"),
    ("/pipeline/latency", "vs.FrameLatency"),
];

fn live_run(name: &str) -> (Run, String) {
    let addr = format!("127.0.0.1:{}", free_port());
    let a = addr.clone();
    let run = Run::start_with(name, true, |t| t, move |_| vec!["--live".into(), a.clone()]);
    (run, addr)
}

fn check_payload(topic: &str, payload: &[u8]) {
    let v: serde_json::Value =
        serde_json::from_slice(payload).unwrap_or_else(|e| panic!("{topic}: not JSON: {e}"));
    match topic {
        "/camera/image" => {
            assert_eq!(v["format"], "jpeg");
            let jpeg = base64::engine::general_purpose::STANDARD
                .decode(v["data"].as_str().unwrap())
                .unwrap();
            assert_eq!(&jpeg[..2], [0xFF, 0xD8], "a JPEG");
        }
        "/vision/epipoles" => assert!(v["e_au_m"].is_number() && v["method"].is_string()),
        "/control/velocity" => assert!(v["step"].is_number() && v["v_m_s"].is_number()),
        "/drive/state" => assert!(v["true_pose"]["x_m"].is_number()),
        "/pipeline/latency" => assert!(v["end_to_end_ms"].as_f64().unwrap() > 0.0),
        other => panic!("unexpected topic {other}"),
    }
}

#[test]
fn live_view_streams_every_channel_with_its_schema() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut run, addr) = live_run("live");
    let mut viewer = Viewer::connect(&addr, Duration::from_secs(60), TOPICS.len(), None);
    for (topic, schema_name) in TOPICS {
        let ch = viewer
            .channels
            .values()
            .find(|c| c.topic == topic)
            .unwrap_or_else(|| panic!("{topic} not advertised: {:?}", viewer.channels));
        assert_eq!(ch.encoding, "json", "{topic}");
        assert_eq!(ch.schema_name, schema_name, "{topic}");
        assert_eq!(ch.schema_encoding, "jsonschema", "{topic}");
        let schema: serde_json::Value = serde_json::from_str(&ch.schema).unwrap();
        assert_eq!(schema["type"], "object", "{topic}");
        assert_eq!(schema["title"], schema_name, "{topic}");
    }
    viewer.subscribe_all();
    let mut received: BTreeMap<String, u64> = BTreeMap::new();
    let until = Instant::now() + Duration::from_secs(60);
    while received.len() < TOPICS.len() {
        assert!(
            Instant::now() < until,
            "watchdog: a message of each topic; have {received:?}"
        );
        assert!(
            !viewer.closed,
            "the live view closed early; have {received:?}"
        );
        if let Some((topic, payload)) = viewer.read_one() {
            check_payload(&topic, &payload);
            *received.entry(topic).or_default() += 1;
        }
    }
    eprintln!("live view: received {received:?}");
    drop(viewer);
    assert_eq!(run.wait(Duration::from_secs(150)), 0, "the run converges");
    let s = run.summary();
    eprintln!("live view summary: {}", s["live_view"]);
    assert_eq!(s["live_view"]["address"], addr);
    assert!(s["live_view"]["frames_sent"].as_u64().unwrap() >= 1);
    assert!(s["live_view"]["messages_sent"].as_u64().unwrap() >= 4);
    Probe::new(&run.prefix).finish(&run.prefix);
}

#[test]
fn live_view_a_viewer_that_stops_reading_does_not_stall_the_pipeline() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut run, addr) = live_run("live_stuck");
    // A 4 KB receive window, subscribed to everything, and never read again: the
    // server's queue for it fills within a second.
    let mut viewer = Viewer::connect(&addr, Duration::from_secs(60), TOPICS.len(), Some(4096));
    viewer.subscribe_all();
    assert_eq!(
        run.wait(Duration::from_secs(150)),
        0,
        "the run converges with the viewer stuck"
    );
    let s = run.summary();
    eprintln!(
        "stuck viewer: {:.2} cm, live view {}, end_to_end {:?}",
        s["position_error_m"].as_f64().unwrap() * 100.0,
        s["live_view"],
        s["latency"].as_array().unwrap().last()
    );
    assert!(s["position_error_m"].as_f64().unwrap() <= 0.03);
    // The supervisor logged every message it saw while the viewer was subscribed: it
    // was never held up by the viewer.
    let measurements =
        s["valid_measurements"].as_u64().unwrap() + s["invalid_measurements"].as_u64().unwrap();
    assert!(
        s["live_view"]["messages_sent"].as_u64().unwrap() >= measurements,
        "messages kept flowing: {}",
        s["live_view"]
    );
    drop(viewer);
    Probe::new(&run.prefix).finish(&run.prefix);
}
