//! `[supervisor] realtime = true`: SCHED_FIFO priorities and CPU affinity for control
//! and the drive, the two fixed-rate loops that move the robot.
//!
//! The supervisor applies them in the forked child before exec
//! ([`RealtimeSettings::apply_to_this_process`]), so that every thread the process
//! creates inherits them. Whether they are permitted (root, `CAP_SYS_NICE`, or an
//! `RLIMIT_RTPRIO` of at least the priority) is checked once at start-up on a
//! throw-away thread of the supervisor ([`probe`]); where they are not, the run goes
//! on without them and says so. Under systemd the units' `CPUSchedulingPolicy=`,
//! `CPUSchedulingPriority=` and `CPUAffinity=` do the same (`deploy/systemd/`).

/// The scheduling one process gets.
#[derive(Clone, Copy)]
pub struct RealtimeSettings {
    /// SCHED_FIFO priority, 1-99.
    pub priority: i32,
    /// The CPUs it may run on.
    cpus: libc::cpu_set_t,
}

impl std::fmt::Debug for RealtimeSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RealtimeSettings")
            .field("priority", &self.priority)
            .field("cpus", &self.cpus())
            .finish()
    }
}

/// Why the settings cannot be had.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RealtimeError {
    /// A CPU the machine does not have.
    #[error("CPU {cpu} does not exist: this machine has CPUs 0-{last}")]
    NoSuchCpu {
        /// The CPU asked for.
        cpu: usize,
        /// The highest CPU it has.
        last: usize,
    },
    /// The kernel refused (errno's text).
    #[error("{what} refused: {reason}")]
    Refused {
        /// `SCHED_FIFO` or `CPU affinity`.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// CPUs online.
pub fn cpus_online() -> usize {
    // SAFETY: sysconf has no preconditions.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(n).unwrap_or(1).max(1)
}

impl RealtimeSettings {
    /// SCHED_FIFO at `priority` on `cpus` (empty: the last CPU).
    pub fn new(priority: i32, cpus: &[usize]) -> Result<Self, RealtimeError> {
        let online = cpus_online();
        let default = [online - 1];
        let cpus = if cpus.is_empty() { &default[..] } else { cpus };
        // SAFETY: an all-zero cpu_set_t is the empty set.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        for &cpu in cpus {
            if cpu >= online {
                return Err(RealtimeError::NoSuchCpu {
                    cpu,
                    last: online - 1,
                });
            }
            // SAFETY: cpu < online <= CPU_SETSIZE on any machine this runs on.
            unsafe { libc::CPU_SET(cpu, &mut set) };
        }
        Ok(Self {
            priority,
            cpus: set,
        })
    }

    /// The CPUs in the set.
    pub fn cpus(&self) -> Vec<usize> {
        (0..libc::CPU_SETSIZE as usize)
            // SAFETY: i < CPU_SETSIZE.
            .filter(|&i| unsafe { libc::CPU_ISSET(i, &self.cpus) })
            .collect()
    }

    /// Applies the settings to the calling process. Only async-signal-safe system
    /// calls: it runs between fork and exec. Returns the first failure.
    pub fn apply_to_this_process(&self) -> Result<(), RealtimeError> {
        let param = libc::sched_param {
            sched_priority: self.priority,
        };
        // SAFETY: plain system calls on the calling process with valid pointers.
        unsafe {
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &self.cpus) != 0 {
                return Err(RealtimeError::Refused {
                    what: "CPU affinity",
                    reason: std::io::Error::last_os_error().to_string(),
                });
            }
            if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
                return Err(RealtimeError::Refused {
                    what: "SCHED_FIFO",
                    reason: std::io::Error::last_os_error().to_string(),
                });
            }
        }
        Ok(())
    }

    /// Whether this process may take the settings: tried on a throw-away thread, so
    /// that the supervisor itself keeps its own scheduling.
    pub fn probe(&self) -> Result<(), RealtimeError> {
        let settings = *self;
        std::thread::spawn(move || {
            let param = libc::sched_param {
                sched_priority: settings.priority,
            };
            // SAFETY: this thread's own scheduling, valid pointers.
            unsafe {
                if libc::sched_setaffinity(
                    0,
                    std::mem::size_of::<libc::cpu_set_t>(),
                    &settings.cpus,
                ) != 0
                {
                    return Err(RealtimeError::Refused {
                        what: "CPU affinity",
                        reason: std::io::Error::last_os_error().to_string(),
                    });
                }
                let rc =
                    libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param);
                if rc != 0 {
                    return Err(RealtimeError::Refused {
                        what: "SCHED_FIFO",
                        reason: std::io::Error::from_raw_os_error(rc).to_string(),
                    });
                }
            }
            Ok(())
        })
        .join()
        .unwrap_or_else(|_| {
            Err(RealtimeError::Refused {
                what: "SCHED_FIFO",
                reason: "the probe thread panicked".into(),
            })
        })
    }
}

/// The scheduling policy and priority of every thread of `pid` (from
/// `sched_getscheduler`/`sched_getparam` on `/proc/PID/task/*`).
pub fn thread_policies(pid: u32) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    let dir = format!("/proc/{pid}/task");
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let Ok(tid) = entry.file_name().to_string_lossy().parse::<libc::pid_t>() else {
            continue;
        };
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: queries with a valid pointer; a vanished thread gives -1.
        let policy = unsafe { libc::sched_getscheduler(tid) };
        let _ = unsafe { libc::sched_getparam(tid, &mut param) };
        if policy >= 0 {
            out.push((policy, param.sched_priority));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cpu_the_machine_lacks_is_refused_with_its_number() {
        let n = cpus_online();
        let e = RealtimeSettings::new(10, &[n + 3]).unwrap_err();
        assert_eq!(
            e,
            RealtimeError::NoSuchCpu {
                cpu: n + 3,
                last: n - 1
            }
        );
        assert_eq!(RealtimeSettings::new(10, &[]).unwrap().cpus(), vec![n - 1]);
    }
}
