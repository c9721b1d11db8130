//! The repository stands on its own: a `git clone` into an empty directory, with
//! nothing beside it, holds every file that its tests, benches, examples and README
//! commands read. CI checks out the repository with other folders beside it, which
//! would hide a path that leaves the repository.
//!
//! A clone differs from this checkout only by what git does not track, so the test
//! checks exactly that, without building the workspace a second time:
//! - no tracked file refers to the `shared` folder beside the checkout (where the
//!   project's source material lives, outside the repository);
//! - no file that git does not track (untracked or ignored) lies in the folders the
//!   tests and commands read (`data/`, `configs/`, `deploy/`, `scripts/`, `docs/`,
//!   `tests/`, `examples/`, and every crate's source, tests, benches and examples);
//! - every repository path that the README, `docs/` or a test, bench or example names
//!   (`data/...`, `configs/...`, `deploy/...`, `scripts/...`) is in the clone.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;
use vs_test_support::{assert_success, repo};

fn git(args: &[&str], dir: &Path) -> String {
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("git {args:?}: {e}"));
    assert_success(&out, &format!("git {args:?}"));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The repository paths under the folders that commands read, named in `text`.
fn named_paths(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for root in ["data/", "configs/", "deploy/", "scripts/"] {
        let mut rest = text;
        while let Some(i) = rest.find(root) {
            let before = rest[..i].chars().last();
            let tail = &rest[i..];
            let end = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || "/._-".contains(c)))
                .unwrap_or(tail.len());
            let path = tail[..end].trim_end_matches(['.', '/']);
            // A path of the repository, not a part of another path (`out/data/...`)
            // or a pattern (`configs/*.toml`, `$D/left01.jpg` after a variable).
            let standalone =
                before.is_none_or(|c| !(c.is_ascii_alphanumeric() || "/._-$".contains(c)));
            if standalone && path.contains('.') && !tail[end..].starts_with(['*', '{', '$']) {
                out.insert(path.to_owned());
            }
            rest = &tail[end.max(1)..];
        }
    }
    out
}

#[test]
fn a_fresh_clone_with_nothing_beside_it_holds_every_file_that_commands_read() {
    let inside = Command::new("git")
        .args(["rev-parse", "--is-inside-work-tree"])
        .current_dir(repo())
        .output();
    if !inside.as_ref().is_ok_and(|o| o.status.success()) {
        println!("SKIPPED: not a git checkout, or git is missing ({inside:?})");
        return;
    }
    let empty = tempfile::tempdir().unwrap();
    let clone = empty.path().join("vservo");
    git(
        &[
            "clone",
            "--quiet",
            "--no-hardlinks",
            &repo().to_string_lossy(),
            &clone.to_string_lossy(),
        ],
        empty.path(),
    );
    let beside: Vec<_> = std::fs::read_dir(empty.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(
        beside,
        vec![std::ffi::OsString::from("vservo")],
        "the clone has nothing beside it"
    );

    // Nothing tracked points out of the repository. (The pattern is built, so that
    // this file does not hold the path it looks for.)
    let outside = format!("../{}", "shared");
    let grep = Command::new("git")
        .args(["grep", "-n", "-I", &outside, "--", "."])
        .current_dir(&clone)
        .output()
        .unwrap();
    let hits = String::from_utf8_lossy(&grep.stdout);
    assert!(
        hits.trim().is_empty(),
        "tracked files refer to {outside}:\n{hits}"
    );

    // What this checkout has and a clone would not: files git does not track, in the
    // folders that tests and commands read.
    let untracked = git(&["ls-files", "--others", "-z"], repo());
    let read_from = [
        "data/",
        "configs/",
        "deploy/",
        "scripts/",
        "docs/",
        "tests/",
        "examples/",
        "geometry/",
        "ipc-types/",
        "libs/",
        "processes/",
        "src/",
    ];
    let lacking: Vec<&str> = untracked
        .split('\0')
        .filter(|p| read_from.iter().any(|r| p.starts_with(r)))
        .filter(|p| !p.contains("/target/") && !p.ends_with(".orig") && !p.ends_with('~'))
        .collect();
    assert!(
        lacking.is_empty(),
        "files that tests or commands may read, but that git does not track (a clone lacks them):\n{}",
        lacking.join("\n")
    );

    // Every repository path that the documentation and the tests name is in the clone.
    let tracked = git(&["ls-files", "-z"], &clone);
    let mut named = BTreeSet::new();
    for file in tracked.split('\0').filter(|f| {
        f.ends_with(".md")
            || (f.ends_with(".rs")
                && ["/tests/", "/benches/", "/examples/"]
                    .iter()
                    .any(|d| format!("/{f}").contains(d)))
    }) {
        if let Ok(text) = std::fs::read_to_string(clone.join(file)) {
            for path in named_paths(&text) {
                named.insert((path, file.to_owned()));
            }
        }
    }
    assert!(
        named
            .iter()
            .any(|(p, _)| p == "data/stereo-chessboard/intrinsics.yml"),
        "the README's two-view command names the rig's calibration"
    );
    let missing: Vec<String> = named
        .iter()
        .filter(|(p, _)| !clone.join(p).exists())
        .map(|(p, f)| format!("{p} (named in {f})"))
        .collect();
    assert!(
        missing.is_empty(),
        "named but not in the clone:\n{}",
        missing.join("\n")
    );
}

#[test]
fn named_paths_are_the_repository_paths_a_text_names() {
    let text = "see `data/stereo-chessboard/left01.jpg`, out/data/x.png, configs/*.toml and configs/sim.toml.";
    let got: Vec<String> = named_paths(text).into_iter().collect();
    assert_eq!(
        got,
        ["configs/sim.toml", "data/stereo-chessboard/left01.jpg"]
    );
}

/// CI runs `.ci/run` on a fresh machine, where nothing was built before. The
/// pipeline tests start the process binaries, and `cargo test` builds the binaries
/// only of the packages that have integration tests (the camera and vision have
/// none), so the test command must build every binary before it tests.
#[test]
fn ci_runs_exactly_the_readmes_test_command_and_it_builds_every_binary_first() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let ci = std::fs::read_to_string(repo().join(".ci/run")).unwrap();
    let ci_command = ci
        .lines()
        .rfind(|l| !l.trim().is_empty())
        .expect(".ci/run has a command");
    let test_command = readme
        .lines()
        .find(|l| l.contains("cargo test"))
        .expect("the README shows the test command");
    assert_eq!(
        ci_command, test_command,
        ".ci/run must run the README's test command"
    );
    let build = test_command.find("cargo build --release --workspace --bins");
    let test = test_command.find("cargo test --workspace --release");
    assert!(
        matches!((build, test), (Some(b), Some(t)) if b < t),
        "the test command must build every binary before `cargo test`: {test_command}"
    );
}
