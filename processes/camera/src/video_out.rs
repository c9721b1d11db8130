//! `camera.video_out`: the simulated camera's frames written to a video with OpenCV's
//! `VideoWriter`, so that the `file` backend can replay a run.
//!
//! Motion-JPEG in AVI: OpenCV encodes it itself (no codec library needed), and at
//! quality 100 the corners found in a decoded frame stay within a few hundredths of a
//! pixel of those in the rendered one (`processes/camera/tests/video_replay.rs`).

use anyhow::{bail, Context, Result};
use opencv::core::{Mat, Size, Vec3b};
use opencv::imgproc;
use opencv::prelude::*;
use opencv::videoio::{self, VideoWriter};
use std::path::Path;

/// Motion-JPEG quality, 0-100.
pub const VIDEO_QUALITY: f64 = 100.0;

/// An open video being written.
pub struct VideoOut {
    writer: VideoWriter,
    size: (i32, i32),
    bgr: Mat,
}

impl VideoOut {
    /// Creates `path` for `width` x `height` colour frames at `rate_hz`.
    pub fn create(path: &Path, rate_hz: f64, width: usize, height: usize) -> Result<Self> {
        let size = (width as i32, height as i32);
        let fourcc = VideoWriter::fourcc('M', 'J', 'P', 'G')?;
        let mut writer = VideoWriter::new_with_backend(
            path.to_string_lossy().as_ref(),
            videoio::CAP_OPENCV_MJPEG,
            fourcc,
            rate_hz,
            Size::new(size.0, size.1),
            true,
        )
        .with_context(|| format!("create video {}", path.display()))?;
        if !writer.is_opened()? {
            bail!(
                "{}: OpenCV cannot write a Motion-JPEG AVI there",
                path.display()
            );
        }
        writer.set(videoio::VIDEOWRITER_PROP_QUALITY, VIDEO_QUALITY)?;
        Ok(Self {
            writer,
            size,
            bgr: Mat::default(),
        })
    }

    /// Appends one RGB8 frame.
    pub fn write_rgb(&mut self, rgb: &[u8]) -> Result<()> {
        let src = Mat::new_rows_cols_with_bytes::<Vec3b>(self.size.1, self.size.0, rgb)?;
        imgproc::cvt_color(&src, &mut self.bgr, imgproc::COLOR_RGB2BGR, 0)?;
        self.writer.write(&self.bgr).context("write a video frame")
    }

    /// Finishes the file.
    pub fn finish(mut self) -> Result<()> {
        self.writer.release().context("finish the video")
    }
}
