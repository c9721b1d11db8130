//! `vservo soak --minutes N`: the pipeline through servoing cycle after cycle in the
//! same processes, watching for leaks.
//!
//! Each cycle runs to convergence; the robot rests a second; then the soak asks the
//! simulated drive and control for a new cycle (`vs_ipc_types::ServoCycleRequest`):
//! the robot is placed at rest at a start drawn from the seed, and the controller
//! starts over from step 1. Every few seconds it samples each process's resident
//! memory and open descriptors and counts the prefix's iceoryx2 files
//! ([`resources`]). At the end it writes a JSON report and a plot of resident memory
//! over time ([`report`]). Hangs, crashes and crash loops are handled as in
//! `vservo run`, by the same supervisor.

pub mod report;
pub mod resources;

use crate::run::recorder::{ImageEncoding, RecordFormat};
use crate::run::supervisor::{remove_prefix_resources, Plan, Supervisor};
use crate::run::RunOptions;
use anyhow::{anyhow, Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use report::{Cycle, SoakReport};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vs_geometry::Pose2;
use vs_ipc_types::services::open_servo_cycles;
use vs_ipc_types::{monotonic_ns, MessageHeader, PoseMsg, ServoCycleRequest};

/// `vservo soak`'s command line.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakOptions {
    /// How long, minutes (the cycle under way at the end is left out).
    #[arg(long)]
    pub minutes: f64,
    /// Seed of the cycles' starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Deployment file; its drive must be the simulated one.
    #[arg(long, default_value = "configs/sim.toml")]
    pub config: PathBuf,
    /// Folder for the logs, `soak.json` and `rss.png`.
    #[arg(long, default_value = "out/soak")]
    pub out: PathBuf,
    /// Seconds between resource samples.
    #[arg(long, default_value_t = 5.0)]
    pub sample_s: f64,
    /// iceoryx2 prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// Folder of the process executables (default: next to vservo).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
}

/// The starts: `|x|` in [0.5, 2.5] m, `y` in [0.5, 4] m, a heading within 35 degrees
/// of the target's bearing, and the whole target at least 5 degrees inside the
/// field of view.
fn draw_start(rng: &mut ChaCha8Rng, plan: &Plan) -> Pose2 {
    let scene = plan.file.scene.target.scene();
    let camera = plan.file.scene.camera;
    let centre = plan.file.scene.target.centre_m;
    loop {
        let x = rng.random_range(0.5..=2.5) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let y = rng.random_range(0.5..=4.0);
        let bearing = (centre[1] - y).atan2(centre[0] - x);
        let theta = bearing + rng.random_range(-35f64..=35.0).to_radians();
        let pose = Pose2::new(x, y, theta);
        if scene.min_fov_margin_deg(&camera, &pose) >= 5.0 {
            return pose;
        }
    }
}

/// Runs the soak; returns the report (also written to `OUT/soak.json`).
pub fn soak(opts: &SoakOptions) -> Result<SoakReport> {
    if !(opts.minutes.is_finite() && opts.minutes > 0.0) {
        anyhow::bail!("--minutes must be a positive number, got {}", opts.minutes);
    }
    if !(opts.sample_s.is_finite() && opts.sample_s >= 0.1) {
        anyhow::bail!("--sample-s must be at least 0.1, got {}", opts.sample_s);
    }
    let run_opts = RunOptions {
        config: opts.config.clone(),
        initial: None,
        until_converged: true,
        json: None,
        out: opts.out.clone(),
        prefix: opts.prefix.clone(),
        bin_dir: opts.bin_dir.clone(),
        log_json: false,
        record: None,
        record_images: ImageEncoding::Jpeg,
        record_format: RecordFormat::Foxglove,
        live: None,
        live_frame_hz: 10.0,
    };
    let plan = Plan::prepare(&run_opts)?;
    if plan.file.drive.backend != vs_drive::DriveBackend::Sim {
        anyhow::bail!(
            "a soak places the robot at new starts: it needs `[drive] backend = \"sim\"`"
        );
    }
    let prefix = plan.prefix.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut sup = Supervisor::new(plan, &run_opts)?;
    let requests = open_servo_cycles(&sup.node)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("publish servo cycles: {e:?}"))?;
    let result = sup
        .start()
        .and_then(|()| run_cycles(&mut sup, &requests, &mut rng, opts, &prefix));
    sup.stop();
    let restarts = sup
        .children
        .iter()
        .map(|c| (c.spec.name, c.restarts))
        .collect();
    let ipc_config = sup.plan.ipc_config.clone();
    drop(requests);
    drop(sup);
    remove_prefix_resources(&ipc_config);
    let (ended, cycles, samples) = result?;
    let duration_s = opts.minutes * 60.0;
    let reference_t_s = report::reference_time_s(duration_s);
    let (growth, files) = report::growth(&samples, reference_t_s);
    let report = SoakReport {
        minutes: opts.minutes,
        seed: opts.seed,
        ended,
        all_converged: !cycles.is_empty() && cycles.iter().all(|c| c.converged),
        cycles,
        reference_t_s,
        growth,
        iceoryx2_files_min_max: files,
        restarts,
        samples,
    };
    report::write(
        &report,
        &opts.out.join("soak.json"),
        &opts.out.join("rss.png"),
    )?;
    Ok(report)
}

