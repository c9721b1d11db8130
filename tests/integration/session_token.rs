//! The session token stays on its host (issue 29, defect 4): a run with a recording
//! and the live view; the token, read from the file the run leaves for `vservo rearm`
//! (mode 0600), appears in no message a live viewer receives, in no message of the
//! recording (decoded), and nowhere in the summary; the recording and the summary are
//! mode 0640; the token file goes with the run.
//!
//! `cargo test --release --workspace -- session_token` selects it.

use std::os::unix::fs::PermissionsExt;
use std::time::{Duration, Instant};
use vs_test_support::foxglove_client::Viewer;
use vs_test_support::*;

fn mode(path: &std::path::Path) -> u32 {
    std::fs::metadata(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .permissions()
        .mode()
        & 0o777
}

#[test]
fn session_token_appears_in_no_live_message_recording_or_summary_and_its_files_are_private() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let addr = format!("127.0.0.1:{}", free_port());
    let a = addr.clone();
    let mut run = Run::start_with(
        "token",
        true,
        |t| t,
        move |dir| {
            vec![
                "--live".into(),
                a.clone(),
                "--record".into(),
                dir.join("run.mcap").to_string_lossy().into_owned(),
            ]
        },
    );
    let token_path = vs_ipc_types::session::token_file(&run.prefix);
    let until = Instant::now() + Duration::from_secs(30);
    let token = loop {
        assert!(Instant::now() < until, "watchdog: the run's token file");
        if let Ok(text) = std::fs::read_to_string(&token_path) {
            if let Ok(t) = vs_ipc_types::session::parse_token_file(&text) {
                break t;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(
        mode(&token_path),
        0o600,
        "the token file is the user's only"
    );
    let (hex, decimal) = (
        vs_ipc_types::session::format_token(token),
        token.to_string(),
    );
    let holds_token = |bytes: &[u8]| {
        let text = String::from_utf8_lossy(bytes);
        text.contains(&hex) || text.contains(&decimal)
    };

    let mut viewer = Viewer::connect(&addr, Duration::from_secs(60), 5, None);
    viewer.subscribe_all();
    let (mut live_commands, mut live_messages) = (0u64, 0u64);
    let until = Instant::now() + Duration::from_secs(60);
    while live_commands < 200 {
        assert!(Instant::now() < until, "watchdog: 200 live commands");
        assert!(!viewer.closed, "the live view closed early");
        if let Some((topic, payload)) = viewer.read_one() {
            live_messages += 1;
            assert!(!holds_token(&payload), "{topic} carries the token");
            if topic == "/control/velocity" {
                let v: serde_json::Value = serde_json::from_slice(&payload).unwrap();
                assert_eq!(v["session_token"], 0, "{v}");
                live_commands += 1;
            }
        }
    }
    drop(viewer);
    assert_eq!(run.wait(Duration::from_secs(150)), 0, "the run converges");
    assert!(!token_path.exists(), "the token file goes with the run");

    let mcap_path = run.dir.path().join("run.mcap");
    assert_eq!(mode(&mcap_path), 0o640, "the recording");
    assert_eq!(mode(&run.json), 0o640, "the summary");
    let summary = std::fs::read(&run.json).unwrap();
    assert!(!holds_token(&summary), "the summary holds the token");
    let bytes = std::fs::read(&mcap_path).unwrap();
    let (mut recorded, mut recorded_commands) = (0u64, 0u64);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        recorded += 1;
        assert!(
            !holds_token(&m.data),
            "{} carries the token",
            m.channel.topic
        );
        if m.channel.topic == "/control/velocity" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(v["session_token"], 0);
            recorded_commands += 1;
        }
    }
    eprintln!(
        "token {hex}: in none of {live_messages} live messages ({live_commands} commands), {recorded} recorded ({recorded_commands} commands), nor the summary"
    );
    assert!(recorded_commands > 1000);
    Probe::new(&run.prefix).finish(&run.prefix);
}
