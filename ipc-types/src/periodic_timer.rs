//! A fixed-rate tick source for a WaitSet: a Linux `timerfd` on `CLOCK_MONOTONIC`.
//!
//! iceoryx2's own `attach_interval` cannot hold a 1 kHz rate: its reactor waits with
//! `epoll_wait`, whose timeout it rounds up to the next millisecond, so a 1 ms
//! interval wakes up to a millisecond late and a third of the drive's ticks ran over
//! half a period late (measured: 15,046 of 44,168 in a default run). A timerfd
//! attached as a notification wakes the WaitSet at the timer's expiry, with the
//! kernel's high-resolution timer, and its phase never drifts: tick `k` is due at
//! [`PeriodicTimer::first_expiry_ns`]` + k T`.

use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;
use std::time::Duration;

/// A periodic timer whose expiries wake a WaitSet (`attach_notification`).
#[derive(Debug)]
pub struct PeriodicTimer {
    fd: FileDescriptor,
    first_expiry_ns: u64,
}

impl PeriodicTimer {
    /// A timer that expires every `period`, the first time one period from now.
    pub fn new(period: Duration) -> std::io::Result<Self> {
        let period_ns = u64::try_from(period.as_nanos())
            .ok()
            .filter(|&p| p > 0)
            .ok_or_else(|| std::io::Error::other("the period must be positive and finite"))?;
        // SAFETY: plain system calls; the fd is owned by `FileDescriptor` from here on.
        let raw = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
            )
        };
        if raw < 0 {
            return Err(std::io::Error::last_os_error());
        }
        let fd = FileDescriptor::new(raw)
            .ok_or_else(|| std::io::Error::other("timerfd is not a valid descriptor"))?;
        let first_expiry_ns = crate::monotonic_ns() + period_ns;
        let ts = |ns: u64| libc::timespec {
            tv_sec: (ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (ns % 1_000_000_000) as libc::c_long,
        };
        let spec = libc::itimerspec {
            it_interval: ts(period_ns),
            it_value: ts(first_expiry_ns),
        };
        // SAFETY: a valid timerfd and a valid itimerspec.
        let rc = unsafe {
            libc::timerfd_settime(raw, libc::TFD_TIMER_ABSTIME, &spec, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(Self {
            fd,
            first_expiry_ns,
        })
    }

    /// When the first expiry is due, ns of the monotonic clock: the origin of the
    /// tick schedule ([`crate::TickCounter`]).
    pub fn first_expiry_ns(&self) -> u64 {
        self.first_expiry_ns
    }

    /// Consumes the expiries since the last call; 0 if none (a wake-up for another
    /// attachment).
    pub fn take_expirations(&self) -> u64 {
        let mut count = 0u64;
        // SAFETY: reads 8 bytes into a u64 from a descriptor we own.
        let n = unsafe {
            libc::read(
                self.fd.native_handle(),
                (&mut count as *mut u64).cast(),
                std::mem::size_of::<u64>(),
            )
        };
        if n == 8 {
            count
        } else {
            0
        }
    }
}

impl FileDescriptorBased for PeriodicTimer {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for PeriodicTimer {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_expires_at_its_rate_and_reads_zero_in_between() {
        let t = PeriodicTimer::new(Duration::from_millis(2)).unwrap();
        assert_eq!(t.take_expirations(), 0);
        std::thread::sleep(Duration::from_millis(21));
        // About 10 expiries; the sleep may overrun on a busy machine, never underrun.
        let n = t.take_expirations();
        assert!(n >= 10, "{n}");
        assert_eq!(t.take_expirations(), 0);
        assert!(PeriodicTimer::new(Duration::ZERO).is_err());
    }
}
