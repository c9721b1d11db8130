//! What the simulated camera renders: the chessboard ([`Renderer`]) or, with
//! `[scene] markers`, the non-planar marker walls
//! ([`crate::marker_render::MarkerTarget`]).

use crate::board_render::Renderer;
use crate::marker_render::MarkerTarget;
use anyhow::{Context, Result};
use opencv::prelude::*;
use vs_geometry::{ChessboardTarget, MarkerScene, PinholeCamera, Pose2};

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
}

impl SimView {
    /// The scene a deployment's `[scene]` describes: the marker walls where it has
    /// `markers`, else the chessboard `board`.
    pub fn new(
        camera: PinholeCamera,
        board: ChessboardTarget,
        markers: Option<&MarkerScene>,
    ) -> Self {
        match markers {
            Some(m) => Self::Markers {
                camera,
                target: MarkerTarget::from_scene(m),
            },
            None => Self::Board(Renderer::new(camera, board)),
        }
    }

    /// `(width, height)`, pixels.
    pub fn size_px(&self) -> (usize, usize) {
        match self {
            Self::Board(r) => r.size_px(),
            Self::Markers { camera, .. } => (camera.width_px as usize, camera.height_px as usize),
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
                let bytes = image.data_bytes().context("rendered markers")?;
                anyhow::ensure!(
                    bytes.len() == out.len(),
                    "rendered {} bytes for a {}-byte frame",
                    bytes.len(),
                    out.len()
                );
                out.copy_from_slice(bytes);
                Ok(())
            }
        }
    }

    /// Renders RGB8 (equal channels) into `out` (`3 * width * height` bytes).
    pub fn render_rgb(&self, pose: &Pose2, out: &mut [u8]) -> Result<()> {
        match self {
            Self::Board(r) => {
                r.render_rgb(pose, out);
                Ok(())
            }
            Self::Markers { .. } => {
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
