//! The systemd deployment: `deploy/install.sh --root DIR` installs binaries, units, the
//! deployment file and a rendered desired image; the units carry what iceoryx2 and a
//! robot need; a bad deployment file installs nothing.

use std::process::Command;
use vs_test_support::assert_success;
use vs_test_support::repo;

/// A fresh `deploy/install.sh --root DIR` (with the default deployment file).
fn installed_root() -> tempfile::TempDir {
    let root = tempfile::tempdir().unwrap();
    let out = Command::new("bash")
        .arg(repo().join("deploy/install.sh"))
        .arg("--root")
        .arg(root.path())
        .output()
        .unwrap();
    assert_success(&out, "the command");
    root
}

#[test]
fn install_into_a_root_puts_every_piece_in_place() {
    let root = installed_root();
    for bin in [
        "vs-camera",
        "vs-vision",
        "vs-control",
        "vs-drive",
        "vs-link",
        "vservo",
    ] {
        assert!(
            root.path().join("usr/local/bin").join(bin).is_file(),
            "{bin}"
        );
    }
    assert!(root.path().join("etc/vservo/robot.toml").is_file());
    // The session token the control and drive units share, readable by owner only.
    let session = root.path().join("etc/vservo/session.env");
    let text = std::fs::read_to_string(&session).unwrap();
    let token = text.trim().strip_prefix("VSERVO_SESSION_TOKEN=").unwrap();
    assert!(
        token.len() == 16 && u64::from_str_radix(token, 16).is_ok_and(|t| t != 0),
        "{text:?}"
    );
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&session).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "session.env mode {mode:o}");
    for p in ["drive", "control"] {
        let unit = std::fs::read_to_string(
            root.path()
                .join(format!("etc/systemd/system/vservo-{p}.service")),
        )
        .unwrap();
        assert!(
            unit.contains("EnvironmentFile=/etc/vservo/session.env"),
            "vservo-{p}"
        );
    }
    let png = std::fs::read(root.path().join("etc/vservo/desired.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // One host runs all four; the link only where the file has [link].
    let target =
        std::fs::read_to_string(root.path().join("etc/systemd/system/vservo.target")).unwrap();
    assert!(
        target.contains("\nWants=vservo-drive.service vservo-camera.service vservo-vision.service vservo-control.service\n"),
        "{target}"
    );
    for p in ["drive", "camera", "vision", "control", "link"] {
        let unit = std::fs::read_to_string(
            root.path()
                .join(format!("etc/systemd/system/vservo-{p}.service")),
        )
        .unwrap();
        for line in [
            "RemoveIPC=no",
            "User=vservo",
            "Restart=on-failure",
            "PartOf=vservo.target",
            "--config /etc/vservo/robot.toml",
        ] {
            assert!(unit.contains(line), "vservo-{p}.service lacks {line}");
        }
    }
    // systemd's own check, where systemd is installed (it only misses the binaries
    // under /usr/local/bin, which a --root install does not touch).
    if Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        let units: Vec<_> = ["drive", "camera", "vision", "control", "link"]
            .iter()
            .map(|p| {
                root.path()
                    .join(format!("etc/systemd/system/vservo-{p}.service"))
            })
            .collect();
        let out = Command::new("systemd-analyze")
            .arg("verify")
            .arg("--man=no")
            .args(&units)
            .arg(root.path().join("etc/systemd/system/vservo.target"))
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stderr);
        let other: Vec<&str> = text
            .lines()
            .filter(|l| {
                !l.trim().is_empty() && !l.contains("is not executable: No such file or directory")
            })
            .collect();
        assert!(other.is_empty(), "systemd-analyze: {other:?}");
    }
}

#[test]
fn a_bad_deployment_file_installs_nothing() {
    let root = tempfile::tempdir().unwrap();
    let bad = root.path().join("bad.toml");
    std::fs::write(&bad, "[drive]\ndeadline_ms = 0\n").unwrap();
    let out = Command::new("bash")
        .arg(repo().join("deploy/install.sh"))
        .arg("--config")
        .arg(&bad)
        .arg("--root")
        .arg(root.path().join("r"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("drive.deadline_ms"));
    assert!(!root.path().join("r").exists(), "nothing installed");
}

/// Every installed unit is hardened: `systemd-analyze security --offline=yes` (the
/// check systemd ships) scores each at most 4.0, where the unhardened units scored 9.2
/// (UNSAFE). Skipped with the reason printed where systemd-analyze is missing
/// (`scripts/install-deps.sh` installs it).
#[test]
fn every_installed_unit_scores_at_most_4_in_systemd_analyze_security() {
    let probe = Command::new("systemd-analyze").arg("--version").output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        println!("SKIPPED: systemd-analyze is not installed ({probe:?})");
        return;
    }
    let root = installed_root();
    for p in ["camera", "vision", "control", "drive", "link"] {
        let unit = format!("vservo-{p}.service");
        let out = Command::new("systemd-analyze")
            .args(["security", "--offline=yes", "--no-pager"])
            .arg(format!("--root={}", root.path().display()))
            .arg(&unit)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        let score: f64 = text
            .lines()
            .find_map(|l| l.split(&format!("for {unit}: ")).nth(1))
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| {
                panic!(
                    "no score for {unit}: {text}{}",
                    String::from_utf8_lossy(&out.stderr)
                )
            });
        println!("{unit}: {score}");
        assert!(score <= 4.0, "{unit} scores {score}:\n{text}");
        let installed =
            std::fs::read_to_string(root.path().join("etc/systemd/system").join(&unit)).unwrap();
        for needed in [
            "NoNewPrivileges=yes",
            "ProtectSystem=strict",
            "ReadWritePaths=/tmp",
            "ProtectHome=yes",
            "RemoveIPC=no",
        ] {
            assert!(installed.contains(needed), "{unit} lacks {needed}");
        }
        assert!(
            !installed.contains("PrivateTmp=yes"),
            "{unit}: the units must share /tmp/iceoryx2"
        );
    }
}

/// A host of a split pipeline: its deployment file extends `sim.toml`, which is
/// installed beside it, and the link's unit is in place.
#[test]
fn install_of_a_two_host_file_brings_the_file_it_extends() {
    let root = tempfile::tempdir().unwrap();
    let out = Command::new("bash")
        .arg(repo().join("deploy/install.sh"))
        .args(["--config", "configs/two-host-robot.toml", "--root"])
        .arg(root.path())
        .current_dir(repo())
        .output()
        .unwrap();
    assert_success(&out, "the command");
    let etc = root.path().join("etc/vservo");
    let robot = std::fs::read_to_string(etc.join("robot.toml")).unwrap();
    assert!(robot.contains("extends = \"sim.toml\"") && robot.contains("[link]"));
    assert!(etc.join("sim.toml").is_file(), "the base it extends");
    assert!(root
        .path()
        .join("etc/systemd/system/vservo-link.service")
        .is_file());
    // The target starts this host's half only.
    let target =
        std::fs::read_to_string(root.path().join("etc/systemd/system/vservo.target")).unwrap();
    let wants = target
        .lines()
        .find_map(|l| l.strip_prefix("Wants="))
        .expect("Wants=");
    assert_eq!(
        wants,
        "vservo-drive.service vservo-link.service vservo-control.service"
    );
}
