//! From a camera frame on the wire to the measurement on the wire: what the vision
//! process does to every frame, and what `vservo replay` does again to recorded ones.

use crate::calibration::CameraCalibration;
use crate::chessboard::BoardSize;
use crate::frame::FrameProcessor;
use crate::process_config::VisionConfig;
use crate::wire::{status_of, to_wire};
use anyhow::{anyhow, Context, Result};
use opencv::prelude::*;
use std::path::Path;
use vs_control::FeatureNorm;
use vs_deployment::SceneConfig;
use vs_geometry::PinholeCamera;
use vs_ipc_types::{EpipoleMeasurement, ImageFrame, MeasurementStatus, MessageHeader, PixelFormat};

/// The per-frame pipeline of one deployment: the processor with its desired image, and
/// what a frame must match.
pub struct FrameMeasurer {
    processor: FrameProcessor,
    desired_px: Vec<[f64; 2]>,
    camera: PinholeCamera,
    k: nalgebra::Matrix3<f64>,
    feature_norm: FeatureNorm,
}

impl FrameMeasurer {
    /// Builds the pipeline of `[scene]` and `[vision]` with the desired image at
    /// `desired_image`.
    pub fn new(scene: &SceneConfig, cfg: &VisionConfig, desired_image: &Path) -> Result<Self> {
        let cal = CameraCalibration::for_scene(&scene.camera, scene.calibration_file.as_deref())?;
        let desired = opencv::imgcodecs::imread(
            desired_image.to_string_lossy().as_ref(),
            opencv::imgcodecs::IMREAD_GRAYSCALE,
        )
        .with_context(|| format!("read {}", desired_image.display()))?;
        if desired.empty() {
            anyhow::bail!(
                "desired image {}: not found or not an image",
                desired_image.display()
            );
        }
        let board = BoardSize {
            columns: scene.target.inner_columns,
            rows: scene.target.inner_rows,
        };
        let k = cal.k;
        let processor = FrameProcessor::new(cal, board, &desired, cfg.frame_config(scene))
            .map_err(|e| anyhow!("desired image {}: {e}", desired_image.display()))?;
        let desired_px = processor.desired_corners_px();
        // The metric image plane of the laws is that of the calibrated `K` (with a
        // calibration file, `[scene] camera` gives only the size and focal distance).
        let c = scene.camera;
        let camera = PinholeCamera::new(
            k[(0, 0)],
            k[(1, 1)],
            k[(0, 2)],
            k[(1, 2)],
            c.width_px,
            c.height_px,
            c.focal_length_m,
        )
        .map_err(|e| anyhow!("calibration: {e}"))?;
        Ok(Self {
            processor,
            desired_px,
            camera,
            k,
            feature_norm: cfg.feature_norm,
        })
    }

    /// One frame to one message; never fails: a bad frame is a measurement with a
    /// reason. A frame whose size or intrinsics differ from the deployment's camera is
    /// `BadFrame`: its pixels would be read with the wrong `K`.
    pub fn measure(&mut self, frame: &ImageFrame, header: MessageHeader) -> EpipoleMeasurement {
        let k = &self.k;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        let same_k = close(frame.fx_px, k[(0, 0)])
            && close(frame.fy_px, k[(1, 1)])
            && close(frame.cx_px, k[(0, 2)])
            && close(frame.cy_px, k[(1, 2)]);
        if !same_k
            || frame.width_px != self.camera.width_px
            || frame.height_px != self.camera.height_px
            || !frame.fits()
        {
            tracing::warn!(
                fx = frame.fx_px,
                width = frame.width_px,
                height = frame.height_px,
                expected_fx = k[(0, 0)],
                "frame does not match the deployment's camera"
            );
            return EpipoleMeasurement::invalid(header, MeasurementStatus::BadFrame);
        }
        let channels = match frame.format.get() {
            Some(PixelFormat::Rgb8) => 3,
            Some(PixelFormat::Gray8) => 1,
            None => {
                tracing::warn!(format = frame.format.raw(), "frame with no pixel format");
                return EpipoleMeasurement::invalid(header, MeasurementStatus::BadFrame);
            }
        };
        let used = frame.used_bytes();
        match self.processor.process_buffer(
            &frame.pixels[..used],
            frame.width_px as usize,
            frame.height_px as usize,
            channels,
        ) {
            Ok(m) => to_wire(
                header,
                &m,
                &self.desired_px,
                &self.camera,
                self.feature_norm,
            ),
            Err(reason) => {
                tracing::debug!(%reason, "no measurement");
                EpipoleMeasurement::invalid(header, status_of(&reason))
            }
        }
    }
}
