//! The whole deployment file, read strictly by the supervisor before anything starts:
//! every section, every key. The processes then read their own sections of the same
//! file.

use super::host_processes::ProcessSet;
use serde::{Deserialize, Serialize};
use vs_camera::{CameraBackend, CameraConfig};
use vs_control::ControlProcessConfig;
use vs_deployment::{check_range, IceoryxConfig, InvalidKey, LinkConfig, SceneConfig, Validate};
use vs_drive::DriveConfig;
use vs_vision::config::VisionConfig;

/// `[supervisor]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorConfig {
    /// A process that has not printed `READY` within this long fails the start, s.
    /// Default 20.
    pub ready_timeout_s: f64,
    /// First restart delay after a crash, ms; doubled on each further crash. Default 100.
    pub restart_backoff_initial_ms: u64,
    /// Longest restart delay, ms. Default 2000.
    pub restart_backoff_max_ms: u64,
    /// A process up this long has its delay reset to the initial one, s. Default 10.
    pub restart_backoff_reset_s: f64,
    /// Restarts of one process after which the run is abandoned. Default 5.
    pub max_restarts: u32,
    /// The run ends (not converged) after this long, s. Default 120.
    pub max_run_s: f64,
    /// Progress line period, s. Default 1.
    pub progress_interval_s: f64,
    /// On shutdown, how long to wait for the drive to report the robot stopped, ms.
    /// Default 500.
    pub stop_timeout_ms: u64,
    /// A process that sends no heartbeat for this long is hung: it is killed
    /// (SIGKILL) and restarted as after a crash, ms. Default 500 (five heartbeat
    /// periods, `vs_ipc_types::HEARTBEAT_PERIOD_MS`).
    pub hang_timeout_ms: u64,
    /// This many crashes (hangs included) of one process ... Default 5.
    pub crash_loop_count: u32,
    /// ... within this long, s, are a crash loop: the supervisor stops the robot and
    /// everything else and exits non-zero, naming the process and its last log line.
    /// Default 10.
    pub crash_loop_window_s: f64,
    /// SCHED_FIFO and CPU affinity for control and the drive (where permitted: else a
    /// warning, and the run goes on without). Default false.
    pub realtime: bool,
    /// Control's SCHED_FIFO priority (1-99). Default 80.
    pub control_priority: i32,
    /// The drive's SCHED_FIFO priority (1-99): above control, since it is the last
    /// stage before the motors and runs the command deadline. Default 85.
    pub drive_priority: i32,
    /// The CPU control and the drive are pinned to. Default: the machine's last CPU.
    pub realtime_cpu: Option<usize>,
    /// The processes this host runs, of `drive`, `link`, `camera`, `vision`,
    /// `control`. Default: the four of one host (no link). A pipeline split across two
    /// hosts lists the link on both (`configs/two-host-*.toml`).
    pub processes: ProcessSet,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            ready_timeout_s: 20.0,
            restart_backoff_initial_ms: 100,
            restart_backoff_max_ms: 2000,
            restart_backoff_reset_s: 10.0,
            max_restarts: 5,
            max_run_s: 120.0,
            progress_interval_s: 1.0,
            stop_timeout_ms: 500,
            hang_timeout_ms: 500,
            crash_loop_count: 5,
            crash_loop_window_s: 10.0,
            realtime: false,
            control_priority: 80,
            drive_priority: 85,
            realtime_cpu: None,
            processes: ProcessSet::default(),
        }
    }
}

