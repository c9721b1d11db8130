//! `vs-camera`: the camera process. Backend `sim` follows the simulated drive's true
//! pose and renders the target straight into a loaned shared-memory frame; `device`
//! and `file` read images with OpenCV and convert them into the loaned frame; `ros2`
//! takes a ROS 2 camera's images. Each
//! frame is published and vision is woken with an event.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vs_camera::capture::Capture;
use vs_camera::config::{CameraBackend, CameraConfig, FilePace};
use vs_camera::frame_fill::fill_frame;
use vs_camera::pose_age::PoseAgeGate;
use vs_camera::ros2::Ros2Camera;
use vs_camera::sim_camera::{FillTimes, SimCamera};
use vs_camera::CameraFile;
use vs_deployment::{announce_ready, init_logging, SceneConfig};
use vs_geometry::Pose2;
use vs_imaging::calibration::CameraCalibration;
use vs_ipc_types::services::{
    open_drive_state, open_epipole_measurements, open_frame_events, open_image_frames, process_node,
};
use vs_ipc_types::{
    monotonic_ns, HeartbeatSender, ImageFrame, MessageHeader, ProcessRole, TickCounts,
};

#[derive(Parser)]
#[command(
    name = "vs-camera",
    about = "Camera process: simulated, V4L2 device or file replay"
)]
struct Args {
    /// Deployment file (`configs/sim.toml`); built-in defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// iceoryx2 resource prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Log one JSON object per line.
    #[arg(long)]
    log_json: bool,
}

/// The frame channel, its event, and what every frame carries.
struct FrameOut {
    frames: Publisher<ipc::Service, ImageFrame, ()>,
    notifier: Notifier<ipc::Service>,
    /// `(f_x, f_y, c_x, c_y)`, pixels, stamped on every frame.
    intrinsics: [f64; 4],
    sequence: u64,
    /// The shared-memory slots this process has initialised in full once (by
    /// address): a frame loaned in one of them again only has its fields reset.
    initialised_slots: std::collections::HashSet<usize>,
    /// Beats from every loop of the backends, waits included.
    heartbeat: HeartbeatSender,
}

impl FrameOut {
    /// Loans a frame, stamps it, lets `fill` write the image, sends it and signals
    /// vision. Returns the capture stamp.
    fn publish(
        &mut self,
        capture_ns: u64,
        fill: impl FnOnce(&mut ImageFrame) -> Result<()>,
    ) -> Result<u64> {
        let mut slot = self
            .frames
            .loan_uninit()
            .map_err(|e| anyhow!("loan frame: {e:?}"))?;
        let payload = slot.payload_mut();
        let frame = if self.initialised_slots.insert(payload.as_ptr() as usize) {
            ImageFrame::init_in_place(payload)
        } else {
            // SAFETY: this process initialised every byte of this slot in an earlier
            // publish (the branch above), and vision only reads it.
            unsafe { ImageFrame::reset_fields_in_place(payload) }
        };
        frame.header = MessageHeader::new(self.sequence);
        frame.header.stamps.capture_ns = capture_ns;
        [frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px] = self.intrinsics;
        fill(frame)?;
        frame.header.stamps.camera_out_ns = monotonic_ns();
        // SAFETY: the whole payload is initialised (above).
        let sample = unsafe { slot.assume_init() };
        sample.send().map_err(|e| anyhow!("send frame: {e:?}"))?;
        self.notifier
            .notify()
            .map_err(|e| anyhow!("notify frame: {e:?}"))?;
        self.sequence += 1;
        self.beat()?;
        Ok(capture_ns)
    }

    /// A heartbeat, if one is due.
    fn beat(&mut self) -> Result<()> {
        self.heartbeat
            .beat_if_due(TickCounts::default())
            .map_err(|e| anyhow!(e))
    }

