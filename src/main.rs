//! `vservo`: the command-line front end of the visual-servoing project.
//!
//! - `vservo repro --out DIR`: the paper's Tables 1-2 and Figs 6-15 from the simulator.
//! - `vservo simulate --initial X,Y,THETA ...`: one closed-loop run.
//! - `vservo sweep --runs N --seed S --json FILE`: success rates over random starts.
//! - `vservo run [--config configs/sim.toml] ...`: the four-process pipeline, supervised.
//! - `vservo soak --minutes N`: the pipeline through cycle after cycle, watching for leaks.

mod args;
mod camera_info_cmd;
mod latency;
mod plots;
mod private_file;
mod rearm;
mod recording;
mod replay;
mod report;
mod repro;
mod rest_time;
mod ros2_recording;
mod run;
mod session_token_cmd;
mod soak;
mod sweep_cmd;
mod two_view_cmd;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use vs_laws::Strategy;

#[derive(Parser)]
#[command(
    name = "vservo",
    version,
    about = "Three-step epipolar visual servoing for a nonholonomic robot"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the paper's Tables 1-2 and figures: DIR/results.json, DIR/tables.md, DIR/*.png.
    Repro {
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/repro")]
        out: PathBuf,
    },
    /// One closed-loop run; prints a summary and writes it as JSON.
    Simulate {
        /// Initial pose `X,Y,THETA` in metres and radians; THETA may end in `pi` (`0.3pi`).
        #[arg(long, value_parser = args::parse_pose, allow_hyphen_values = true)]
        initial: vs_geometry::Pose2,
        /// Control scheme.
        #[arg(long, value_enum, default_value_t = StrategyArg::ThreeStep)]
        strategy: StrategyArg,
        /// Gaussian noise on every feature coordinate and on each epipole, pixels.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        noise_px: f64,
        /// Noise seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Where to write the run summary (a `table1` row plus step durations).
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Relative pose and epipoles of two images (a calibrated stereo pair): of a chessboard (homography), or of a non-planar scene of markers or natural texture (fundamental matrix)
    TwoView {
        /// What the images show: `chessboard` (the board of `--board`), `markers`
        /// (ArUco 4x4 markers, matched by id) or `natural` (ORB features).
        #[arg(long, value_enum, default_value = "chessboard")]
        target: two_view_cmd::Target,
        /// Left image.
        #[arg(long)]
        left: PathBuf,
        /// Right image.
        #[arg(long)]
        right: PathBuf,
        /// OpenCV FileStorage calibration with `M1 D1 M2 D2`.
        #[arg(long)]
        calib: PathBuf,
        /// Inner-corner count `COLUMNSxROWS`.
        #[arg(long, default_value = "9x6", value_parser = args::parse_board)]
        board: vs_features::board::chessboard::BoardSize,
        /// Where to write the result.
        #[arg(long)]
        json: PathBuf,
    },
    /// Start the camera, vision, control and drive processes under supervision.
    Run(run::RunOptions),
    /// The pipeline through repeated servoing cycles from seeded starts, sampling
    /// every process's memory, descriptors and iceoryx2 files; writes `OUT/soak.json`
    /// and `OUT/rss.png`. Exits 1 if a cycle did not converge or the soak ended early.
    Soak(soak::SoakOptions),
    /// Re-arm the drive after a motor-board fault (emergency stop, motor fault,
    /// over-current) has cleared: check the robot first. Exits 0 once the drive
    /// executes commands again, 1 if it refused or did not answer.
    Rearm(rearm::RearmOptions),
    /// Take a ROS 2 camera's calibration from its `sensor_msgs/CameraInfo` (the
    /// deployment's `[camera.ros2]` topic) into an OpenCV calibration file for
    /// `[scene] calibration_file`. Starts a DDS participant: run it on the robot's
    /// network (docs/ROS2.md).
    CameraInfo(camera_info_cmd::CameraInfoOptions),
    /// Print the processes this host runs (`[supervisor] processes`), one per line in
    /// start order: what `deploy/install.sh` enables a unit for.
    HostProcesses {
        /// Deployment file.
        #[arg(long, default_value = "configs/sim.toml")]
        config: PathBuf,
    },
    /// Draw a new session token into FILE (`VSERVO_SESSION_TOKEN=HEX`, mode 0640):
    /// what `vservo-session.service` does each time the pipeline starts under systemd.
    SessionToken {
        /// Where to write it.
        #[arg(long)]
        out: PathBuf,
    },
    /// Render the simulated camera's view from the goal pose: the desired image of a
    /// deployment (what `vservo run` does for itself; systemd units need the file).
    RenderDesired {
        /// Deployment file.
        #[arg(long, default_value = "configs/sim.toml")]
        config: PathBuf,
        /// Where to write the PNG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Plots and a markdown summary of a recorded run: DIR/*.png and DIR/report.md.
    Report {
        /// The recording (`vservo run --record FILE.mcap`).
        mcap: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/report")]
        out: PathBuf,
    },
    /// Run a recording's camera frames through vision and control again and compare
    /// every measurement and command with the recorded ones (exit code 1 if control
    /// on the recorded measurements is not exact, or vision departs beyond the stated
    /// tolerance).
    Replay {
        /// The recording (`vservo run --record FILE.mcap`).
        mcap: PathBuf,
        /// The deployment file of the recorded run.
        #[arg(long, default_value = "configs/sim.toml")]
        config: PathBuf,
        /// Folder for the desired image (default: next to the recording).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Where to write the comparison.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Random initial poses: success rate per strategy, with the failures listed.
    Sweep {
        /// Runs per strategy.
        #[arg(long, default_value_t = 1000)]
        runs: usize,
        /// Seed of the start generator (and, offset per run, of the noise).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Gaussian noise on features and epipoles, pixels.
        #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
        noise_px: f64,
        /// Where to write the report.
        #[arg(long)]
        json: PathBuf,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum StrategyArg {
    /// The three-step scheme with the tuned laws.
    ThreeStep,
    /// The three-step scheme with the paper's gains.
    ThreeStepPaperGains,
    /// Steps 1 and 3 tuned, step 2 backing to the desired axis.
    ThreeStepReverse,
    /// Ref. [6] as published.
    Baseline,
}

impl From<StrategyArg> for Strategy {
    fn from(s: StrategyArg) -> Self {
        match s {
            StrategyArg::ThreeStep => Strategy::ThreeStep,
            StrategyArg::ThreeStepPaperGains => Strategy::ThreeStepPaperGains,
            StrategyArg::ThreeStepReverse => Strategy::ThreeStepReverse,
            StrategyArg::Baseline => Strategy::Baseline,
        }
    }
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Repro { out } => repro::run(&out),
        Command::Simulate {
            initial,
            strategy,
            noise_px,
            seed,
            json,
        } => {
            let mut scenario =
                vs_sim::Scenario::paper(strategy.into()).context("build the default scene")?;
            scenario.sim.record = false;
            scenario.sim.seed = seed;
            scenario.sim.feature_noise_px = args::non_negative(noise_px, "--noise-px")?;
            scenario.sim.epipole_noise_px = noise_px;
            let run = vs_sim::simulate(&scenario, initial).context("simulate")?;
            let text = serde_json::to_string_pretty(&run.summary)?;
            println!("{text}");
            if let Some(path) = json {
                std::fs::write(&path, text + "\n")
                    .with_context(|| format!("write {}", path.display()))?;
            }
            Ok(())
        }
        Command::TwoView {
            target,
            left,
            right,
            calib,
            board,
            json,
        } => two_view_cmd::run(target, &left, &right, &calib, board, &json),
        Command::Run(opts) => {
            // Only SIGINT and SIGTERM stop the run (and the robot, first).
            vs_ipc_types::shutdown::install()?;
            let summary = match run::run(&opts) {
                Ok(s) => s,
                // Nothing started, nothing to trace back: the message says what to do.
                Err(e) if e.downcast_ref::<run::run_lock::RunActive>().is_some() => {
                    eprintln!("Error: {e}");
                    std::process::exit(2);
                }
                Err(e) => return Err(e),
            };
            println!("{}", serde_json::to_string_pretty(&summary)?);
            std::process::exit(summary.exit_code(opts.until_converged));
        }
        Command::Soak(opts) => {
            vs_ipc_types::shutdown::install()?;
            let report = soak::soak(&opts)?;
            let converged = report.cycles.iter().filter(|c| c.converged).count();
            println!(
                "{} of {} cycles converged; ended: {}; report in {}",
                converged,
                report.cycles.len(),
                report.ended,
                opts.out.join("soak.json").display()
            );
            for (name, g) in &report.growth {
                println!(
                    "{name}: RSS {} -> {} kB ({:+.2}%); private {} -> {} kB ({:+.2}%); shared memory {:?} kB; fds {:?}, pids {}",
                    g.rss_reference_kb, g.rss_end_kb, g.rss_growth_percent,
                    g.anon_reference_kb, g.anon_end_kb, g.anon_growth_percent,
                    g.shmem_reference_end_kb, g.open_fds_min_max, g.pids
                );
            }
            println!("iceoryx2 files {:?}", report.iceoryx2_files_min_max);
            std::process::exit(i32::from(
                !(report.all_converged && report.ended == "completed"),
            ));
        }
        Command::Rearm(opts) => std::process::exit(rearm::run(&opts)?),
        Command::CameraInfo(opts) => camera_info_cmd::run(&opts),
        Command::RenderDesired { config, out } => run::render_desired_file(&config, &out),
        Command::SessionToken { out } => session_token_cmd::run(&out),
        Command::HostProcesses { config } => {
            for name in run::host_processes_of(&config)? {
                println!("{name}");
            }
            Ok(())
        }
        Command::Report { mcap, out } => {
            print!("{}", report::write(&mcap, &out)?);
            Ok(())
        }
        Command::Replay {
            mcap,
            config,
            out,
            json,
        } => {
            let out = out.unwrap_or_else(|| replay::default_out(&mcap));
            let summary = replay::replay(&replay::ReplayOptions { mcap, config, out })?;
            let text = serde_json::to_string_pretty(&summary)?;
            println!("{text}");
            if let Some(path) = json {
                std::fs::write(&path, text + "\n")
                    .with_context(|| format!("write {}", path.display()))?;
            }
            std::process::exit(replay::exit_code(&summary));
        }
        Command::Sweep {
            runs,
            seed,
            noise_px,
            json,
        } => sweep_cmd::run(
            runs,
            seed,
            args::non_negative(noise_px, "--noise-px")?,
            &json,
        ),
    }
}
