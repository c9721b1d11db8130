//! The exit assertions every command-line test makes.

use std::process::{Command, Output};

/// Panics, with `what` and the command's stdout and stderr, unless it exited 0.
#[track_caller]
pub fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Panics, with `what` and the command's output, if it exited 0; its stderr.
#[track_caller]
pub fn assert_failure(out: &Output, what: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "{what} should have failed\nstdout:\n{}\nstderr:\n{stderr}",
        String::from_utf8_lossy(&out.stdout),
    );
    stderr
}

/// Runs `cmd` to the end, asserts that it succeeded ([`assert_success`]), and returns
/// its output.
#[track_caller]
pub fn output_ok(cmd: &mut Command) -> Output {
    let what = format!("{cmd:?}");
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("could not start {what}: {e}"));
    assert_success(&out, &what);
    out
}
