//! The simulated robot's camera: the project's renderer ([`vs_imaging::SimView`])
//! from the base's pose, with its sensor noise, as a ROS 2 `Image` or
//! `CompressedImage`, and the deployment's calibration as `CameraInfo`.

use crate::config::{ImageOut, Ros2RobotConfig};
use anyhow::{bail, Context, Result};
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use vs_deployment::SceneConfig;
use vs_geometry::Pose2;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::SimView;
use vs_ros2::messages::{CameraInfo, CompressedImage, Header, Image};

/// One rendered frame, in the form the configuration publishes.
pub enum RenderedImage {
    /// `sensor_msgs/Image`.
    Raw(Image),
    /// `sensor_msgs/CompressedImage`.
    Compressed(CompressedImage),
}

/// The camera between frames.
pub struct SimRobotCamera {
    view: SimView,
    size: (usize, usize),
    noise: Option<PixelNoise>,
    out: ImageOut,
    jpeg_quality: i32,
    info: CameraInfo,
}

/// `CameraInfo` of `calibration` for `size` (w, h): `plumb_bob` for up to five
/// coefficients, `rational_polynomial` for up to eight.
pub fn camera_info(calibration: &CameraCalibration, size: (u32, u32)) -> Result<CameraInfo> {
    // OpenCV may list 14 coefficients, the ones past the model's zero.
    let d = &calibration.distortion;
    let used = d.iter().rposition(|v| *v != 0.0).map_or(0, |i| i + 1);
    let (model, count) = match used {
        0..=5 => ("plumb_bob", 5),
        6..=8 => ("rational_polynomial", 8),
        n => {
            bail!("{n} distortion coefficients: CameraInfo carries at most 8 (rational_polynomial)")
        }
    };
    let coefficients: Vec<f64> = (0..count)
        .map(|i| d.get(i).copied().unwrap_or(0.0))
        .collect();
    let k = &calibration.k;
    let (fx, fy, cx, cy) = (k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]);
    Ok(CameraInfo {
        width: size.0,
        height: size.1,
        distortion_model: model.into(),
        d: coefficients,
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..Default::default()
    })
}

impl SimRobotCamera {
    /// The scene of `[scene]` seen by the robot's camera.
    pub fn new(scene: &SceneConfig, cfg: &Ros2RobotConfig) -> Result<Self> {
        let view = SimView::new(
            scene.camera,
            scene.target,
            scene.markers.as_ref(),
            scene.photos.as_ref(),
        )?;
        let size = view.size_px();
        let calibration =
            CameraCalibration::for_scene(&scene.camera, scene.calibration_file.as_deref())?;
        Ok(Self {
            view,
            size,
            noise: PixelNoise::new(cfg.noise_std_gray, cfg.seed),
            out: cfg.image_out,
            jpeg_quality: cfg.jpeg_quality,
            info: camera_info(&calibration, (size.0 as u32, size.1 as u32))?,
        })
    }

    /// The calibration message, stamped with `header`.
    pub fn info(&self, header: &Header) -> CameraInfo {
        CameraInfo {
            header: header.clone(),
            ..self.info.clone()
        }
    }

    /// What the camera sees from `pose`, stamped with `header`.
    pub fn render(&mut self, pose: &Pose2, header: &Header) -> Result<RenderedImage> {
        let (w, h) = self.size;
        let gray = self.out == ImageOut::Mono8;
        let channels = if gray { 1 } else { 3 };
        let mut pixels = vec![0u8; channels * w * h];
        if gray {
            self.view.render_gray(pose, &mut pixels)?;
        } else {
            self.view.render_rgb(pose, &mut pixels)?;
        }
        if let Some(n) = self.noise.as_mut() {
            n.apply(&mut pixels);
        }
        let raw = |encoding: &str, data: Vec<u8>| Image {
            header: header.clone(),
            height: h as u32,
            width: w as u32,
            encoding: encoding.into(),
            is_bigendian: 0,
            step: (channels * w) as u32,
            data,
        };
        Ok(match self.out {
            ImageOut::Rgb8 => RenderedImage::Raw(raw("rgb8", pixels)),
            ImageOut::Mono8 => RenderedImage::Raw(raw("mono8", pixels)),
            ImageOut::Png | ImageOut::Jpeg => {
                let rgb = Mat::new_rows_cols_with_bytes::<opencv::core::Vec3b>(
                    h as i32, w as i32, &pixels,
                )?;
                let mut bgr = Mat::default();
                opencv::imgproc::cvt_color(&rgb, &mut bgr, opencv::imgproc::COLOR_RGB2BGR, 0)?;
                let (ext, params, format) = if self.out == ImageOut::Png {
                    (".png", Vector::<i32>::new(), "bgr8; png compressed bgr8")
                } else {
                    (
                        ".jpg",
                        Vector::from_slice(&[
                            opencv::imgcodecs::IMWRITE_JPEG_QUALITY,
                            self.jpeg_quality,
                        ]),
                        "bgr8; jpeg compressed bgr8",
                    )
                };
                let mut data = Vector::<u8>::new();
                opencv::imgcodecs::imencode(ext, &bgr, &mut data, &params)
                    .with_context(|| format!("encode the frame as {ext}"))?;
                RenderedImage::Compressed(CompressedImage {
                    header: header.clone(),
                    format: format.into(),
                    data: data.to_vec(),
                })
            }
        })
    }
}