    /// Sleeps for `duration` (beating) or returns `false` on a signal.
    fn sleep(&mut self, node: &Node<ipc::Service>, duration: Duration) -> Result<bool> {
        self.beat()?;
        Ok(vs_ipc_types::shutdown::sleep(node, duration))
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    // Only SIGINT and SIGTERM stop the process; SIGHUP is ignored.
    vs_ipc_types::shutdown::install()?;
    let file: CameraFile = vs_deployment::load_or_default(args.config.as_deref())?;
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let cal =
        CameraCalibration::for_scene(&file.scene.camera, file.scene.calibration_file.as_deref())?;
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    // One loan at a time: the pool holds what the subscribers can hold plus this one.
    let frames = open_image_frames(&node)?
        .publisher_builder()
        .max_loaned_samples(1)
        .create()
        .map_err(|e| anyhow!("publish frames: {e:?}"))?;
    let notifier = open_frame_events(&node)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("notify frames: {e:?}"))?;
    let heartbeat = HeartbeatSender::new(&node, ProcessRole::Camera).map_err(|e| anyhow!(e))?;
    let mut out = FrameOut {
        frames,
        notifier,
        intrinsics: [cal.k[(0, 0)], cal.k[(1, 1)], cal.k[(0, 2)], cal.k[(1, 2)]],
        sequence: 0,
        initialised_slots: Default::default(),
        heartbeat,
    };
    match file.section.backend {
        CameraBackend::Sim => run_sim(&node, &mut out, &file.scene, &file.section),
        CameraBackend::Device | CameraBackend::File => {
            run_capture(&node, &mut out, &file.scene, &file.section)
        }
        CameraBackend::Ros2 => run_ros2(&node, &mut out, &file.scene, &file.section, cal),
    }
}

/// Sleeps until `next` (or returns `false` on a signal), not bursting after overruns.
fn sleep_until(node: &Node<ipc::Service>, next: &mut Instant, period: Duration) -> bool {
    *next += period;
    let now = Instant::now();
    if *next < now {
        *next = now; // fell behind: do not burst
    }
    vs_ipc_types::shutdown::sleep_until(node, *next)
}