impl SupervisorConfig {
    fn validate(&self) -> Result<(), InvalidKey> {
        check_range(
            "supervisor.ready_timeout_s",
            self.ready_timeout_s,
            0.1,
            600.0,
        )?;
        check_range(
            "supervisor.restart_backoff_initial_ms",
            self.restart_backoff_initial_ms as f64,
            0.0,
            60_000.0,
        )?;
        check_range(
            "supervisor.restart_backoff_max_ms",
            self.restart_backoff_max_ms as f64,
            self.restart_backoff_initial_ms as f64,
            600_000.0,
        )?;
        check_range(
            "supervisor.restart_backoff_reset_s",
            self.restart_backoff_reset_s,
            0.0,
            3600.0,
        )?;
        check_range("supervisor.max_run_s", self.max_run_s, 0.1, 86_400.0)?;
        check_range(
            "supervisor.progress_interval_s",
            self.progress_interval_s,
            0.05,
            3600.0,
        )?;
        check_range(
            "supervisor.stop_timeout_ms",
            self.stop_timeout_ms as f64,
            0.0,
            10_000.0,
        )?;
        check_range(
            "supervisor.hang_timeout_ms",
            self.hang_timeout_ms as f64,
            (3 * vs_ipc_types::HEARTBEAT_PERIOD_MS) as f64,
            600_000.0,
        )?;
        check_range(
            "supervisor.crash_loop_count",
            f64::from(self.crash_loop_count),
            2.0,
            1000.0,
        )?;
        check_range(
            "supervisor.crash_loop_window_s",
            self.crash_loop_window_s,
            0.1,
            3600.0,
        )?;
        check_range(
            "supervisor.control_priority",
            f64::from(self.control_priority),
            1.0,
            99.0,
        )?;
        check_range(
            "supervisor.drive_priority",
            f64::from(self.drive_priority),
            1.0,
            99.0,
        )?;
        if let Some(cpu) = self.realtime_cpu {
            check_range("supervisor.realtime_cpu", cpu as f64, 0.0, 1023.0)?;
        }
        Ok(())
    }
}

/// Every section of the deployment file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeploymentFile {
    /// `[iceoryx]`.
    #[serde(default)]
    pub iceoryx: IceoryxConfig,
    /// `[scene]`.
    #[serde(default)]
    pub scene: SceneConfig,
    /// `[camera]`.
    #[serde(default)]
    pub camera: CameraConfig,
    /// `[vision]`.
    #[serde(default)]
    pub vision: VisionConfig,
    /// `[control]`.
    #[serde(default)]
    pub control: ControlProcessConfig,
    /// `[drive]`.
    #[serde(default)]
    pub drive: DriveConfig,
    /// `[supervisor]`.
    #[serde(default)]
    pub supervisor: SupervisorConfig,
    /// `[link]`: to another host, for a pipeline split across two.
    #[serde(default)]
    pub link: Option<LinkConfig>,
    /// `[ros2_robot]`: the simulated ROS 2 robot, where `ros2-robot` runs.
    #[serde(default)]
    pub ros2_robot: vs_ros2_robot::Ros2RobotConfig,
}

impl Validate for DeploymentFile {
    fn validate(&self) -> Result<(), InvalidKey> {
        self.scene.validate()?;
        self.camera.validate()?;
        match self.camera.backend {
            // The renderer draws with `[scene] camera`: a calibration's other `K` would
            // make vision refuse every frame.
            CameraBackend::Sim if self.scene.calibration_file.is_some() => {
                return Err(InvalidKey::new("scene.calibration_file", "the sim camera renders with [scene] camera's intrinsics: remove the calibration file or choose another camera backend"));
            }
            // `vservo run` would render a desired view of the simulated scene, which a
            // real camera never sees.
            CameraBackend::Device if self.vision.desired_image.is_none() => {
                return Err(InvalidKey::new(
                    "vision.desired_image",
                    "a real camera needs the image taken at the goal pose",
                ));
            }
            // A ROS 2 camera is a real one, unless it is the simulated ROS 2 robot's.
            CameraBackend::Ros2
                if self.vision.desired_image.is_none()
                    && !self.supervisor.processes.runs("ros2-robot") =>
            {
                return Err(InvalidKey::new(
                    "vision.desired_image",
                    "a ROS 2 camera needs the image taken at the goal pose (or run the simulated ros2-robot)",
                ));
            }
            _ => {}
        }
        // The simulated camera renders one scene; vision must measure that one.
        if self.camera.backend == CameraBackend::Sim {
            use vs_vision::config::VisionTarget;
            let rendered = if self.scene.photos.is_some() {
                "photos"
            } else if self.scene.markers.is_some() {
                "markers"
            } else {
                "chessboard"
            };
            let fits = matches!(
                (rendered, self.vision.target),
                ("photos", VisionTarget::Natural)
                    | ("markers", VisionTarget::Markers | VisionTarget::Natural)
                    | ("chessboard", VisionTarget::Chessboard)
            );
            if !fits {
                let hint = match rendered {
                    "photos" => "the sim camera renders [scene] photos: use target = \"natural\"",
                    "markers" => "the sim camera renders [scene] markers, not the chessboard: use target = \"markers\" or \"natural\"",
                    _ => "the sim camera renders the chessboard ([scene] has no markers or photos): use target = \"chessboard\", or add [scene] markers or photos",
                };
                return Err(InvalidKey::new("vision.target", hint));
            }
        }
        self.vision.validate()?;
        self.control.validate(&self.scene)?;
        self.drive.validate()?;
        // Control holds when the drive's states stop: they must come well within that.
        let state_period_ms = self.drive.publish_every as f64 * 1000.0 / self.drive.rate_hz;
        if 2.0 * state_period_ms > self.control.drive_state_timeout_ms as f64 {
            return Err(InvalidKey::new(
                "control.drive_state_timeout_ms",
                format!(
                    "{} ms is less than twice the drive's state period ({state_period_ms} ms: drive.publish_every / drive.rate_hz)",
                    self.control.drive_state_timeout_ms
                ),
            ));
        }
        self.supervisor.validate()?;
        if self.supervisor.processes.runs("ros2-robot") {
            use vs_deployment::Section;
            self.ros2_robot.validate_in(&self.scene)?;
        }
        self.validate_hosts()
    }
}