type CycleLoop = (String, Vec<Cycle>, Vec<resources::Sample>);

/// Phase 3 of the soak: cycles until the time is up, a signal, or the supervisor
/// gives up (a crash loop).
fn run_cycles(
    sup: &mut Supervisor,
    requests: &iceoryx2::port::publisher::Publisher<
        iceoryx2::prelude::ipc::Service,
        ServoCycleRequest,
        (),
    >,
    rng: &mut ChaCha8Rng,
    opts: &SoakOptions,
    prefix: &str,
) -> Result<CycleLoop> {
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(opts.minutes * 60.0);
    let max_cycle = Duration::from_secs_f64(sup.plan.file.supervisor.max_run_s);
    let progress = Duration::from_secs_f64(sup.plan.file.supervisor.progress_interval_s);
    let sample_every = Duration::from_secs_f64(opts.sample_s);
    let (mut cycles, mut samples) = (Vec::new(), Vec::new());
    let mut cycle = 0u64;
    let mut cycle_start = (Instant::now(), sup.plan.initial);
    // After a cycle ends: when the next one starts.
    let mut resting_until: Option<Instant> = None;
    let (mut next_sample, mut next_progress) = (Instant::now(), Instant::now());
    let ended = loop {
        if let Some(outcome) = sup.watch()? {
            break format!("{outcome:?}");
        }
        let now = Instant::now();
        if now >= next_sample {
            samples.push(resources::sample(
                start.elapsed().as_secs_f64(),
                &sup.pids(),
                prefix,
            ));
            next_sample += sample_every;
        }
        if now >= next_progress {
            eprintln!("cycle {cycle} | {}", sup.progress_line());
            next_progress += progress;
        }
        let elapsed = now.duration_since(cycle_start.0);
        if resting_until.is_none() && (sup.monitor.converged() || elapsed >= max_cycle) {
            let pose = sup.monitor.pose();
            let c = Cycle {
                cycle,
                start: [
                    cycle_start.1.x_m,
                    cycle_start.1.y_m,
                    cycle_start.1.theta_rad,
                ],
                converged: sup.monitor.converged(),
                time_s: elapsed.as_secs_f64(),
                position_error_m: pose.map(|p| p.distance_to_origin_m()),
                heading_error_deg: pose.map(|p| p.heading_error_rad().abs().to_degrees()),
            };
            eprintln!(
                "cycle {cycle} {} in {:.1} s: {:.2} cm, {:.3} deg",
                if c.converged {
                    "converged"
                } else {
                    "DID NOT CONVERGE"
                },
                c.time_s,
                c.position_error_m.unwrap_or(f64::NAN) * 100.0,
                c.heading_error_deg.unwrap_or(f64::NAN)
            );
            cycles.push(c);
            resting_until = Some(now + Duration::from_secs(1));
        }
        if now >= end {
            break "completed".to_string();
        }
        if resting_until.is_some_and(|t| now >= t) {
            resting_until = None;
            cycle += 1;
            let pose = draw_start(rng, &sup.plan);
            let mut header = MessageHeader::new(cycle);
            header.stamps.control_out_ns = monotonic_ns();
            sup.monitor.start_cycle();
            requests
                .send_copy(ServoCycleRequest {
                    header,
                    cycle,
                    initial_pose: PoseMsg {
                        x_m: pose.x_m,
                        y_m: pose.y_m,
                        theta_rad: pose.theta_rad,
                    },
                    session_token: sup.plan.session_token,
                })
                .map_err(|e| anyhow!("send servo cycle: {e:?}"))
                .context("start a cycle")?;
            tracing::info!(cycle, ?pose, "new cycle");
            cycle_start = (Instant::now(), pose);
        }
        if !sup.sleep(Duration::from_millis(10)) {
            break "interrupted".to_string();
        }
    };
    Ok((ended, cycles, samples))
}
