//! Files that a run writes about itself (recordings, summaries): created mode 0640,
//! the owner and its group only, whatever the umask, and tightened to it if the file
//! was already there with a looser mode.

use anyhow::{Context, Result};
use std::fs::{File, OpenOptions, Permissions};
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::Path;

/// The mode of a run's files.
pub const MODE: u32 = 0o640;

/// Creates (or truncates) `path` with [`MODE`].
pub fn create(path: &Path) -> Result<File> {
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(MODE)
        .open(path)
        .with_context(|| format!("create {}", path.display()))?;
    file.set_permissions(Permissions::from_mode(MODE))
        .with_context(|| format!("set the mode of {}", path.display()))?;
    Ok(file)
}

/// Writes `text` to `path`, created with [`MODE`].
pub fn write(path: &Path, text: &str) -> Result<()> {
    use std::io::Write;
    create(path)?
        .write_all(text.as_bytes())
        .with_context(|| format!("write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_runs_file_is_0640_even_over_a_looser_one_and_a_lax_umask() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        std::fs::write(&path, "old").unwrap();
        std::fs::set_permissions(&path, Permissions::from_mode(0o666)).unwrap();
        write(&path, "{}\n").unwrap();
        let meta = std::fs::metadata(&path).unwrap();
        assert_eq!(meta.permissions().mode() & 0o777, MODE);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{}\n");
        let fresh = dir.path().join("run.mcap");
        drop(create(&fresh).unwrap());
        assert_eq!(
            std::fs::metadata(&fresh).unwrap().permissions().mode() & 0o777,
            MODE
        );
    }
}
