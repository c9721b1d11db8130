//! The session token: which control process the drive obeys.
//!
//! The command service has one publisher slot, and the drive acts on whatever the
//! holder of that slot publishes. A `vs-control` started by hand on the same prefix
//! would take the slot and drive the robot while the supervised one crash-loops for
//! want of it. `vservo run` therefore draws a random token for each run and gives it to
//! the control and drive processes it starts, in the environment variable
//! [`SESSION_TOKEN_ENV`] (not on the command line, where `ps` shows it). Control
//! stamps it on every command; a drive that has a token refuses, counts and logs every
//! command without it. A process started without the variable has token 0: such a
//! drive (under systemd, say) accepts any command and logs each new publisher.

/// The environment variable that carries the token, as 16 hexadecimal digits.
pub const SESSION_TOKEN_ENV: &str = "VSERVO_SESSION_TOKEN";

/// The token from [`SESSION_TOKEN_ENV`]: `Ok(0)` when it is not set, an error naming
/// the variable when it is set but is not a non-zero hexadecimal `u64`.
pub fn token_from_env() -> Result<u64, String> {
    match std::env::var(SESSION_TOKEN_ENV) {
        Err(std::env::VarError::NotPresent) => Ok(0),
        Err(e) => Err(format!("{SESSION_TOKEN_ENV}: {e}")),
        Ok(s) => match u64::from_str_radix(s.trim(), 16) {
            Ok(0) | Err(_) => Err(format!(
                "{SESSION_TOKEN_ENV} must be a non-zero hexadecimal u64, got {s:?}"
            )),
            Ok(t) => Ok(t),
        },
    }
}

/// A fresh random non-zero token, from the kernel's random source.
pub fn new_token() -> std::io::Result<u64> {
    let mut bytes = [0u8; 8];
    loop {
        // SAFETY: `bytes` is a valid, writable buffer of its length.
        let n = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(e);
        }
        if n as usize == bytes.len() {
            let t = u64::from_le_bytes(bytes);
            if t != 0 {
                return Ok(t);
            }
        }
    }
}

/// Where `vservo run` leaves its token for the operator's `vservo rearm` on the same
/// machine (mode 0600, the run's user only; removed when the run ends). Under
/// systemd the token is in `/run/vservo/session.env` instead.
pub fn token_file(prefix: &str) -> std::path::PathBuf {
    run_file(prefix, "token")
}

/// `/tmp/vservo-run-PREFIX.EXTENSION`, with every character of the prefix that is not
/// a letter, a digit, `_`, `-` or `.` replaced by `_`: the files a run keeps beside
/// iceoryx2's `/tmp/iceoryx2` (its lock, its token).
pub fn run_file(prefix: &str, extension: &str) -> std::path::PathBuf {
    let safe: String = prefix
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    std::path::PathBuf::from(format!("/tmp/vservo-run-{safe}.{extension}"))
}

/// The token in a token file's text: a line `VSERVO_SESSION_TOKEN=HEX` (the form
/// systemd's `EnvironmentFile=` reads), or the bare hexadecimal token.
pub fn parse_token_file(text: &str) -> Result<u64, String> {
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .ok_or("no token in it")?;
    let value = line
        .strip_prefix(SESSION_TOKEN_ENV)
        .and_then(|r| r.trim_start().strip_prefix('='))
        .unwrap_or(line)
        .trim();
    match u64::from_str_radix(value, 16) {
        Ok(0) | Err(_) => Err(format!(
            "not {SESSION_TOKEN_ENV}=HEX with a non-zero hexadecimal u64"
        )),
        Ok(t) => Ok(t),
    }
}

/// The token as [`SESSION_TOKEN_ENV`] carries it.
pub fn format_token(token: u64) -> String {
    format!("{token:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_file_reads_in_either_form_and_refuses_garbage() {
        assert_eq!(parse_token_file("VSERVO_SESSION_TOKEN=00ff\n"), Ok(0xff));
        assert_eq!(parse_token_file("# run 7\n  abc \n"), Ok(0xabc));
        assert!(parse_token_file("").is_err());
        assert!(parse_token_file("VSERVO_SESSION_TOKEN=0").is_err());
        assert!(parse_token_file("VSERVO_SESSION_TOKEN=xyz").is_err());
        assert_eq!(
            token_file("a/b c_"),
            std::path::PathBuf::from("/tmp/vservo-run-a_b_c_.token")
        );
    }
}
