//! The `device` and `file` backends: images from OpenCV's `VideoCapture` (a V4L2
//! camera or a video file) or from a folder of image files.

use crate::config::{AtEnd, DeviceConfig, FileConfig};
use crate::image_folder::{is_pattern, list_images};
use anyhow::{anyhow, bail, Context, Result};
use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio::{self, VideoCapture};
use std::path::PathBuf;

enum Source {
    Video(VideoCapture),
    Folder { files: Vec<PathBuf>, next: usize },
}

/// An open image source.
pub struct Capture {
    source: Source,
    /// What it is, for logs and errors.
    name: String,
    frame_rate_hz: f64,
    at_end: AtEnd,
    /// Frames read so far (across loops).
    frames_read: u64,
    /// With `at_end = "hold"`: the newest image.
    last: Option<Mat>,
    /// Whether the source has ended and its last frame is being held.
    holding: bool,
}

fn prop(cap: &VideoCapture, id: i32) -> f64 {
    cap.get(id).unwrap_or(0.0)
}

impl Capture {
    fn new(source: Source, name: String, frame_rate_hz: f64, at_end: AtEnd) -> Self {
        Self {
            source,
            name,
            frame_rate_hz,
            at_end,
            frames_read: 0,
            last: None,
            holding: false,
        }
    }

    /// Opens a V4L2 camera and asks it for `width_px` x `height_px` at `rate_hz`.
    /// Fails if the device is missing or delivers another size: the calibration (and
    /// vision's check of every frame) is for one size.
    pub fn open_device(
        cfg: &DeviceConfig,
        width_px: u32,
        height_px: u32,
        rate_hz: f64,
    ) -> Result<Self> {
        let name = cfg.path.clone();
        let mut cap = match cfg.path.trim().parse::<i32>() {
            Ok(index) => VideoCapture::new(index, videoio::CAP_V4L2),
            Err(_) => VideoCapture::from_file(cfg.path.trim(), videoio::CAP_V4L2),
        }
        .with_context(|| format!("open camera {name}"))?;
        if !cap.is_opened()? {
            bail!("camera {name}: cannot open it with V4L2 (is it plugged in, and may this user read it?)");
        }
        if let Some(f) = &cfg.fourcc {
            let c: Vec<char> = f.chars().collect();
            let code = videoio::VideoWriter::fourcc(c[0], c[1], c[2], c[3])?;
            cap.set(videoio::CAP_PROP_FOURCC, f64::from(code))?;
        }
        cap.set(videoio::CAP_PROP_FRAME_WIDTH, f64::from(width_px))?;
        cap.set(videoio::CAP_PROP_FRAME_HEIGHT, f64::from(height_px))?;
        cap.set(videoio::CAP_PROP_FPS, rate_hz)?;
        let (w, h) = (
            prop(&cap, videoio::CAP_PROP_FRAME_WIDTH),
            prop(&cap, videoio::CAP_PROP_FRAME_HEIGHT),
        );
        if (w as u32, h as u32) != (width_px, height_px) {
            bail!(
                "camera {name} delivers {w}x{h}, not the {width_px}x{height_px} of [scene] camera"
            );
        }
        let fps = prop(&cap, videoio::CAP_PROP_FPS);
        if (fps - rate_hz).abs() > 0.5 {
            tracing::warn!(camera = %name, asked_hz = rate_hz, delivered_hz = fps, "the camera runs at another rate");
        }
        let frame_rate_hz = if fps > 0.0 { fps } else { rate_hz };
        Ok(Self::new(
            Source::Video(cap),
            name,
            frame_rate_hz,
            AtEnd::Stop,
        ))
    }

    /// Opens a video file, a folder of images or a pattern. A folder's images come at
    /// `rate_hz`; a video's at its own rate (or `rate_hz` if it declares none).
    pub fn open_file(cfg: &FileConfig, rate_hz: f64) -> Result<Self> {
        let path = cfg
            .path
            .clone()
            .ok_or_else(|| anyhow!("camera.file.path is not set"))?;
        let name = path.display().to_string();
        if path.is_dir() || is_pattern(&path) {
            let files = list_images(&path)?;
            tracing::info!(source = %name, images = files.len(), rate_hz, "image folder");
            return Ok(Self::new(
                Source::Folder { files, next: 0 },
                name,
                rate_hz,
                cfg.at_end,
            ));
        }
        if !path.is_file() {
            bail!("{name}: no such video, folder or pattern");
        }
        let cap = VideoCapture::from_file(&name, videoio::CAP_ANY)
            .with_context(|| format!("open video {name}"))?;
        if !cap.is_opened()? {
            bail!("{name}: OpenCV cannot open it as a video");
        }
        let declared = prop(&cap, videoio::CAP_PROP_FPS);
        let frame_rate_hz = if declared.is_finite() && declared > 0.0 {
            declared
        } else {
            rate_hz
        };
        tracing::info!(source = %name, frames = prop(&cap, videoio::CAP_PROP_FRAME_COUNT), frame_rate_hz, "video file");
        Ok(Self::new(
            Source::Video(cap),
            name,
            frame_rate_hz,
            cfg.at_end,
        ))
    }

