//! What a soak test samples of each process: resident memory and open file
//! descriptors (from `/proc`), and the iceoryx2 files of the deployment's prefix.

use serde::Serialize;
use std::collections::BTreeMap;

/// One process at one moment.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
pub struct ProcessSample {
    /// Its pid (a restarted process has a new one).
    pub pid: u32,
    /// `VmRSS`, kB: the next three together.
    pub rss_kb: u64,
    /// `RssAnon`, kB: private memory (heap, stacks), where a leak shows.
    pub rss_anon_kb: u64,
    /// `RssShmem`, kB: the shared-memory pages the process has touched (the frame
    /// pool is 25 MB; a sample first used late in the run adds its pages then).
    pub rss_shmem_kb: u64,
    /// `RssFile`, kB: mapped files (the binary, libraries).
    pub rss_file_kb: u64,
    /// Entries of `/proc/PID/fd`.
    pub open_fds: u64,
}

/// Every process at one moment.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    /// Since the soak started, s.
    pub t_s: f64,
    /// Per process.
    pub processes: BTreeMap<&'static str, ProcessSample>,
    /// Files in `/dev/shm` and `/tmp/iceoryx2` whose names carry the prefix.
    pub iceoryx2_files: usize,
}

/// `VmRSS`, `RssAnon`, `RssShmem` and `RssFile` of `pid`, kB.
fn rss_kb(pid: u32) -> Option<[u64; 4]> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
    };
    Some([
        field("VmRSS:")?,
        field("RssAnon:")?,
        field("RssShmem:")?,
        field("RssFile:")?,
    ])
}

/// Open file descriptors of `pid`.
fn open_fds(pid: u32) -> Option<u64> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64)
}

/// Samples `pids` (a process that vanished in between is left out) and the files of
/// `prefix`.
pub fn sample(t_s: f64, pids: &[(&'static str, u32)], prefix: &str) -> Sample {
    let processes = pids
        .iter()
        .filter_map(|&(name, pid)| {
            let [rss_kb, rss_anon_kb, rss_shmem_kb, rss_file_kb] = rss_kb(pid)?;
            Some((
                name,
                ProcessSample {
                    pid,
                    rss_kb,
                    rss_anon_kb,
                    rss_shmem_kb,
                    rss_file_kb,
                    open_fds: open_fds(pid)?,
                },
            ))
        })
        .collect();
    Sample {
        t_s,
        processes,
        iceoryx2_files: vs_ipc_types::event_loop::resources_with_prefix(prefix).len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_has_memory_and_descriptors() {
        let me = std::process::id();
        let s = sample(0.0, &[("me", me)], "no-such-prefix-in-any-file");
        let p = s.processes["me"];
        assert!(p.rss_kb > 100, "{p:?}");
        assert_eq!(
            p.rss_kb,
            p.rss_anon_kb + p.rss_shmem_kb + p.rss_file_kb,
            "{p:?}"
        );
        assert!(p.open_fds >= 3, "{p:?}");
        assert_eq!(s.iceoryx2_files, 0);
        assert!(sample(0.0, &[("gone", u32::MAX)], "x").processes.is_empty());
    }
}
