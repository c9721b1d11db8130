//! What the simulated camera renders: the chessboard ([`Renderer`]); with
//! `[scene] markers`, the non-planar marker walls
//! ([`crate::marker_render::MarkerTarget`]); with `[scene] photos`, walls of real
//! photographs ([`crate::photo_render::PhotoTarget`]).

use crate::board_render::Renderer;
use crate::marker_render::MarkerTarget;
use crate::photo_render::PhotoTarget;
use crate::sensor::PixelNoise;
use anyhow::{Context, Result};
use opencv::core::Mat;
use opencv::prelude::*;
use vs_geometry::{ChessboardTarget, MarkerScene, PhotoScene, PinholeCamera, Pose2};

/// The simulated camera's scene.
pub enum SimView {
    /// The planar chessboard of `[scene] target`.
    Board(Renderer),
    /// The marker walls of `[scene] markers`.
    Markers {
        /// The camera model.
        camera: PinholeCamera,
        /// The markers in the world.
        target: MarkerTarget,
    },
    /// The photographs of `[scene] photos`.
    Photos {
        /// The camera model.
        camera: PinholeCamera,
        /// The walls with their photographs.
        target: PhotoTarget,
    },
}

impl SimView {
    /// The scene a deployment's `[scene]` describes: the photographs where it has
    /// `photos` (read here: an error names the wall and its file), the marker walls
    /// where it has `markers`, else the chessboard `board`.
    pub fn new(
        camera: PinholeCamera,
        board: ChessboardTarget,
        markers: Option<&MarkerScene>,
        photos: Option<&PhotoScene>,
    ) -> Result<Self> {
        Ok(match (photos, markers) {
            (Some(p), _) => Self::Photos {
                camera,
                target: PhotoTarget::from_scene(p)?,
            },
            (None, Some(m)) => Self::Markers {
                camera,
                target: MarkerTarget::from_scene(m),
            },
            (None, None) => Self::Board(Renderer::new(camera, board)),
        })
    }

    /// `(width, height)`, pixels.
    pub fn size_px(&self) -> (usize, usize) {
        match self {
            Self::Board(r) => r.size_px(),
            Self::Markers { camera, .. } | Self::Photos { camera, .. } => {
                (camera.width_px as usize, camera.height_px as usize)
            }
        }
    }

    /// Renders 8-bit gray into `out` (`width * height` bytes).
    pub fn render_gray(&self, pose: &Pose2, out: &mut [u8]) -> Result<()> {
        match self {
            Self::Board(r) => {
                r.render_gray(pose, out);
                Ok(())
            }
            Self::Markers { camera, target } => {
                let image = target.render(camera, pose).context("render the markers")?;
                copy_gray(&image, out)
            }
            Self::Photos { camera, target } => {
                let image = target
                    .render(camera, pose)
                    .context("render the photographs")?;
                copy_gray(&image, out)
            }
        }
    }

    /// Renders 8-bit gray as a one-channel `Mat`, with the sensor's noise when given.
    pub fn render_gray_mat(&self, pose: &Pose2, noise: Option<&mut PixelNoise>) -> Result<Mat> {
        let (w, h) = self.size_px();
        let mut px = vec![0u8; w * h];
        self.render_gray(pose, &mut px)?;
        if let Some(n) = noise {
            n.apply(&mut px);
        }
        Ok(Mat::from_slice(&px)?.reshape(1, h as i32)?.try_clone()?)
    }

    /// Renders RGB8 (equal channels) into `out` (`3 * width * height` bytes).
    pub fn render_rgb(&self, pose: &Pose2, out: &mut [u8]) -> Result<()> {
        match self {
            Self::Board(r) => {
                r.render_rgb(pose, out);
                Ok(())
            }
            Self::Markers { .. } | Self::Photos { .. } => {
                let (w, h) = self.size_px();
                let mut gray = vec![0u8; w * h];
                self.render_gray(pose, &mut gray)?;
                for (rgb, g) in out.chunks_exact_mut(3).zip(&gray) {
                    rgb.copy_from_slice(&[*g, *g, *g]);
                }
                Ok(())
            }
        }
    }
}

fn copy_gray(image: &Mat, out: &mut [u8]) -> Result<()> {
    let bytes = image.data_bytes().context("rendered frame")?;
    anyhow::ensure!(
        bytes.len() == out.len(),
        "rendered {} bytes for a {}-byte frame",
        bytes.len(),
        out.len()
    );
    out.copy_from_slice(bytes);
    Ok(())
}
