//! `vs-camera`: the camera process (backend `sim`). Follows the simulated drive's true
//! pose, renders the target at the configured rate straight into a loaned
//! shared-memory frame, publishes it and wakes vision with an event.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vs_camera::sensor::{blur_gray, PixelNoise};
use vs_camera::{CameraFile, Renderer};
use vs_deployment::{announce_ready, init_logging};
use vs_geometry::Pose2;
use vs_ipc_types::services::{process_node, open_drive_state, open_frame_events, open_image_frames};
use vs_ipc_types::{monotonic_ns, ImageFrame, MessageHeader, PixelFormat};

#[derive(Parser)]
#[command(name = "vs-camera", about = "Camera process, simulated backend")]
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

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    let file: CameraFile = vs_deployment::load_or_default(args.config.as_deref())?;
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let cfg = file.camera;
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    // One loan at a time: the pool holds what the subscribers can hold plus this one.
    let frames = open_image_frames(&node)?.publisher_builder().max_loaned_samples(1).create().map_err(|e| anyhow!("publish frames: {e:?}"))?;
    let notifier = open_frame_events(&node)?.notifier_builder().create().map_err(|e| anyhow!("notify frames: {e:?}"))?;
    let states = open_drive_state(&node)?.subscriber_builder().create().map_err(|e| anyhow!("subscribe to drive state: {e:?}"))?;

    let renderer = Renderer::new(file.scene.camera, file.scene.target);
    let (width, height) = renderer.size_px();
    let cam = file.scene.camera;
    let mut noise = PixelNoise::new(cfg.noise_std_gray, cfg.seed);
    let mut gray = vec![0u8; if cfg.blur_sigma_px > 0.0 { width * height } else { 0 }];
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    let mut pose: Option<Pose2> = None;
    let mut sequence = 0u64;
    let mut next = Instant::now();
    announce_ready();
    tracing::info!(%prefix, rate_hz = cfg.rate_hz, "camera ready; waiting for the drive's pose");
    loop {
        while let Some(state) = states.receive().map_err(|e| anyhow!("receive drive state: {e:?}"))? {
            pose = Some(Pose2::new(state.true_pose.x_m, state.true_pose.y_m, state.true_pose.theta_rad));
        }
        if let Some(pose) = pose {
            let _span = tracing::debug_span!("frame", sequence).entered();
            let capture_ns = monotonic_ns();
            let mut slot = frames.loan_uninit().map_err(|e| anyhow!("loan frame: {e:?}"))?;
            let frame = ImageFrame::init_in_place(slot.payload_mut());
            frame.header = MessageHeader::new(sequence);
            frame.header.stamps.capture_ns = capture_ns;
            (frame.width_px, frame.height_px, frame.format) = (width as u32, height as u32, PixelFormat::Rgb8);
            (frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px) = (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px);
            let pixels = &mut frame.pixels[..3 * width * height];
            if gray.is_empty() {
                renderer.render_rgb(&pose, pixels);
            } else {
                renderer.render_gray(&pose, &mut gray);
                blur_gray(&mut gray, width, height, cfg.blur_sigma_px).context("blur")?;
                for (rgb, g) in pixels.chunks_exact_mut(3).zip(&gray) {
                    rgb.copy_from_slice(&[*g, *g, *g]);
                }
            }
            if let Some(noise) = noise.as_mut() {
                noise.apply(pixels);
            }
            // SAFETY: init_in_place initialised the whole payload.
            let sample = unsafe { slot.assume_init() };
            sample.send().map_err(|e| anyhow!("send frame: {e:?}"))?;
            notifier.notify().map_err(|e| anyhow!("notify frame: {e:?}"))?;
            tracing::debug!(render_ms = (monotonic_ns() - capture_ns) as f64 * 1e-6, "frame published");
            sequence += 1;
        }
        next += period;
        let now = Instant::now();
        if next < now {
            next = now; // fell behind (rendering slower than the rate): do not burst
        }
        if node.wait(next - now).is_err() {
            tracing::info!("signal received, camera stopping");
            break;
        }
    }
    Ok(())
}
