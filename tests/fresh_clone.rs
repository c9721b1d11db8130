//! The repository stands on its own: a `git clone` into an empty directory, with
//! nothing beside it, holds every file that its tests, benches, examples and README
//! commands read. CI checks out the repository with other folders beside it, which
//! would hide a path that leaves the repository; this test clones the committed
//! state into a fresh temporary directory and runs from there:
//! - no tracked file refers to the `shared` folder beside the checkout (where the
//!   project's source material lives, outside the repository);
//! - the tests that read the real stereo data, and the README's `score_stereo`
//!   example, pass in the clone.
//!
//! The clone builds in its own target folder (`target/fresh-clone`, kept between runs):
//! several minutes the first time.

use std::path::Path;
use std::process::Command;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn git(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn a_fresh_clone_with_nothing_beside_it_runs_the_tests_that_read_data() {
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
    let out = Command::new("git")
        .args(["clone", "--quiet", "--no-hardlinks"])
        .arg(repo())
        .arg(&clone)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "git clone: {}",
        String::from_utf8_lossy(&out.stderr)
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
    let grep = git(&["grep", "-n", "-I", &outside, "--", "."], &clone);
    let hits = String::from_utf8_lossy(&grep.stdout);
    assert!(
        hits.trim().is_empty(),
        "tracked files refer to {outside}:\n{hits}"
    );
    for data in [
        "data/stereo-chessboard/left01.jpg",
        "data/stereo-chessboard/intrinsics.yml",
        "data/stereo-chessboard/README.md",
    ] {
        assert!(clone.join(data).is_file(), "{data} is not in the clone");
    }

    let target = repo().join("target/fresh-clone");
    let cargo = |args: &[&str]| {
        let out = Command::new(env!("CARGO"))
            .args(args)
            .current_dir(&clone)
            .env("CARGO_TARGET_DIR", &target)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "cargo {} in the clone:\n{}\n{}",
            args.join(" "),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    cargo(&[
        "test",
        "--release",
        "-p",
        "vs-vision",
        "--test",
        "real_stereo",
        "--test",
        "rotated_stereo",
        "--test",
        "bad_input",
        "--test",
        "frame",
        "--test",
        "saddle_grid",
    ]);
    let table = cargo(&[
        "run",
        "--release",
        "-p",
        "vs-vision",
        "--example",
        "score_stereo",
    ]);
    assert!(
        table.contains("| 25 | yes |"),
        "score_stereo in the clone:\n{table}"
    );
}
