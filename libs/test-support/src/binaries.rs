//! Where the repository and the workspace's built binaries are.

use std::path::{Path, PathBuf};

/// The repository's root (the workspace root), whatever crate the caller is in.
pub fn repo() -> &'static Path {
    // This crate is `libs/test-support`.
    static ROOT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ROOT.get_or_init(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .canonicalize()
            .unwrap_or_else(|e| panic!("the repository root: {e}"))
    })
}

/// The built binary `name` (`vservo`, `vs-drive`, ...) of the profile the caller was
/// built with: a test runs from `target/PROFILE/deps/`, an example from
/// `target/PROFILE/examples/`, and the binaries sit in `target/PROFILE/`.
/// `cargo test` builds the binaries only of the packages that have integration tests,
/// so the README's test command runs `cargo build --release --workspace --bins` first.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("this test's path: {e}"));
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .unwrap_or_else(|| panic!("{} is not under target/PROFILE/", exe.display()));
    let path = profile_dir.join(name);
    assert!(
        path.is_file(),
        "{} is not built: run `cargo build --release --workspace --bins` (or `cargo test --workspace`)",
        path.display()
    );
    path
}
