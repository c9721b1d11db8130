//! Which signals stop a process: SIGINT and SIGTERM, and nothing else.
//!
//! iceoryx2 installs a handler for many harmless signals (SIGCONT, SIGURG, SIGUSR1,
//! ...), so a sleep or a WaitSet wait is interrupted (`EINTR`) by any of them, and its
//! own "termination requested" flag holds only the *last* signal: a SIGCONT right
//! after a SIGTERM hides the SIGTERM. The pipeline's processes used to treat every
//! interrupted wait as a stop request, so a SIGCONT (after a SIGSTOP, or sent by a
//! job-control shell) ended them with status 0, which systemd does not restart.
//!
//! [`install`] puts this process's own handler on SIGINT and SIGTERM, which sets a
//! flag that nothing else clears, and ignores SIGHUP (whose default action would kill
//! the process: a closed terminal or `systemctl reload` must not stop the robot's
//! pipeline) and SIGXFSZ (a file-size limit is then a write error, not a kill). The loops then ask [`requested`] after every wake-up, and an
//! interrupted wait is just a wake-up.

use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::time::Duration;

static REQUESTED: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop_signal(signal: libc::c_int) {
    // Only async-signal-safe work: two atomic stores.
    SIGNAL.store(signal, Ordering::SeqCst);
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Why the signal policy could not be installed.
#[derive(Debug, thiserror::Error)]
#[error("install the handler for signal {signal}: {source}")]
pub struct InstallError {
    /// The signal number.
    pub signal: libc::c_int,
    /// The OS error.
    pub source: std::io::Error,
}

fn set_action(signal: libc::c_int, handler: libc::sighandler_t) -> Result<(), InstallError> {
    // SAFETY: a zeroed sigaction with an empty mask is valid; the handler is either
    // SIG_IGN or an `extern "C" fn(c_int)` that only stores atomics.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = handler;
        libc::sigemptyset(&mut action.sa_mask);
        action.sa_flags = 0;
        if libc::sigaction(signal, &action, std::ptr::null_mut()) != 0 {
            return Err(InstallError {
                signal,
                source: std::io::Error::last_os_error(),
            });
        }
    }
    Ok(())
}

/// Makes SIGINT and SIGTERM (only) request a stop, and SIGHUP harmless. Call it once,
/// first thing in `main`, before any node exists: iceoryx2 installs its handlers the
/// first time it is used, and this call makes that happen now, so that its handlers
/// cannot later replace these.
pub fn install() -> Result<(), InstallError> {
    // iceoryx2's signal handler is a lazily created singleton whose creation installs
    // handlers for SIGINT and SIGTERM among others: create it first.
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let handler = on_stop_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    set_action(libc::SIGINT, handler)?;
    set_action(libc::SIGTERM, handler)?;
    set_action(libc::SIGHUP, libc::SIG_IGN)?;
    // A file-size limit (`ulimit -f`, `LimitFSIZE=`) makes a write fail with EFBIG, an
    // error the process handles (the supervisor then stops the robot in order),
    // instead of killing it on the spot.
    set_action(libc::SIGXFSZ, libc::SIG_IGN)?;
    Ok(())
}

/// Whether SIGINT or SIGTERM has arrived since [`install`].
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// The signal that requested the stop, if any.
pub fn signal() -> Option<libc::c_int> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Sleeps for `duration` on `node`; returns `false` once a stop is requested. A wait
/// cut short by any other signal returns `true` early: the caller's loop simply
/// wakes up once more.
pub fn sleep(node: &Node<ipc::Service>, duration: Duration) -> bool {
    if requested() {
        return false;
    }
    let _ = node.wait(duration);
    !requested()
}

/// Sleeps on `node` until `deadline`, through any wake-up by a harmless signal;
/// returns `false` once a stop is requested.
pub fn sleep_until(node: &Node<ipc::Service>, deadline: std::time::Instant) -> bool {
    loop {
        let now = std::time::Instant::now();
        if now >= deadline {
            return !requested();
        }
        if !sleep(node, deadline - now) {
            return false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmless_signals_do_not_request_a_stop_and_sigterm_does() {
        install().unwrap();
        for s in [libc::SIGCONT, libc::SIGURG, libc::SIGWINCH, libc::SIGHUP] {
            // SAFETY: raising a signal at this process, whose action is set.
            unsafe { libc::raise(s) };
            assert!(!requested(), "signal {s} requested a stop");
        }
        // SAFETY: as above; SIGTERM's handler only sets the flag.
        unsafe { libc::raise(libc::SIGTERM) };
        assert!(requested());
        assert_eq!(signal(), Some(libc::SIGTERM));
    }
}