impl DeploymentFile {
    /// The link and the processes of this host agree: the link runs where `[link]`
    /// is, and what a process on this host needs either runs here or crosses.
    fn validate_hosts(&self) -> Result<(), InvalidKey> {
        use vs_deployment::CrossingService as S;
        let p = self.supervisor.processes;
        match (&self.link, p.runs("link")) {
            (Some(link), true) => link.validate()?,
            (None, false) => return Ok(()),
            (None, true) => {
                return Err(InvalidKey::new(
                    "supervisor.processes",
                    "the link runs only with a [link] section",
                ))
            }
            (Some(_), false) => {
                return Err(InvalidKey::new(
                    "supervisor.processes",
                    "[link] is given but the link is not among the processes",
                ))
            }
        }
        let Some(link) = &self.link else {
            return Ok(());
        };
        // (a process here, the service it reads, the process that writes it)
        let needs = [
            ("control", S::EpipoleMeasurements, "vision"),
            ("drive", S::VelocityCommands, "control"),
            ("camera", S::DriveState, "drive"),
            ("control", S::DriveState, "drive"),
        ];
        for (reader, service, writer) in needs {
            let sim_camera = reader != "camera" || self.camera.backend == CameraBackend::Sim;
            if p.runs(reader) && !p.runs(writer) && sim_camera && !link.receive.contains(&service) {
                return Err(InvalidKey::new(
                    "link.receive",
                    format!(
                        "{reader} runs here and {writer} does not: receive {}",
                        service.name()
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_sim_config_is_valid() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sim.toml");
        let f: DeploymentFile = vs_deployment::load(std::path::Path::new(path)).unwrap();
        let law = f.control.law;
        assert_eq!(law.strategy, vs_laws::Strategy::ThreeStep);
        assert!(
            law.step3.depth_normalised && law.step3.lateral_correction,
            "the tuned laws"
        );
        assert_eq!(
            law.step1.braking_gain_per_s, 4.0,
            "the rotation gain for its vision"
        );
    }

    #[test]
    fn the_ros2_configs_are_valid_and_name_their_backends() {
        let load = |name: &str| -> DeploymentFile {
            let path = format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"));
            vs_deployment::load(std::path::Path::new(&path))
                .unwrap_or_else(|e| panic!("{name}: {e}"))
        };
        let sim = load("ros2-sim.toml");
        assert!(sim.supervisor.processes.runs("ros2-robot"));
        assert_eq!(sim.camera.backend, CameraBackend::Ros2);
        assert_eq!(sim.drive.backend, vs_drive::DriveBackend::Ros2);
        // The shipped simulated robot sends nothing to any interface but loopback.
        let lo: Vec<std::net::IpAddr> = vec!["127.0.0.1".parse().unwrap()];
        assert_eq!(
            (
                &sim.ros2_robot.interfaces,
                &sim.drive.ros2.interfaces,
                &sim.camera.ros2.interfaces
            ),
            (&lo, &lo, &lo)
        );
        // A real base against the simulated view, and the robots people have.
        let base = load("ros2-base.toml");
        assert_eq!(
            (base.camera.backend, base.drive.backend),
            (CameraBackend::Sim, vs_drive::DriveBackend::Ros2)
        );
        let tb4 = load("turtlebot4-jazzy.toml");
        assert!(tb4.drive.ros2.stamped && tb4.camera.backend == CameraBackend::Ros2);
        let gz = load("gazebo-ros-gz.toml");
        assert!(!gz.drive.ros2.stamped);
    }

    #[test]
    fn a_ros2_camera_with_the_simulated_drive_is_a_valid_deployment() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sim.toml");
        let mut f: DeploymentFile = vs_deployment::load(std::path::Path::new(path)).unwrap();
        f.camera.backend = CameraBackend::Ros2;
        assert_eq!(
            f.validate().unwrap_err().key,
            "vision.desired_image",
            "a real camera needs the goal image"
        );
        f.vision.desired_image = Some("goal.png".into());
        f.validate().unwrap();
    }

    #[test]
    fn the_two_host_configs_split_the_pipeline_and_are_valid() {
        let load = |name: &str| -> DeploymentFile {
            let path = format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"));
            vs_deployment::load(std::path::Path::new(&path)).unwrap()
        };
        let robot = load("two-host-robot.toml");
        let vision = load("two-host-vision.toml");
        let names = |f: &DeploymentFile| f.supervisor.processes.names().collect::<Vec<_>>();
        assert_eq!(names(&robot), ["drive", "link", "control"]);
        assert_eq!(names(&vision), ["link", "camera", "vision"]);
        let (r, v) = (robot.link.unwrap(), vision.link.unwrap());
        assert_eq!(
            (r.host.as_str(), r.peer.as_str()),
            (v.peer.as_str(), v.host.as_str())
        );
        assert_eq!(r.send, v.receive);
        assert_eq!(r.receive, v.send);
        // Everything else is the one-host file's.
        let sim = load("sim.toml");
        assert_eq!(robot.control, sim.control);
        assert_eq!(vision.scene, sim.scene);
    }

    #[test]
    fn a_host_missing_a_service_it_needs_is_refused_with_its_key() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/configs/two-host-robot.toml"
        ))
        .unwrap()
        .replace("extends = \"sim.toml\"", "")
        .replace("receive = [\"epipole_measurements\"]", "receive = []");
        let err = vs_deployment::parse::<DeploymentFile>(&text, "robot.toml").unwrap_err();
        assert!(err.to_string().contains("link.receive"), "{err}");
        let no_link = "[supervisor]\nprocesses = [\"link\", \"drive\"]\n";
        let err = vs_deployment::parse::<DeploymentFile>(no_link, "x.toml").unwrap_err();
        assert!(err.to_string().contains("supervisor.processes"), "{err}");
    }

    #[test]
    fn the_reversing_strategy_is_refused_in_the_pipeline_with_its_key() {
        let err = vs_deployment::parse::<DeploymentFile>(
            "[control.law]\nstrategy = \"three-step-reverse\"\n",
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("control.law.strategy") && err.contains("simulator only"),
            "{err}"
        );
    }

    #[test]
    fn the_shipped_hardware_in_the_loop_config_is_valid() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/hil-serial.toml");
        let f: DeploymentFile = vs_deployment::load(std::path::Path::new(path)).unwrap();
        assert_eq!(f.drive.backend, vs_drive::DriveBackend::Serial);
        assert_eq!(f.drive.serial.unwrap().base.ticks_per_revolution, 4096.0);
        let missing =
            vs_deployment::parse::<DeploymentFile>("[drive]\nbackend = \"serial\"\n", "t.toml")
                .unwrap_err()
                .to_string();
        assert!(missing.contains("`drive.serial` is required"), "{missing}");
    }