    /// The rate at which frames are due, Hz.
    pub fn frame_rate_hz(&self) -> f64 {
        self.frame_rate_hz
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> u64 {
        self.frames_read
    }

    /// The next image (BGR, BGRA or gray, as OpenCV decodes it); `None` after the last
    /// one unless the source loops. Blocks for a device's next frame.
    pub fn read(&mut self) -> Result<Option<Mat>> {
        for attempt in 0..2 {
            let image = match &mut self.source {
                Source::Video(cap) => {
                    let mut m = Mat::default();
                    let got = cap
                        .read(&mut m)
                        .with_context(|| format!("read {}", self.name))?;
                    (got && !m.empty()).then_some(m)
                }
                Source::Folder { files, next } => match files.get(*next) {
                    Some(p) => {
                        *next += 1;
                        let m = opencv::imgcodecs::imread(
                            p.to_string_lossy().as_ref(),
                            opencv::imgcodecs::IMREAD_UNCHANGED,
                        )
                        .with_context(|| format!("read {}", p.display()))?;
                        if m.empty() {
                            bail!("{}: not an image OpenCV can read", p.display());
                        }
                        Some(m)
                    }
                    None => None,
                },
            };
            if let Some(m) = image {
                self.frames_read += 1;
                if self.at_end == AtEnd::Hold {
                    self.last = Some(m.try_clone()?);
                }
                return Ok(Some(m));
            }
            if let (AtEnd::Hold, Some(last)) = (self.at_end, &self.last) {
                if !self.holding {
                    tracing::info!(source = %self.name, frames = self.frames_read, "end of the source; holding its last frame");
                    self.holding = true;
                }
                return Ok(Some(last.try_clone()?));
            }
            if attempt == 0 && self.at_end == AtEnd::Loop && self.frames_read > 0 {
                self.rewind()?;
                continue;
            }
            break;
        }
        Ok(None)
    }

    fn rewind(&mut self) -> Result<()> {
        tracing::info!(source = %self.name, "end of the source; starting again");
        match &mut self.source {
            Source::Video(cap) => {
                if !cap.set(videoio::CAP_PROP_POS_FRAMES, 0.0)? {
                    bail!("{}: cannot seek back to the first frame", self.name);
                }
            }
            Source::Folder { next, .. } => *next = 0,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::FilePace;
    use opencv::core::{Scalar, Vector, CV_8UC1};

    fn folder_of(levels: &[f64]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for (i, level) in levels.iter().enumerate() {
            let m = Mat::new_rows_cols_with_default(4, 4, CV_8UC1, Scalar::all(*level)).unwrap();
            let path = dir.path().join(format!("f{i}.png"));
            assert!(opencv::imgcodecs::imwrite(
                path.to_string_lossy().as_ref(),
                &m,
                &Vector::new()
            )
            .unwrap());
        }
        dir
    }

    fn levels(cfg: &FileConfig, reads: usize) -> Vec<Option<u8>> {
        let mut c = Capture::open_file(cfg, 10.0).unwrap();
        (0..reads)
            .map(|_| c.read().unwrap().map(|m| m.data_bytes().unwrap()[0]))
            .collect()
    }

    #[test]
    fn a_folder_plays_once_loops_or_holds_its_last_frame() {
        let dir = folder_of(&[10.0, 20.0]);
        let cfg = |at_end| FileConfig {
            path: Some(dir.path().to_path_buf()),
            pace: FilePace::Source,
            at_end,
            vision_timeout_ms: 2000,
        };
        assert_eq!(levels(&cfg(AtEnd::Stop), 3), [Some(10), Some(20), None]);
        assert_eq!(
            levels(&cfg(AtEnd::Loop), 5),
            [Some(10), Some(20), Some(10), Some(20), Some(10)]
        );
        assert_eq!(
            levels(&cfg(AtEnd::Hold), 4),
            [Some(10), Some(20), Some(20), Some(20)]
        );
    }

    #[test]
    fn a_missing_file_is_named() {
        let cfg = FileConfig {
            path: Some("/nonexistent/video.avi".into()),
            ..FileConfig::default()
        };
        let err = Capture::open_file(&cfg, 30.0).err().unwrap().to_string();
        assert!(
            err.contains("/nonexistent/video.avi") && err.contains("no such"),
            "{err}"
        );
    }
}