/// Backend `sim`: renders from the drive's true pose at `camera.rate_hz`.
fn run_sim(
    node: &Node<ipc::Service>,
    out: &mut FrameOut,
    scene: &SceneConfig,
    cfg: &CameraConfig,
) -> Result<()> {
    let states = open_drive_state(node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to drive state: {e:?}"))?;
    let mut camera = SimCamera::new(scene, cfg)?;
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    let mut pose: Option<(Pose2, u64)> = None;
    let mut gate = PoseAgeGate::new(cfg.pose_max_age_ms);
    let mut next = Instant::now();
    announce_ready();
    tracing::info!(rate_hz = cfg.rate_hz, video_out = ?cfg.video_out, "simulated camera ready; waiting for the drive's pose");
    loop {
        out.beat()?;
        while let Some(state) = states
            .receive()
            .map_err(|e| anyhow!("receive drive state: {e:?}"))?
        {
            let p = state.true_pose;
            pose = Some((Pose2::new(p.x_m, p.y_m, p.theta_rad), state.published_ns));
        }
        if let Some((pose, _)) = pose.filter(|(_, at)| gate.admit(*at, monotonic_ns())) {
            let _span = tracing::debug_span!("frame", sequence = out.sequence).entered();
            let mut times = FillTimes::default();
            let capture_ns = out.publish(monotonic_ns(), |frame| {
                times = camera.fill(&pose, frame, monotonic_ns)?;
                Ok(())
            })?;
            let ms = |from: u64, to: u64| to.saturating_sub(from) as f64 * 1e-6;
            let end_ns = monotonic_ns();
            tracing::debug!(
                loan_ms = ms(capture_ns, times.fill_start_ns),
                render_ms = ms(times.fill_start_ns, times.render_end_ns),
                noise_ms = ms(times.render_end_ns, times.noise_end_ns),
                send_ms = ms(times.noise_end_ns, end_ns),
                total_ms = ms(capture_ns, end_ns),
                "frame published"
            );
        }
        if !sleep_until(node, &mut next, period) {
            tracing::info!("signal received, camera stopping");
            break;
        }
    }
    tracing::info!(
        frames_skipped = gate.skipped_total(),
        "frames not rendered because the drive's pose was stale"
    );
    camera.finish()
}

/// Backend `ros2`: each usable frame as it arrives, stamped with its capture time.
fn run_ros2(
    node: &Node<ipc::Service>,
    out: &mut FrameOut,
    scene: &SceneConfig,
    cfg: &CameraConfig,
    cal: CameraCalibration,
) -> Result<()> {
    let size = (scene.camera.width_px, scene.camera.height_px);
    let mut camera = Ros2Camera::new(&cfg.ros2, cal, size)?;
    announce_ready();
    loop {
        if let Some(f) = camera.poll() {
            out.publish(f.stamp.monotonic_ns, |frame| {
                fill_frame(frame, &f.image, size)
            })?;
        }
        if !out.sleep(node, Duration::from_millis(1))? {
            tracing::info!(dropped = camera.dropped, "signal received, camera stopping");
            return Ok(());
        }
    }
}

/// Backends `device` and `file`.
fn run_capture(
    node: &Node<ipc::Service>,
    out: &mut FrameOut,
    scene: &SceneConfig,
    cfg: &CameraConfig,
) -> Result<()> {
    let size = (scene.camera.width_px, scene.camera.height_px);
    let is_device = cfg.backend == CameraBackend::Device;
    let mut capture = if is_device {
        Capture::open_device(&cfg.device, size.0, size.1, cfg.rate_hz)?
    } else {
        Capture::open_file(&cfg.file, cfg.rate_hz)?
    };
    let fastest = !is_device && cfg.file.pace == FilePace::Fastest;
    // Pace `fastest` waits for vision's measurement of each frame.
    let measurements = if fastest {
        Some(
            open_epipole_measurements(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("subscribe to measurements: {e:?}"))?,
        )
    } else {
        None
    };
    let period = Duration::from_secs_f64(1.0 / capture.frame_rate_hz());
    let vision_timeout = Duration::from_millis(cfg.file.vision_timeout_ms);
    announce_ready();
    tracing::info!(backend = ?cfg.backend, frame_rate_hz = capture.frame_rate_hz(), fastest, "camera ready");
    if let Some(m) = &measurements {
        // Vision publishes "no frame" measurements while it waits: the first one says
        // it is there, so the first frame is not sent into the void.
        tracing::info!("waiting for vision");
        while m
            .receive()
            .map_err(|e| anyhow!("receive measurement: {e:?}"))?
            .is_none()
        {
            if !out.sleep(node, Duration::from_millis(5))? {
                return Ok(());
            }
        }
    }
    let mut next = Instant::now();
    loop {
        let Some(image) = capture.read()? else {
            tracing::info!(
                frames = capture.frames_read(),
                "end of the source: no more frames"
            );
            while out.sleep(node, Duration::from_millis(50))? {}
            return Ok(());
        };
        let capture_ns = out.publish(monotonic_ns(), |frame| fill_frame(frame, &image, size))?;
        let keep_going = if let Some(m) = &measurements {
            let until = Instant::now() + vision_timeout;
            loop {
                if Instant::now() >= until {
                    tracing::warn!(timeout = ?vision_timeout, sequence = out.sequence - 1, "no measurement of the frame from vision; sending the next");
                    break true;
                }
                let mut measured = false;
                while let Some(s) = m
                    .receive()
                    .map_err(|e| anyhow!("receive measurement: {e:?}"))?
                {
                    measured |= s.header.stamps.capture_ns == capture_ns;
                }
                if measured {
                    break true;
                }
                if !out.sleep(node, Duration::from_micros(500))? {
                    break false;
                }
            }
        } else if is_device {
            vs_ipc_types::shutdown::sleep(node, Duration::ZERO) // the device paces the loop
        } else {
            sleep_until(node, &mut next, period)
        };
        if !keep_going {
            tracing::info!("signal received, camera stopping");
            return Ok(());
        }
    }
}
