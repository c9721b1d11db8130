//! The soak report: the cycles, the samples, and what they say about leaks, as JSON
//! and a plot of resident memory over time.

use super::resources::Sample;
use crate::plots::{chart, Series, PALETTE};
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One servoing cycle.
#[derive(Debug, Clone, Serialize)]
pub struct Cycle {
    /// From 0 (the deployment's own start).
    pub cycle: u64,
    /// `(x, y, theta)` it started from, m, m, rad.
    pub start: [f64; 3],
    /// Whether the controller reported convergence within `supervisor.max_run_s`.
    pub converged: bool,
    /// From the start of the cycle to convergence (or the time limit), s.
    pub time_s: f64,
    /// Distance from the goal at the end, m.
    pub position_error_m: Option<f64>,
    /// `|theta - pi/2|` at the end, degrees.
    pub heading_error_deg: Option<f64>,
}

/// How one process's resources moved.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Growth {
    /// `VmRSS` at the reference sample, kB.
    pub rss_reference_kb: u64,
    /// `VmRSS` at the last sample, kB.
    pub rss_end_kb: u64,
    /// `(end - reference) / reference`, percent.
    pub rss_growth_percent: f64,
    /// `RssAnon` (private memory, where a leak shows) at the reference sample, kB.
    pub anon_reference_kb: u64,
    /// `RssAnon` at the last sample, kB.
    pub anon_end_kb: u64,
    /// Its growth, percent.
    pub anon_growth_percent: f64,
    /// `RssShmem` at the reference and the last sample, kB: shared-memory pages
    /// touched, bounded by the pools' size.
    pub shmem_reference_end_kb: [u64; 2],
    /// Fewest and most open descriptors over every sample from the reference on.
    pub open_fds_min_max: [u64; 2],
    /// Distinct pids seen (more than one: it was restarted).
    pub pids: usize,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    /// Asked-for duration, minutes.
    pub minutes: f64,
    /// Seed of the starts.
    pub seed: u64,
    /// How the soak ended: `"completed"`, or why not.
    pub ended: String,
    /// Every cycle, the unfinished last one left out.
    pub cycles: Vec<Cycle>,
    /// Whether every cycle converged.
    pub all_converged: bool,
    /// The sample growth is measured from: the one nearest the 5th minute, or
    /// halfway for a soak shorter than 10 minutes, s.
    pub reference_t_s: f64,
    /// Per process.
    pub growth: BTreeMap<&'static str, Growth>,
    /// Fewest and most iceoryx2 files of the prefix from the reference on.
    pub iceoryx2_files_min_max: [usize; 2],
    /// Restarts per process.
    pub restarts: BTreeMap<&'static str, u32>,
    /// Every sample.
    pub samples: Vec<Sample>,
}

/// The reference time for growth: 5 minutes in, or halfway through a shorter soak.
pub fn reference_time_s(duration_s: f64) -> f64 {
    if duration_s >= 600.0 {
        300.0
    } else {
        duration_s / 2.0
    }
}

/// Growth of every process from the sample nearest `reference_t_s` to the last.
pub fn growth(
    samples: &[Sample],
    reference_t_s: f64,
) -> (BTreeMap<&'static str, Growth>, [usize; 2]) {
    let from = samples
        .iter()
        .position(|s| s.t_s >= reference_t_s)
        .unwrap_or(samples.len().saturating_sub(1));
    let tail = &samples[from.min(samples.len())..];
    let mut out = BTreeMap::new();
    let (Some(first), Some(last)) = (tail.first(), tail.last()) else {
        return (out, [0, 0]);
    };
    for (name, end) in &last.processes {
        let Some(reference) = first.processes.get(name) else {
            continue;
        };
        let fds = tail
            .iter()
            .filter_map(|s| s.processes.get(name))
            .map(|p| p.open_fds);
        let pids: std::collections::BTreeSet<u32> = samples
            .iter()
            .filter_map(|s| s.processes.get(name))
            .map(|p| p.pid)
            .collect();
        out.insert(
            *name,
            Growth {
                rss_reference_kb: reference.rss_kb,
                rss_end_kb: end.rss_kb,
                rss_growth_percent: (end.rss_kb as f64 - reference.rss_kb as f64)
                    / (reference.rss_kb.max(1) as f64)
                    * 100.0,
                anon_reference_kb: reference.rss_anon_kb,
                anon_end_kb: end.rss_anon_kb,
                anon_growth_percent: (end.rss_anon_kb as f64 - reference.rss_anon_kb as f64)
                    / (reference.rss_anon_kb.max(1) as f64)
                    * 100.0,
                shmem_reference_end_kb: [reference.rss_shmem_kb, end.rss_shmem_kb],
                open_fds_min_max: [fds.clone().min().unwrap_or(0), fds.max().unwrap_or(0)],
                pids: pids.len(),
            },
        );
    }
    let files = tail.iter().map(|s| s.iceoryx2_files);
    (
        out,
        [files.clone().min().unwrap_or(0), files.max().unwrap_or(0)],
    )
}

/// Writes `report.json`'s content to `json` and the RSS plot to `plot`.
pub fn write(report: &SoakReport, json: &Path, plot: &Path) -> Result<()> {
    crate::private_file::write(json, &(serde_json::to_string_pretty(report)? + "\n"))
        .map_err(|e| anyhow::anyhow!("write {}: {e}", json.display()))?;
    let names: Vec<&'static str> = report
        .samples
        .iter()
        .flat_map(|s| s.processes.keys().copied())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let series: Vec<Series> = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let points = report
                .samples
                .iter()
                .filter_map(|s| {
                    s.processes
                        .get(name)
                        .map(|p| (s.t_s / 60.0, p.rss_kb as f64 / 1024.0))
                })
                .collect();
            Series::line(*name, points, PALETTE[i % PALETTE.len()])
        })
        .collect();
    chart(
        plot,
        "Resident memory per process over the soak",
        "minutes",
        "VmRSS (MiB)",
        &series,
        false,
        false,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::soak::resources::ProcessSample;

    fn at(t_s: f64, rss_kb: u64, fds: u64, files: usize) -> Sample {
        Sample {
            t_s,
            processes: [(
                "vision",
                ProcessSample {
                    pid: 7,
                    rss_kb,
                    rss_anon_kb: rss_kb / 2,
                    rss_shmem_kb: rss_kb / 2,
                    rss_file_kb: 0,
                    open_fds: fds,
                },
            )]
            .into(),
            iceoryx2_files: files,
        }
    }

    #[test]
    fn growth_runs_from_the_reference_sample_to_the_last() {
        let samples = [
            at(0.0, 500, 9, 30),
            at(60.0, 1000, 10, 31),
            at(120.0, 1010, 11, 31),
        ];
        let (g, files) = growth(&samples, 60.0);
        let v = &g["vision"];
        assert_eq!((v.rss_reference_kb, v.rss_end_kb), (1000, 1010));
        assert!((v.rss_growth_percent - 1.0).abs() < 1e-9);
        assert_eq!(v.open_fds_min_max, [10, 11]);
        assert_eq!(files, [31, 31]);
        assert_eq!(reference_time_s(1800.0), 300.0);
        assert_eq!(reference_time_s(120.0), 60.0);
    }
}
