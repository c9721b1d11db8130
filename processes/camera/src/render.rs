//! Renders the chessboard target as the simulated camera sees it from a robot pose.
//!
//! Each pixel's ray is intersected with the board's plane; rays that meet the plane
//! behind the camera, or miss the board, see the background. Anti-aliasing is
//! analytic: the checker pattern is box-filtered over the pixel's footprint on the
//! board (the integral of the square wave, per board axis), so edges are smooth and
//! sub-pixel corner detection is unbiased (test `rendered_corners_are_where_they_project`).

use vs_geometry::{ChessboardTarget, PinholeCamera, Pose2};

/// Gray level of the black squares.
pub const BLACK_GRAY: f64 = 30.0;
/// Gray level of the white squares and the margin.
pub const WHITE_GRAY: f64 = 225.0;
/// Gray level of everything but the board.
pub const BACKGROUND_GRAY: f64 = 110.0;

/// Renders one target for one camera.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: PinholeCamera,
    target: ChessboardTarget,
    /// `(u - c_x) / f_x` per column.
    ray_x: Vec<f64>,
    /// `(v - c_y) / f_y` per row.
    ray_y: Vec<f64>,
}

/// The box-filtered square wave (`+1` on `[0, 1)`, `-1` on `[1, 2)`, period 2) over
/// `[p - w/2, p + w/2]`.
fn filtered_square_wave(p: f64, w: f64) -> f64 {
    let tri = |x: f64| ((x * 0.5).rem_euclid(1.0) - 0.5).abs();
    let w = w.max(1e-6);
    (2.0 * (tri(p - 0.5 * w) - tri(p + 0.5 * w)) / w).clamp(-1.0, 1.0)
}

/// Fraction of `[p - w/2, p + w/2]` inside `[lo, hi]`.
fn coverage(p: f64, w: f64, lo: f64, hi: f64) -> f64 {
    let w = w.max(1e-6);
    ((p + 0.5 * w).min(hi) - (p - 0.5 * w).max(lo)).clamp(0.0, w) / w
}

impl Renderer {
    /// A renderer for `target` seen through `camera`.
    pub fn new(camera: PinholeCamera, target: ChessboardTarget) -> Self {
        let ray_x = (0..camera.width_px).map(|u| (f64::from(u) - camera.cx_px) / camera.fx_px).collect();
        let ray_y = (0..camera.height_px).map(|v| (f64::from(v) - camera.cy_px) / camera.fy_px).collect();
        Self { camera, target, ray_x, ray_y }
    }

    /// The camera.
    pub fn camera(&self) -> &PinholeCamera {
        &self.camera
    }

    /// Width and height, pixels.
    pub fn size_px(&self) -> (usize, usize) {
        (self.camera.width_px as usize, self.camera.height_px as usize)
    }

    /// Gray level of the pixel whose normalised ray is `(rx, ry)`.
    fn shade(&self, pose: &Pose2, rx: f64, ry: f64) -> f64 {
        let (s, c) = pose.theta_rad.sin_cos();
        let board = &self.target;
        // World ray: rx * right + ry * down + forward, with right = (s, -c, 0),
        // down = (0, 0, -1), forward = (c, s, 0).
        let dir_x = rx * s + c;
        let dir_y = -rx * c + s;
        let depth_y = board.centre_m[1] - pose.y_m;
        let t = depth_y / dir_y;
        if !(t.is_finite() && t > 0.0) {
            return BACKGROUND_GRAY; // the plane is behind the camera along this ray
        }
        let sq = board.square_m;
        let (w_sq, h_sq) = (f64::from(board.squares_across()), f64::from(board.squares_down()));
        let a = (pose.x_m + t * dir_x - board.centre_m[0]) / sq + w_sq / 2.0;
        let b = (board.centre_m[2] + t * ry) / sq + h_sq / 2.0;
        // Footprint of one pixel on the board, squares (derivatives of a and b).
        let (fx, fy) = (self.camera.fx_px, self.camera.fy_px);
        let da_du = depth_y / (dir_y * dir_y * fx * sq);
        let db_du = depth_y * ry * c / (dir_y * dir_y * fx * sq);
        let db_dv = depth_y / (dir_y * fy * sq);
        let (wa, wb) = (da_du.abs(), db_du.abs() + db_dv.abs());
        let m = board.margin_squares;
        let on_board = coverage(a, wa, -m, w_sq + m) * coverage(b, wb, -m, h_sq + m);
        if on_board == 0.0 {
            return BACKGROUND_GRAY;
        }
        let in_squares = coverage(a, wa, 0.0, w_sq) * coverage(b, wb, 0.0, h_sq);
        let checker = 0.5 - 0.5 * filtered_square_wave(a, wa) * filtered_square_wave(b, wb);
        let squares = BLACK_GRAY + (WHITE_GRAY - BLACK_GRAY) * checker;
        let board_gray = in_squares * squares + (1.0 - in_squares) * WHITE_GRAY;
        on_board * board_gray + (1.0 - on_board) * BACKGROUND_GRAY
    }

    /// Renders 8-bit gray into `out` (row-major, `width * height` bytes).
    ///
    /// # Panics
    /// If `out` is not exactly `width * height` bytes.
    pub fn render_gray(&self, pose: &Pose2, out: &mut [u8]) {
        let (w, h) = self.size_px();
        assert_eq!(out.len(), w * h, "gray buffer size");
        for (row, ry) in out.chunks_exact_mut(w).zip(&self.ray_y) {
            for (px, rx) in row.iter_mut().zip(&self.ray_x) {
                *px = self.shade(pose, *rx, *ry).round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// Renders RGB8 (equal channels) into `out` (`3 * width * height` bytes).
    ///
    /// # Panics
    /// If `out` is not exactly `3 * width * height` bytes.
    pub fn render_rgb(&self, pose: &Pose2, out: &mut [u8]) {
        let (w, h) = self.size_px();
        assert_eq!(out.len(), 3 * w * h, "RGB buffer size");
        for (row, ry) in out.chunks_exact_mut(3 * w).zip(&self.ray_y) {
            for (px, rx) in row.chunks_exact_mut(3).zip(&self.ray_x) {
                let g = self.shade(pose, *rx, *ry).round().clamp(0.0, 255.0) as u8;
                px.copy_from_slice(&[g, g, g]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn the_filtered_wave_averages_the_square_wave() {
        assert_abs_diff_eq!(filtered_square_wave(0.5, 0.2), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(filtered_square_wave(1.5, 0.2), -1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(filtered_square_wave(1.0, 0.4), 0.0, epsilon = 1e-12);
        assert_abs_diff_eq!(filtered_square_wave(1.1, 0.4), -0.5, epsilon = 1e-12);
        assert_abs_diff_eq!(filtered_square_wave(0.3, 4.0), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn coverage_is_the_overlap_fraction() {
        assert_abs_diff_eq!(coverage(0.0, 1.0, 0.0, 10.0), 0.5, epsilon = 1e-12);
        assert_abs_diff_eq!(coverage(5.0, 1.0, 0.0, 10.0), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(coverage(-3.0, 1.0, 0.0, 10.0), 0.0, epsilon = 1e-12);
    }
}
