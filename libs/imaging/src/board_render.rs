//! Renders the chessboard target as the simulated camera sees it from a robot pose.
//!
//! Each pixel's ray is intersected with the board's plane; rays that meet the plane
//! behind the camera, or miss the board, see the background. Anti-aliasing is
//! analytic: the checker pattern is box-filtered over the pixel's footprint on the
//! board (the integral of the square wave, per board axis), so edges are smooth and
//! OpenCV finds the corners within 0.1 px of their projections (test
//! `rendered_corners_are_where_they_project`). Averaging 4x4 box-filtered sub-pixels
//! on the board did not improve that (0.098-0.100 px against 0.095-0.099), so the
//! single footprint stays.

use vs_geometry::{ChessboardTarget, PinholeCamera, Pose2};

/// Gray level of the black squares.
pub const BLACK_GRAY: f64 = 30.0;
/// Gray level of the white squares and the margin.
pub const WHITE_GRAY: f64 = 225.0;
/// Gray level of everything but the board.
pub const BACKGROUND_GRAY: f64 = 110.0;

/// The per-column part of a pixel's shading ([`Renderer::columns`]), one array per
/// quantity so that a row's loop vectorises. A column whose rays meet the board's
/// plane behind the camera has no coverage and finite placeholders: its pixels shade
/// as the background.
#[derive(Debug, Clone, Default)]
struct Columns {
    /// Ray parameter at the board's plane (per unit of forward ray).
    t: Vec<f64>,
    /// `1 / (dir_y^2 f_x s)`: the reciprocal of `db/du`'s denominator.
    inv_db_du_den: Vec<f64>,
    /// `|db/dv|`, squares per pixel.
    db_dv_abs: Vec<f64>,
    /// Coverage of the board with its margin along `a`.
    on_board_a: Vec<f64>,
    /// Coverage of the squares along `a`.
    in_squares_a: Vec<f64>,
    /// The box-filtered square wave along `a`.
    wave_a: Vec<f64>,
    /// Depth of the plane along world `y`, m (the same for every column).
    depth_y: f64,
    /// `cos(theta)`.
    cos_theta: f64,
}

/// Renders one target for one camera.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: PinholeCamera,
    target: ChessboardTarget,
    /// `(u - c_x) / f_x` per column.
    ray_x: Vec<f64>,
    /// `(v - c_y) / f_y` per row.
    ray_y: Vec<f64>,
    /// Threads that shade a large board: 2 where the machine has 2 CPUs or more.
    threads: usize,
}

/// Below this many pixels in the board's rectangle one thread shades it: a thread's
/// start (tens of microseconds) would cost more than it saves.
const PARALLEL_MIN_PIXELS: usize = 20_000;

/// `floor(y)` without a library call or a conversion to an integer (x86-64's
/// baseline has no rounding instruction and no vector conversion of `f64` to `i64`),
/// so that a row's loop of it vectorises. Adding and subtracting `2^52` rounds to the
/// nearest integer; the result steps down where that rounded up. `|y| >= 2^52` is an
/// integer already.
fn floor_fast(y: f64) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let shift = TWO_52.copysign(y);
    let r = (y + shift) - shift;
    let floor = if r > y { r - 1.0 } else { r };
    if y.abs() >= TWO_52 {
        y
    } else {
        floor
    }
}

/// The box-filtered square wave (`+1` on `[0, 1)`, `-1` on `[1, 2)`, period 2) over
/// `[p - w/2, p + w/2]`, with `inv_w = 1 / w` (`w` at least `1e-6`).
fn filtered_square_wave(p: f64, w: f64, inv_w: f64) -> f64 {
    // `y - floor(y)` is `y.rem_euclid(1.0)` exactly, without its `fmod` call: the
    // renderer's per-pixel cost (`cargo bench -p vs-camera --bench camera_frame`).
    let tri = |x: f64| {
        let y = x * 0.5;
        (y - floor_fast(y) - 0.5).abs()
    };
    (2.0 * (tri(p - 0.5 * w) - tri(p + 0.5 * w)) * inv_w).clamp(-1.0, 1.0)
}