    #[test]
    fn the_shipped_robot_config_is_valid_and_its_calibration_reads() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/robot.toml");
        let f: DeploymentFile = vs_deployment::load(std::path::Path::new(path)).unwrap();
        assert_eq!(f.camera.backend, CameraBackend::Device);
        assert_eq!(f.drive.backend, vs_drive::DriveBackend::Serial);
        let kinect = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/configs/kinect-calibration.yml"
        );
        let cal = vs_imaging::calibration::read_camera(std::path::Path::new(kinect)).unwrap();
        let paper = vs_geometry::PinholeCamera::paper_kinect();
        assert_eq!(
            (cal.k[(0, 0)], cal.k[(0, 2)], cal.k[(1, 2)]),
            (paper.fx_px, paper.cx_px, paper.cy_px)
        );
        assert!(cal.distortion.iter().all(|d| *d == 0.0));
    }

    #[test]
    fn a_photo_scene_is_measured_by_natural_features_only_and_excludes_markers() {
        let natural = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sim-natural.toml");
        let f: DeploymentFile = vs_deployment::load(std::path::Path::new(natural)).unwrap();
        assert_eq!(f.scene.photos.as_ref().map(|p| p.walls.len()), Some(3));
        let text = std::fs::read_to_string(natural).unwrap();
        let board = text.replace("target = \"natural\"", "target = \"chessboard\"");
        let e = vs_deployment::parse::<DeploymentFile>(&board, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("vision.target") && e.contains("photos"), "{e}");
        let both = format!(
            "{text}\n[[scene.markers.walls]]\ncentre_m = [0.0, 20.0, 0.0]\ncolumns = 1\nrows = 1\nmarker_m = 1.0\npitch_m = 1.0\n"
        );
        let e = vs_deployment::parse::<DeploymentFile>(&both, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("scene.photos") && e.contains("not both"), "{e}");
        let behind = text.replace(
            "initial_pose = { x_m = 2.0, y_m = 1.0,",
            "initial_pose = { x_m = 2.0, y_m = 15.0,",
        );
        let e = vs_deployment::parse::<DeploymentFile>(&behind, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("scene.initial_pose.y_m"), "{e}");
    }

    #[test]
    fn a_camera_backend_without_what_it_needs_is_refused() {
        let sim_with_calibration = vs_deployment::parse::<DeploymentFile>(
            "[scene]\ncalibration_file = \"c.yml\"\n",
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            sim_with_calibration.contains("scene.calibration_file"),
            "{sim_with_calibration}"
        );
        let device_without_goal =
            vs_deployment::parse::<DeploymentFile>("[camera]\nbackend = \"device\"\n", "t.toml")
                .unwrap_err()
                .to_string();
        assert!(
            device_without_goal.contains("vision.desired_image"),
            "{device_without_goal}"
        );
        let file_without_path =
            vs_deployment::parse::<DeploymentFile>("[camera]\nbackend = \"file\"\n", "t.toml")
                .unwrap_err()
                .to_string();
        assert!(
            file_without_path.contains("camera.file.path"),
            "{file_without_path}"
        );
    }

    #[test]
    fn errors_name_the_key() {
        let unknown = vs_deployment::parse::<DeploymentFile>("[camera]\nrate = 30\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(
            unknown.contains("unknown field `rate`") && unknown.contains("t.toml"),
            "{unknown}"
        );
        let section = vs_deployment::parse::<DeploymentFile>("[camra]\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(section.contains("unknown field `camra`"), "{section}");
        let range =
            vs_deployment::parse::<DeploymentFile>("[control]\nrate_hz = 5000.0\n", "t.toml")
                .unwrap_err()
                .to_string();
        assert!(
            range.contains("`control.rate_hz` must be in [1, 1000], got 5000"),
            "{range}"
        );
        let nested =
            vs_deployment::parse::<DeploymentFile>("[control.law.step2]\ng_2 = -1.0\n", "t.toml")
                .unwrap_err()
                .to_string();
        assert!(nested.contains("control.law.step2.g_2"), "{nested}");
        let typed =
            vs_deployment::parse::<DeploymentFile>("[drive]\ndeadline_ms = \"soon\"\n", "t.toml")
                .unwrap_err()
                .to_string();
        assert!(typed.contains("deadline_ms"), "{typed}");
    }
}
