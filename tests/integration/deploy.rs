//! The systemd deployment: `deploy/install.sh --root DIR` installs binaries, units, the
//! deployment file and a rendered desired image; the units carry what iceoryx2 and a
//! robot need; a bad deployment file installs nothing; each host of a split pipeline
//! starts exactly its own processes; a second install keeps the goal image and
//! replaces another deployment only when told, disabling what it no longer runs.

use std::collections::{BTreeSet, VecDeque};
use std::path::Path;
use std::process::{Command, Output};
use vs_test_support::repo;
use vs_test_support::{assert_failure, assert_success};

/// `deploy/install.sh --root ROOT ARGS`, run from the repository.
fn install(root: &Path, args: &[&str]) -> Output {
    Command::new("bash")
        .arg(repo().join("deploy/install.sh"))
        .args(args)
        .arg("--root")
        .arg(root)
        .current_dir(repo())
        .output()
        .unwrap()
}

/// A fresh `deploy/install.sh --root DIR` (with the default deployment file).
fn installed_root() -> tempfile::TempDir {
    let root = tempfile::tempdir().unwrap();
    assert_success(&install(root.path(), &[]), "the command");
    root
}

/// The units that starting `vservo.target` starts: its `Wants=`, `Requires=`,
/// `BindsTo=` and `Requisite=`, and theirs, over the installed unit files.
fn started_by_target(root: &Path) -> BTreeSet<String> {
    let dir = root.join("etc/systemd/system");
    let mut seen = BTreeSet::new();
    let mut queue = VecDeque::from(["vservo.target".to_string()]);
    while let Some(unit) = queue.pop_front() {
        if !seen.insert(unit.clone()) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(dir.join(&unit)) else {
            continue; // a system unit (network-online.target)
        };
        for line in text.lines() {
            let Some((key, value)) = line.split_once('=') else {
                continue;
            };
            if ["Wants", "Requires", "BindsTo", "Requisite"].contains(&key.trim()) {
                queue.extend(value.split_whitespace().map(String::from));
            }
        }
    }
    seen
}

/// The processes among `units` (`vservo-NAME.service` of a process).
fn processes(units: &BTreeSet<String>) -> BTreeSet<String> {
    units
        .iter()
        .filter_map(|u| u.strip_prefix("vservo-")?.strip_suffix(".service"))
        .filter(|p| *p != "session")
        .map(String::from)
        .collect()
}