/// Fraction of `[p - w/2, p + w/2]` inside `[lo, hi]`, with `inv_w = 1 / w`.
fn coverage(p: f64, w: f64, inv_w: f64, lo: f64, hi: f64) -> f64 {
    // `max(0).min(w)` is `clamp(0, w)` for `w >= 0`, without `clamp`'s check of its
    // bounds (a branch in a row's loop).
    ((p + 0.5 * w).min(hi) - (p - 0.5 * w).max(lo))
        .max(0.0)
        .min(w)
        * inv_w
}

/// A gray level as a byte, rounded half up and clamped to `[0, 255]`: equal to
/// `g.round().clamp(0.0, 255.0) as u8` for every `g` that is not within one ulp below
/// a half (the reference test checks the images bit for bit), without `round`'s
/// library call (x86-64's baseline has no rounding instruction). `as u8` saturates,
/// and sends NaN to 0.
fn gray_u8(g: f64) -> u8 {
    (g + 0.5) as u8
}

/// A footprint width, at least `1e-6`, and its reciprocal.
fn footprint(w: f64) -> (f64, f64) {
    let w = w.max(1e-6);
    (w, 1.0 / w)
}

impl Renderer {
    /// A renderer for `target` seen through `camera`.
    pub fn new(camera: PinholeCamera, target: ChessboardTarget) -> Self {
        let ray_x = (0..camera.width_px)
            .map(|u| (f64::from(u) - camera.cx_px) / camera.fx_px)
            .collect();
        let ray_y = (0..camera.height_px)
            .map(|v| (f64::from(v) - camera.cy_px) / camera.fy_px)
            .collect();
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(2));
        Self {
            camera,
            target,
            ray_x,
            ray_y,
            threads,
        }
    }

    /// The camera.
    pub fn camera(&self) -> &PinholeCamera {
        &self.camera
    }

    /// Width and height, pixels.
    pub fn size_px(&self) -> (usize, usize) {
        (
            self.camera.width_px as usize,
            self.camera.height_px as usize,
        )
    }

    /// What a pixel's gray level needs of each column `u0..u1`: where its rays meet
    /// the board's plane, and the board axis `a`, which the column fixes (the plane
    /// is vertical and the camera level).
    fn columns(&self, pose: &Pose2, u0: usize, u1: usize) -> Columns {
        let (s, c) = pose.theta_rad.sin_cos();
        let board = &self.target;
        let depth_y = board.centre_m[1] - pose.y_m;
        let sq = board.square_m;
        let w_sq = f64::from(board.squares_across());
        let (fx, fy) = (self.camera.fx_px, self.camera.fy_px);
        let m = board.margin_squares;
        let mut cols = Columns {
            depth_y,
            cos_theta: c,
            ..Columns::default()
        };
        for &rx in &self.ray_x[u0..u1] {
            // World ray: rx * right + ry * down + forward, with right = (s, -c, 0),
            // down = (0, 0, -1), forward = (c, s, 0).
            let dir_x = rx * s + c;
            let dir_y = -rx * c + s;
            let t = depth_y / dir_y;
            if !(t.is_finite() && t > 0.0) {
                for v in [
                    &mut cols.t,
                    &mut cols.inv_db_du_den,
                    &mut cols.db_dv_abs,
                    &mut cols.on_board_a,
                    &mut cols.in_squares_a,
                    &mut cols.wave_a,
                ] {
                    v.push(0.0);
                }
                continue;
            }
            let a = (pose.x_m + t * dir_x - board.centre_m[0]) / sq + w_sq / 2.0;
            // Footprint of one pixel on the board, squares (derivatives of a and b).
            let da_du = depth_y / (dir_y * dir_y * fx * sq);
            let (wa, inv_wa) = footprint(da_du.abs());
            cols.t.push(t);
            cols.inv_db_du_den.push(1.0 / (dir_y * dir_y * fx * sq));
            cols.db_dv_abs.push((depth_y / (dir_y * fy * sq)).abs());
            cols.on_board_a.push(coverage(a, wa, inv_wa, -m, w_sq + m));
            cols.in_squares_a.push(coverage(a, wa, inv_wa, 0.0, w_sq));
            cols.wave_a.push(filtered_square_wave(a, wa, inv_wa));
        }
        cols
    }

    /// Gray levels of one row's pixels over the columns of `cols` (normalised ray
    /// `ry`), into `grays`. No branch: a pixel off the board has zero coverage and
    /// comes out as the background exactly.
    fn shade_row(&self, cols: &Columns, ry: f64, grays: &mut [f64]) {
        let board = &self.target;
        let sq = board.square_m;
        let h_sq = f64::from(board.squares_down());
        let m = board.margin_squares;
        let depth_ry_c = cols.depth_y * ry * cols.cos_theta;
        let per_column = cols
            .t
            .iter()
            .zip(&cols.inv_db_du_den)
            .zip(&cols.db_dv_abs)
            .zip(&cols.on_board_a)
            .zip(&cols.in_squares_a)
            .zip(&cols.wave_a);
        for (g, (((((t, inv_den), db_dv_abs), on_board_a), in_squares_a), wave_a)) in
            grays.iter_mut().zip(per_column)
        {
            let b = (board.centre_m[2] + t * ry) / sq + h_sq / 2.0;
            let db_du = depth_ry_c * inv_den;
            let (wb, inv_wb) = footprint(db_du.abs() + db_dv_abs);
            let on_board = on_board_a * coverage(b, wb, inv_wb, -m, h_sq + m);
            let in_squares = in_squares_a * coverage(b, wb, inv_wb, 0.0, h_sq);
            let checker = 0.5 - 0.5 * wave_a * filtered_square_wave(b, wb, inv_wb);
            let squares = BLACK_GRAY + (WHITE_GRAY - BLACK_GRAY) * checker;
            let board_gray = in_squares * squares + (1.0 - in_squares) * WHITE_GRAY;
            *g = on_board * board_gray + (1.0 - on_board) * BACKGROUND_GRAY;
        }
    }

    /// The pixel rectangle `[u0, u1) x [v0, v1)` outside which the image is all
    /// background: the projection of the board with its margin, grown by 2 px. The
    /// whole image if part of the board is behind the camera (its projection is then
    /// not bounded by its corners' projections).
    fn board_rect(&self, pose: &Pose2) -> (usize, usize, usize, usize) {
        let (w, h) = self.size_px();
        let t = &self.target;
        let m = t.margin_squares;
        let (wa, hb) = (f64::from(t.squares_across()), f64::from(t.squares_down()));
        let corners = [(-m, -m), (wa + m, -m), (-m, hb + m), (wa + m, hb + m)];
        let mut rect = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (a, b) in corners {
            let p = pose.camera_from_world(&t.world_at(a, b));
            if !(p.z > 1e-6) {
                return (0, w, 0, h);
            }
            let (u, v) = (
                self.camera.fx_px * p.x / p.z + self.camera.cx_px,
                self.camera.fy_px * p.y / p.z + self.camera.cy_px,
            );
            rect = (rect.0.min(u), rect.1.max(u), rect.2.min(v), rect.3.max(v));
        }
        let clamp = |x: f64, hi: usize| x.clamp(0.0, hi as f64) as usize;
        (
            clamp(rect.0.floor() - 2.0, w),
            clamp(rect.1.ceil() + 3.0, w),
            clamp(rect.2.floor() - 2.0, h),
            clamp(rect.3.ceil() + 3.0, h),
        )
    }

    /// Renders 8-bit gray into `out` (row-major, `width * height` bytes).
    ///
    /// # Panics
    /// If `out` is not exactly `width * height` bytes.
    pub fn render_gray(&self, pose: &Pose2, out: &mut [u8]) {
        self.render::<1>(pose, out);
    }

    /// Renders RGB8 (equal channels) into `out` (`3 * width * height` bytes).
    ///
    /// # Panics
    /// If `out` is not exactly `3 * width * height` bytes.
    pub fn render_rgb(&self, pose: &Pose2, out: &mut [u8]) {
        self.render::<3>(pose, out);
    }

    /// Renders `CHANNELS` equal channels per pixel: background everywhere, then the
    /// board's rectangle pixel by pixel. (A constant channel count lets each pixel's
    /// bytes be written as one array, not a `memset` call of run-time length.)
    fn render<const CHANNELS: usize>(&self, pose: &Pose2, out: &mut [u8]) {
        let channels = CHANNELS;
        let (w, h) = self.size_px();
        assert_eq!(
            out.len(),
            channels * w * h,
            "buffer size for {channels} channel(s)"
        );
        out.fill(BACKGROUND_GRAY as u8);
        let (u0, u1, v0, v1) = self.board_rect(pose);
        // What depends on the column only is computed once per column.
        let columns = self.columns(pose, u0, u1);
        let row_bytes = channels * w;
        let board_rows = &mut out[row_bytes * v0..row_bytes * v1.max(v0)];
        let shade_rows = |first_row: usize, rows: &mut [u8]| {
            let mut grays = vec![0.0; u1 - u0];
            for (i, row) in rows.chunks_exact_mut(row_bytes).enumerate() {
                self.shade_row(&columns, self.ray_y[first_row + i], &mut grays);
                let board_part = &mut row[channels * u0..channels * u1];
                for (px, g) in board_part.chunks_exact_mut(CHANNELS).zip(&grays) {
                    px.copy_from_slice(&[gray_u8(*g); CHANNELS]);
                }
            }
        };
        // A board that covers much of the image is shaded on two threads: the frame's
        // render time is inside every latency from its capture stamp.
        let rows = v1.saturating_sub(v0);
        if self.threads < 2 || rows * (u1 - u0) < PARALLEL_MIN_PIXELS {
            shade_rows(v0, board_rows);
            return;
        }
        let half = rows / 2;
        let (top, bottom) = board_rows.split_at_mut(half * row_bytes);
        std::thread::scope(|scope| {
            scope.spawn(|| shade_rows(v0 + half, bottom));
            shade_rows(v0, top);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn the_filtered_wave_averages_the_square_wave() {
        let wave = |p: f64, w: f64| filtered_square_wave(p, w, 1.0 / w);
        assert_abs_diff_eq!(wave(0.5, 0.2), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(wave(1.5, 0.2), -1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(wave(1.0, 0.4), 0.0, epsilon = 1e-12);
        assert_abs_diff_eq!(wave(1.1, 0.4), -0.5, epsilon = 1e-12);
        assert_abs_diff_eq!(wave(0.3, 4.0), 0.0, epsilon = 1e-12);
        assert_abs_diff_eq!(wave(-0.5, 0.2), -1.0, epsilon = 1e-12);
        for y in [
            -3.5,
            -1.0,
            -0.25,
            0.0,
            0.7,
            2.0,
            1e6 + 0.5,
            -2.5e15 - 0.5,
            1e17,
            -1e300,
        ] {
            assert_eq!(floor_fast(y), y.floor(), "{y}");
        }
    }

    /// Facing away from the board, every ray meets its plane behind the camera: the
    /// image is all background, not a mirrored board.
    #[test]
    fn a_board_behind_the_camera_is_not_drawn() {
        let r = Renderer::new(PinholeCamera::wide_120(), ChessboardTarget::DEFAULT_BOARD);
        let (w, h) = r.size_px();
        let mut px = vec![0u8; w * h];
        r.render_gray(&Pose2::new(0.0, 0.0, -std::f64::consts::FRAC_PI_2), &mut px);
        assert!(px.iter().all(|&p| f64::from(p) == BACKGROUND_GRAY));
        // Facing the board, it is there, partly clipped at the image border when the
        // robot stands close and off to the side.
        r.render_gray(&Pose2::new(3.0, 11.0, std::f64::consts::FRAC_PI_2), &mut px);
        let board_px = px
            .iter()
            .filter(|&&p| f64::from(p) != BACKGROUND_GRAY)
            .count();
        assert!(board_px > 1000, "{board_px} board pixels");
        assert!(
            (0..h).any(|v| f64::from(px[v * w]) != BACKGROUND_GRAY),
            "the board reaches the left image border"
        );
    }

    /// The shading before the per-column split, pixel by pixel from scratch: the
    /// reference the split must reproduce bit for bit.
    fn shade_reference(r: &Renderer, pose: &Pose2, rx: f64, ry: f64) -> f64 {
        let (s, c) = pose.theta_rad.sin_cos();
        let board = &r.target;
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
        let (w_sq, h_sq) = (
            f64::from(board.squares_across()),
            f64::from(board.squares_down()),
        );
        let a = (pose.x_m + t * dir_x - board.centre_m[0]) / sq + w_sq / 2.0;
        let b = (board.centre_m[2] + t * ry) / sq + h_sq / 2.0;
        // Footprint of one pixel on the board, squares (derivatives of a and b).
        let (fx, fy) = (r.camera.fx_px, r.camera.fy_px);
        let da_du = depth_y / (dir_y * dir_y * fx * sq);
        let db_du = depth_y * ry * c * (1.0 / (dir_y * dir_y * fx * sq));
        let db_dv = depth_y / (dir_y * fy * sq);
        let ((wa, ia), (wb, ib)) = (footprint(da_du.abs()), footprint(db_du.abs() + db_dv.abs()));
        let m = board.margin_squares;
        let on_board = coverage(a, wa, ia, -m, w_sq + m) * coverage(b, wb, ib, -m, h_sq + m);
        if on_board == 0.0 {
            return BACKGROUND_GRAY;
        }
        let in_squares = coverage(a, wa, ia, 0.0, w_sq) * coverage(b, wb, ib, 0.0, h_sq);
        let checker = 0.5 - 0.5 * filtered_square_wave(a, wa, ia) * filtered_square_wave(b, wb, ib);
        let squares = BLACK_GRAY + (WHITE_GRAY - BLACK_GRAY) * checker;
        let board_gray = in_squares * squares + (1.0 - in_squares) * WHITE_GRAY;
        on_board * board_gray + (1.0 - on_board) * BACKGROUND_GRAY
    }

    /// Shading only the board's rectangle, split per column, gives the same image as
    /// shading every pixel from scratch.
    #[test]
    fn the_board_rectangle_holds_every_board_pixel() {
        let r = Renderer::new(PinholeCamera::wide_120(), ChessboardTarget::DEFAULT_BOARD);
        let (w, h) = r.size_px();
        for pose in [
            vs_geometry::DESIRED_POSE,
            Pose2::new(2.0, 1.0, 0.3 * std::f64::consts::PI),
            Pose2::new(3.0, 11.0, 1.2),
            Pose2::new(0.0, 13.9, 0.1),
        ] {
            let mut fast = vec![0u8; w * h];
            r.render_gray(&pose, &mut fast);
            let full: Vec<u8> = (0..h)
                .flat_map(|v| (0..w).map(move |u| (u, v)))
                .map(|(u, v)| {
                    shade_reference(&r, &pose, r.ray_x[u], r.ray_y[v])
                        .round()
                        .clamp(0.0, 255.0) as u8
                })
                .collect();
            assert!(fast == full, "{pose:?}");
        }
    }

    #[test]
    fn coverage_is_the_overlap_fraction() {
        assert_abs_diff_eq!(coverage(0.0, 1.0, 1.0, 0.0, 10.0), 0.5, epsilon = 1e-12);
        assert_abs_diff_eq!(coverage(5.0, 1.0, 1.0, 0.0, 10.0), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(coverage(-3.0, 1.0, 1.0, 0.0, 10.0), 0.0, epsilon = 1e-12);
    }
}
