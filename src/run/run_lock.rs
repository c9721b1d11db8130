//! One `vservo run` per iceoryx2 prefix on a machine. A second run on the prefix of
//! one that is running would join its services: its processes compete with the
//! first run's for the publisher slots and the subscriber places, and it died with
//! `ExceedsMaxSupportedSubscribers` or "drive exited during start-up", naming no
//! active run. So the supervisor takes an exclusive `flock` on
//! `/tmp/vservo-run-<prefix>.lock` before it touches shared memory; a second run is
//! refused at once, naming the first (its pid and deployment file) and the flag for
//! another prefix. The kernel releases the lock when its holder exits, however it
//! exits (SIGKILL too); the file stays, as lock files do (removing it would let a
//! third run lock a new file while a second still holds the old one).

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};

/// Where a prefix's lock lives: beside iceoryx2's own `/tmp/iceoryx2`.
pub fn lock_path(prefix: &str) -> PathBuf {
    vs_ipc_types::session::run_file(prefix, "lock")
}

/// Another run holds the prefix.
#[derive(Debug, thiserror::Error)]
#[error("another vservo run is active on the iceoryx2 prefix {prefix:?} ({holder}): stop it first, or start this run beside it on a prefix of its own with --prefix {suggestion}")]
pub struct RunActive {
    /// The prefix.
    pub prefix: String,
    /// Who holds it, as its lock file says.
    pub holder: String,
    /// A prefix to use instead.
    pub suggestion: String,
}

/// The held lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

impl RunLock {
    /// Takes the lock of `prefix` for the run of `config`, or says who holds it.
    pub fn acquire(prefix: &str, config: &Path) -> anyhow::Result<Self> {
        let path = lock_path(prefix);
        // Another user's lock is read-only to this one; `flock` needs no write access.
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .or_else(|_| File::open(&path))
            .map_err(|e| anyhow::anyhow!("open the run lock {}: {e}", path.display()))?;
        // SAFETY: a valid descriptor that `file` owns for the call.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let err = std::io::Error::last_os_error();
            if err.raw_os_error() != Some(libc::EWOULDBLOCK) {
                anyhow::bail!("lock {}: {err}", path.display());
            }
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = match holder.trim() {
                "" => "its lock file says no more".to_string(),
                h => h.to_string(),
            };
            return Err(RunActive {
                prefix: prefix.to_owned(),
                holder,
                suggestion: format!("{}{}_", prefix, std::process::id()),
            }
            .into());
        }
        // Best effort: a read-only lock still locks, and only the message would lack.
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = write!(
            file,
            "pid {}, deployment {}",
            std::process::id(),
            config.display()
        );
        Ok(Self { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_prefix_is_refused_naming_the_holder_and_released_on_drop() {
        let prefix = format!("vs_lock_test_{}_", std::process::id());
        let first = RunLock::acquire(&prefix, Path::new("configs/sim.toml")).unwrap();
        // A second open file description, as a second process would have.
        let e = RunLock::acquire(&prefix, Path::new("other.toml")).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains(&format!("pid {}", std::process::id())),
            "{message}"
        );
        assert!(message.contains("configs/sim.toml"), "{message}");
        assert!(message.contains("--prefix"), "{message}");
        assert!(e.downcast_ref::<RunActive>().is_some());
        drop(first);
        let again = RunLock::acquire(&prefix, Path::new("other.toml")).unwrap();
        drop(again);
        let _ = std::fs::remove_file(lock_path(&prefix));
    }

    #[test]
    fn a_prefix_becomes_a_file_name_in_tmp() {
        assert_eq!(
            lock_path("a/b c_"),
            PathBuf::from("/tmp/vservo-run-a_b_c_.lock")
        );
    }
}
