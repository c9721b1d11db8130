//! The simulated backend's frame: the scene rendered from the drive's true pose, with
//! the sensor's blur and noise, written into the loaned frame (and, optionally, into a
//! Motion-JPEG video). `main.rs` loans the frame, stamps and sends it.

use crate::config::CameraConfig;
use crate::video_out::VideoOut;
use anyhow::{Context, Result};
use vs_deployment::SceneConfig;
use vs_geometry::Pose2;
use vs_imaging::sensor::{blur_gray, PixelNoise};
use vs_imaging::SimView;
use vs_ipc_types::{ImageFrame, PixelFormat};

/// The clock readings of one frame's stages (ns of `CLOCK_MONOTONIC`), for the
/// debug log.
#[derive(Debug, Default, Clone, Copy)]
pub struct FillTimes {
    /// The frame's pixels start.
    pub fill_start_ns: u64,
    /// Rendered (and blurred).
    pub render_end_ns: u64,
    /// Noise added.
    pub noise_end_ns: u64,
}

/// The simulated camera between frames.
pub struct SimCamera {
    view: SimView,
    width: usize,
    height: usize,
    noise: Option<PixelNoise>,
    blur_sigma_px: f64,
    /// The gray image blurred before it becomes RGB; empty without blur.
    gray: Vec<u8>,
    video: Option<VideoOut>,
}

impl SimCamera {
    /// The scene of `[scene]` with `[camera]`'s sensor and video output.
    pub fn new(scene: &SceneConfig, cfg: &CameraConfig) -> Result<Self> {
        let view = SimView::new(
            scene.camera,
            scene.target,
            scene.markers.as_ref(),
            scene.photos.as_ref(),
        )?;
        let (width, height) = view.size_px();
        let video = cfg
            .video_out
            .as_deref()
            .map(|p| VideoOut::create(p, cfg.rate_hz, width, height))
            .transpose()?;
        Ok(Self {
            view,
            width,
            height,
            noise: PixelNoise::new(cfg.noise_std_gray, cfg.seed),
            blur_sigma_px: cfg.blur_sigma_px,
            gray: vec![
                0u8;
                if cfg.blur_sigma_px > 0.0 {
                    width * height
                } else {
                    0
                }
            ],
            video,
        })
    }

    /// Renders what the camera sees from `pose` into `frame` (RGB), with blur and
    /// noise, and appends it to the video; `now_ns` reads the clock for the stages.
    pub fn fill(
        &mut self,
        pose: &Pose2,
        frame: &mut ImageFrame,
        now_ns: impl Fn() -> u64,
    ) -> Result<FillTimes> {
        let (w, h) = (self.width, self.height);
        let mut times = FillTimes {
            fill_start_ns: now_ns(),
            ..FillTimes::default()
        };
        (frame.width_px, frame.height_px, frame.format) =
            (w as u32, h as u32, PixelFormat::Rgb8.into());
        let pixels = &mut frame.pixels[..3 * w * h];
        if self.gray.is_empty() {
            self.view.render_rgb(pose, pixels)?;
        } else {
            self.view.render_gray(pose, &mut self.gray)?;
            blur_gray(&mut self.gray, w, h, self.blur_sigma_px).context("blur")?;
            for (rgb, g) in pixels.chunks_exact_mut(3).zip(&self.gray) {
                rgb.copy_from_slice(&[*g, *g, *g]);
            }
        }
        times.render_end_ns = now_ns();
        if let Some(noise) = self.noise.as_mut() {
            noise.apply(pixels);
        }
        times.noise_end_ns = now_ns();
        if let Some(v) = self.video.as_mut() {
            v.write_rgb(pixels)?;
        }
        Ok(times)
    }

    /// Closes the video, if any.
    pub fn finish(self) -> Result<()> {
        self.video.map_or(Ok(()), VideoOut::finish)
    }
}
