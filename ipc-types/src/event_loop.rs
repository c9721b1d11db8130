//! The event loop every WaitSet-driven process runs, and what tests check afterwards.

use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSet, WaitSetRunError, WaitSetRunResult};

/// How an event loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopEnd {
    /// SIGINT or SIGTERM.
    Signal,
    /// The callback asked to stop (it has recorded why).
    Stopped,
}

/// Runs `waitset` until SIGINT or SIGTERM arrives ([`crate::shutdown::requested`]) or
/// `on_event` returns [`CallbackProgression::Stop`]. A wait interrupted by any other
/// signal (SIGCONT after a SIGSTOP, SIGURG, ...) is only a wake-up.
pub fn run_until_signal(
    waitset: &WaitSet<ipc::Service>,
    mut on_event: impl FnMut(WaitSetAttachmentId<ipc::Service>) -> CallbackProgression,
) -> Result<LoopEnd, WaitSetRunError> {
    loop {
        if crate::shutdown::requested() {
            return Ok(LoopEnd::Signal);
        }
        match waitset.wait_and_process_once(&mut on_event)? {
            WaitSetRunResult::AllEventsHandled | WaitSetRunResult::Interrupt => {}
            WaitSetRunResult::StopRequest => return Ok(LoopEnd::Stopped),
            // iceoryx2's own flag; ours is set by the same signals.
            WaitSetRunResult::TerminationRequest => return Ok(LoopEnd::Signal),
        }
    }
}

/// [`run_until_signal`] with a callback that can fail: the first error stops the loop
/// and comes back as `Ok(Err(error))`; SIGINT or SIGTERM as `Ok(Ok(LoopEnd::Signal))`.
/// What every process's `main` runs, so that its wake-up is one fallible closure.
pub fn run_until_signal_or_error<E>(
    waitset: &WaitSet<ipc::Service>,
    mut on_event: impl FnMut(WaitSetAttachmentId<ipc::Service>) -> Result<(), E>,
) -> Result<Result<LoopEnd, E>, WaitSetRunError> {
    let mut failure = None;
    let end = run_until_signal(waitset, |id| match on_event(id) {
        Ok(()) => CallbackProgression::Continue,
        Err(e) => {
            failure = Some(e);
            CallbackProgression::Stop
        }
    })?;
    Ok(failure.map_or(Ok(end), Err))
}

/// Files in shared memory (`/dev/shm`) and iceoryx2's directory (`/tmp/iceoryx2`)
/// whose names carry `prefix`: what a deployment left behind.
pub fn resources_with_prefix(prefix: &str) -> Vec<String> {
    let mut found = vec![];
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        let mut stack = vec![std::path::PathBuf::from(dir)];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let path = e.path();
                if path.is_dir() {
                    stack.push(path);
                } else if e.file_name().to_string_lossy().contains(prefix) {
                    found.push(path.display().to_string());
                }
            }
        }
    }
    found
}
