//! From a camera frame on the wire to the measurement on the wire: what the vision
//! process does to every frame, and what `vservo replay` does again to recorded ones.

use crate::config::{VisionConfig, VisionTarget};
use crate::heading_continuity::HeadingContinuity;
use crate::measurement_message::{epipolar_to_wire, status_of, to_wire};
use anyhow::{anyhow, Context, Result};
use opencv::prelude::*;
use std::path::Path;
use vs_deployment::SceneConfig;
use vs_estimators::no_measurement::NoMeasurement;
use vs_features::board::chessboard::BoardSize;
use vs_features::board::frame_processor::{image_from_buffer, FrameProcessor};
use vs_features::epipolar_frame::EpipolarFrames;
use vs_geometry::FeatureNorm;
use vs_geometry::PinholeCamera;
use vs_imaging::calibration::CameraCalibration;
use vs_ipc_types::{EpipoleMeasurement, ImageFrame, MeasurementStatus, MessageHeader, PixelFormat};

/// The processor of the configured target.
enum Processor {
    /// The chessboard, and its desired corners.
    Board {
        processor: Box<FrameProcessor>,
        desired_px: Vec<[f64; 2]>,
    },
    /// Markers or natural features, through the fundamental matrix.
    Epipolar(Box<EpipolarFrames>),
}

/// The per-frame pipeline of one deployment: the processor with its desired image, and
/// what a frame must match.
pub struct FrameMeasurer {
    processor: Processor,
    camera: PinholeCamera,
    k: nalgebra::Matrix3<f64>,
    feature_norm: FeatureNorm,
    heading: HeadingContinuity,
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
        let k = cal.k;
        let in_desired =
            |e: NoMeasurement| anyhow!("desired image {}: {e}", desired_image.display());
        let processor = match cfg.target {
            VisionTarget::Chessboard => {
                let board = BoardSize {
                    columns: scene.target.inner_columns,
                    rows: scene.target.inner_rows,
                };
                let processor = FrameProcessor::new(cal, board, &desired, cfg.frame_config(scene))
                    .map_err(in_desired)?;
                let desired_px = processor.desired_corners_px();
                Processor::Board {
                    processor: Box::new(processor),
                    desired_px,
                }
            }
            VisionTarget::Markers => Processor::Epipolar(Box::new(
                EpipolarFrames::markers(cal, &desired, cfg.epipolar_config(scene))
                    .map_err(in_desired)?,
            )),
            VisionTarget::Natural => Processor::Epipolar(Box::new(
                EpipolarFrames::natural(cal, &desired, cfg.epipolar_config(scene))
                    .map_err(in_desired)?,
            )),
        };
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
            camera,
            k,
            feature_norm: cfg.feature_norm,
            heading: HeadingContinuity::new(cfg.heading_continuity),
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
        let (bytes, w, h) = (
            &frame.pixels[..used],
            frame.width_px as usize,
            frame.height_px as usize,
        );
        let out = match &mut self.processor {
            Processor::Board {
                processor,
                desired_px,
            } => processor
                .process_buffer(bytes, w, h, channels)
                .map(|m| to_wire(header, &m, desired_px, &self.camera, self.feature_norm)),
            Processor::Epipolar(p) => image_from_buffer(bytes, w, h, channels)
                .and_then(|image| p.process(&image))
                .map(|m| epipolar_to_wire(header, &m, &self.camera, self.feature_norm)),
        };
        let mut message = out.unwrap_or_else(|reason| {
            tracing::debug!(%reason, "no measurement");
            EpipoleMeasurement::invalid(header, status_of(&reason))
        });
        let jumped = message.status == MeasurementStatus::Valid
            && message.rotation_defined.is_true()
            && !self
                .heading
                .admit(header.stamps.capture_ns, message.heading_error_rad);
        if jumped {
            // What was measured stays in the message, for the recording and the
            // report; control acts only on `Valid`.
            message.status = MeasurementStatus::Inconsistent.into();
        }
        message
    }

    /// Frames flagged by the heading's continuity check since the start.
    pub fn inconsistent_frames(&self) -> u64 {
        self.heading.flagged_total()
    }
}