fn set(items: &[&str]) -> BTreeSet<String> {
    items.iter().map(|s| s.to_string()).collect()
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
    // No long-lived token: the session unit draws one into /run at every start, and
    // the control and drive units require it and read it.
    assert!(!root.path().join("etc/vservo/session.env").exists());
    let session = std::fs::read_to_string(
        root.path()
            .join("etc/systemd/system/vservo-session.service"),
    )
    .unwrap();
    assert!(session
        .contains("ExecStart=/usr/local/bin/vservo session-token --out /run/vservo/session.env"));
    assert!(
        session.contains("PartOf=vservo.target") && session.contains("RuntimeDirectory=vservo")
    );
    for p in ["drive", "control"] {
        let unit = std::fs::read_to_string(
            root.path()
                .join(format!("etc/systemd/system/vservo-{p}.service")),
        )
        .unwrap();
        for line in [
            "EnvironmentFile=/run/vservo/session.env",
            "Requires=vservo-session.service",
            "After=vservo-session.service",
        ] {
            assert!(unit.contains(line), "vservo-{p} lacks {line}");
        }
    }
    // The command the session unit runs writes a token that the processes read.
    let dir = tempfile::tempdir().unwrap();
    let env = dir.path().join("session.env");
    let out = Command::new(root.path().join("usr/local/bin/vservo"))
        .args(["session-token", "--out"])
        .arg(&env)
        .output()
        .unwrap();
    assert_success(&out, "vservo session-token");
    let text = std::fs::read_to_string(&env).unwrap();
    assert!(
        vs_ipc_types::session::parse_token_file(&text).is_ok(),
        "{text:?}"
    );
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&env).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640, "session.env mode {mode:o}");
    let png = std::fs::read(root.path().join("etc/vservo/desired.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // One host runs all four; the link only where the file has [link].
    let target =
        std::fs::read_to_string(root.path().join("etc/systemd/system/vservo.target")).unwrap();
    assert!(
        target.contains("\nWants=vservo-session.service vservo-drive.service vservo-camera.service vservo-vision.service vservo-control.service\n"),
        "{target}"
    );
    assert!(!root
        .path()
        .join("etc/systemd/system/vservo-link.service")
        .exists());
    for p in ["drive", "camera", "vision", "control"] {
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
        let units: Vec<_> = ["drive", "camera", "vision", "control", "session"]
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
    let two_host = tempfile::tempdir().unwrap();
    assert_success(
        &install(
            two_host.path(),
            &["--config", "configs/two-host-robot.toml"],
        ),
        "install the robot's half",
    );
    for p in ["camera", "vision", "control", "drive", "session", "link"] {
        let root = if p == "link" { &two_host } else { &root };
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
            "ProtectHome=yes",
        ] {
            assert!(installed.contains(needed), "{unit} lacks {needed}");
        }
        if p == "session" {
            continue; // it touches no shared memory
        }
        for needed in ["ReadWritePaths=/tmp", "RemoveIPC=no"] {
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
    assert_success(
        &install(root.path(), &["--config", "configs/two-host-robot.toml"]),
        "the command",
    );
    let etc = root.path().join("etc/vservo");
    let robot = std::fs::read_to_string(etc.join("robot.toml")).unwrap();
    assert!(robot.contains("extends = \"sim.toml\"") && robot.contains("[link]"));
    assert!(etc.join("sim.toml").is_file(), "the base it extends");
    assert!(root
        .path()
        .join("etc/systemd/system/vservo-link.service")
        .is_file());
}

/// Issue 29, defect 3: the units of each half, installed into a root of its own; the
/// closure of what `vservo.target` wants and requires holds exactly that host's
/// processes (the units used to want each other: control wanted vision, vision the
/// camera, the camera the drive, so every host started all four).
#[test]
fn each_hosts_install_starts_exactly_its_own_processes() {
    for (config, expected) in [
        (
            "configs/two-host-robot.toml",
            &["drive", "link", "control"][..],
        ),
        (
            "configs/two-host-vision.toml",
            &["link", "camera", "vision"][..],
        ),
        (
            "configs/sim.toml",
            &["drive", "camera", "vision", "control"][..],
        ),
    ] {
        let root = tempfile::tempdir().unwrap();
        assert_success(&install(root.path(), &["--config", config]), config);
        let started = started_by_target(root.path());
        eprintln!("{config}: vservo.target starts {started:?}");
        assert_eq!(processes(&started), set(expected), "{config}");
        let session = started.contains("vservo-session.service");
        assert_eq!(
            session,
            expected.contains(&"control") || expected.contains(&"drive"),
            "{config}"
        );
        // No unit of another host's process is even installed.
        for p in ["drive", "camera", "vision", "control", "link"] {
            let unit = root
                .path()
                .join(format!("etc/systemd/system/vservo-{p}.service"));
            assert_eq!(unit.exists(), expected.contains(&p), "{config}: {p}");
        }
    }
}

/// Issue 29, defect 5: install twice, in each order. A second install without
/// `--desired` keeps the goal image (a real robot's photograph); without `--config` it
/// keeps the deployment; with another `--config` it is refused and changes nothing,
/// and with `--replace-config` too it replaces the deployment and removes the units
/// the new file no longer runs.
#[test]
fn install_twice_keeps_the_goal_image_and_replaces_a_deployment_only_when_told() {
    let files = |root: &Path| -> Vec<(String, Vec<u8>)> {
        let mut v = vec![];
        for dir in ["etc/vservo", "etc/systemd/system"] {
            let mut names: Vec<_> = std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            for n in names {
                v.push((
                    format!("{dir}/{n}"),
                    std::fs::read(root.join(dir).join(&n)).unwrap(),
                ));
            }
        }
        v
    };
    // A PNG that no render gives: the goal "photograph".
    let photo = std::fs::read(repo().join("docs/run-trajectory.png")).unwrap();
    for (first, second, first_runs, second_runs) in [
        (
            "configs/sim.toml",
            "configs/two-host-robot.toml",
            &["drive", "camera", "vision", "control"][..],
            &["drive", "link", "control"][..],
        ),
        (
            "configs/two-host-vision.toml",
            "configs/sim.toml",
            &["link", "camera", "vision"][..],
            &["drive", "camera", "vision", "control"][..],
        ),
    ] {
        let root = tempfile::tempdir().unwrap();
        let r = root.path();
        let goal = r.join("goal.png");
        std::fs::write(&goal, &photo).unwrap();
        assert_success(
            &install(
                r,
                &["--config", first, "--desired", &goal.to_string_lossy()],
            ),
            first,
        );
        assert_eq!(
            std::fs::read(r.join("etc/vservo/desired.png")).unwrap(),
            photo
        );
        // An upgrade: the same again, without --desired, and without --config.
        assert_success(&install(r, &["--config", first]), "again with --config");
        assert_success(&install(r, &[]), "again without --config");
        assert_eq!(
            std::fs::read(r.join("etc/vservo/desired.png")).unwrap(),
            photo,
            "{first}: the goal image was replaced"
        );
        assert_eq!(processes(&started_by_target(r)), set(first_runs));
        // Another deployment: refused, nothing changed.
        let before = files(r);
        let out = install(r, &["--config", second]);
        assert_failure(&out, "another deployment without --replace-config");
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(said.contains("--replace-config"), "{said}");
        assert!(
            files(r) == before,
            "{first} then {second}: a refused install changed files"
        );
        // Told: replaced, the units it no longer runs removed, the goal image kept; a
        // unit of the operator's own that is named like ours is left alone.
        let own = r.join("etc/systemd/system/vservo-backup.service");
        std::fs::write(&own, "[Service]\nExecStart=/bin/true\n").unwrap();
        let out = install(r, &["--config", second, "--replace-config"]);
        assert!(own.is_file(), "the operator's own unit was removed");
        assert_success(&out, "with --replace-config");
        let installed = std::fs::read(r.join("etc/vservo/robot.toml")).unwrap();
        assert_eq!(installed, std::fs::read(repo().join(second)).unwrap());
        assert_eq!(
            processes(&started_by_target(r)),
            set(second_runs),
            "{first} then {second}"
        );
        for p in ["drive", "camera", "vision", "control", "link"] {
            let unit = r.join(format!("etc/systemd/system/vservo-{p}.service"));
            assert_eq!(
                unit.exists(),
                second_runs.contains(&p),
                "{first} then {second}: {p}"
            );
        }
        assert_eq!(
            std::fs::read(r.join("etc/vservo/desired.png")).unwrap(),
            photo
        );
    }
}
