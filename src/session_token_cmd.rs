//! `vservo session-token --out FILE`: draws a new session token into FILE as
//! `VSERVO_SESSION_TOKEN=HEX` (systemd's `EnvironmentFile=` form), mode 0640, written
//! whole or not at all (a temporary file renamed over it). `vservo-session.service`
//! runs it each time the pipeline starts, so that the token is new for every run under
//! systemd too, and lives in `/run` (gone at shutdown).

use anyhow::{Context, Result};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// Writes a fresh token to `out`.
pub fn run(out: &Path) -> Result<()> {
    let token = vs_ipc_types::session::new_token().context("draw the session token")?;
    let name = out
        .file_name()
        .with_context(|| format!("{} is not a file name", out.display()))?;
    let tmp = out.with_file_name(format!(
        ".{}.{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o640)
        .open(&tmp)
        .with_context(|| format!("create {}", tmp.display()))?;
    writeln!(
        f,
        "{}={}",
        vs_ipc_types::session::SESSION_TOKEN_ENV,
        vs_ipc_types::session::format_token(token)
    )
    .and_then(|()| f.sync_all())
    .with_context(|| format!("write {}", tmp.display()))?;
    std::fs::rename(&tmp, out).with_context(|| format!("rename to {}", out.display()))?;
    eprintln!("session token: new, in {}", out.display());
    Ok(())
}
