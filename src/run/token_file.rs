//! The run's session token, left for the operator's `vservo rearm` on this machine:
//! `vs_ipc_types::session::token_file(prefix)`, mode 0600 (this user only), written
//! once the run holds its prefix's lock (so no other run writes it), and removed when
//! the run ends. A drive with a token re-arms only on a request that carries it, so a
//! user who cannot read the file cannot re-arm the robot.

use anyhow::{Context, Result};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;

/// The written file; removed on drop.
#[derive(Debug)]
pub struct TokenFile {
    path: PathBuf,
}

impl TokenFile {
    /// Writes `token` for `prefix`, replacing what an earlier run left.
    pub fn write(prefix: &str, token: u64) -> Result<Self> {
        let path = vs_ipc_types::session::token_file(prefix);
        // A file (or a link planted in its place) from before is removed, and the new
        // one created exclusively: nothing of another's is written through.
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e).with_context(|| format!("remove the old {}", path.display())),
        }
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&path)
            .with_context(|| format!("create {}", path.display()))?;
        writeln!(
            file,
            "{}={}",
            vs_ipc_types::session::SESSION_TOKEN_ENV,
            vs_ipc_types::session::format_token(token)
        )
        .with_context(|| format!("write {}", path.display()))?;
        Ok(Self { path })
    }
}

impl Drop for TokenFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn the_token_file_is_the_users_only_reads_back_and_goes_with_the_run() {
        let prefix = format!("vs_token_test_{}_", std::process::id());
        let path = vs_ipc_types::session::token_file(&prefix);
        std::fs::write(&path, "stale").unwrap();
        let f = TokenFile::write(&prefix, 0xfeed).unwrap();
        let meta = std::fs::metadata(&path).unwrap();
        assert_eq!(meta.permissions().mode() & 0o777, 0o600);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(vs_ipc_types::session::parse_token_file(&text), Ok(0xfeed));
        drop(f);
        assert!(!path.exists());
    }
}
