//! `vservo soak` for two minutes, as CI runs it: every cycle converges, and the
//! processes' descriptors and the prefix's iceoryx2 files stay constant from the
//! reference sample (halfway) to the end. The resident-memory figures are printed,
//! not asserted: two minutes are too short to tell a leak from warm-up (the 30-minute
//! figures are in `docs/REALTIME.md`).

use std::process::Command;
use vs_test_support::*;

#[test]
fn a_two_minute_soak_converges_every_cycle_with_constant_descriptors_and_files() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let prefix = format!("vs_soak_{}_", std::process::id());
    let out = dir.path().join("soak");
    let status = Command::new(bin("vservo"))
        .args([
            "soak",
            "--minutes",
            "2",
            "--seed",
            "3",
            "--prefix",
            &prefix,
            "--out",
        ])
        .arg(&out)
        .arg("--config")
        .arg(repo().join("configs/sim.toml"))
        .status()
        .unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("soak.json")).unwrap()).unwrap();
    eprintln!("cycles: {:#}\ngrowth: {:#}", r["cycles"], r["growth"]);
    assert_eq!(status.code(), Some(0), "{}", r["ended"]);
    assert_eq!(r["ended"], "completed");
    assert_eq!(r["all_converged"], true);
    assert!(!r["cycles"].as_array().unwrap().is_empty());
    for c in r["cycles"].as_array().unwrap() {
        assert!(c["position_error_m"].as_f64().unwrap() <= 0.03, "{c}");
        assert!(c["heading_error_deg"].as_f64().unwrap() <= 1.0, "{c}");
    }
    let growth = r["growth"].as_object().unwrap();
    assert_eq!(growth.len(), 4, "{growth:?}");
    for (name, g) in growth {
        let fds = g["open_fds_min_max"].as_array().unwrap();
        assert_eq!(fds[0], fds[1], "{name}: descriptors changed: {g}");
        assert_eq!(g["pids"], 1, "{name} was restarted: {g}");
    }
    let files = r["iceoryx2_files_min_max"].as_array().unwrap();
    assert_eq!(files[0], files[1], "iceoryx2 files changed: {files:?}");
    assert!(out.join("rss.png").is_file());
    assert!(leftovers(&prefix).is_empty(), "{:?}", leftovers(&prefix));
}
