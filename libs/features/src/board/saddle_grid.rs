//! A fast chessboard detector: saddle points of the image, grown into the board's grid.
//!
//! With OpenCV's sector-based detector on a half-size image, a full re-detection of a
//! real 640x512 frame took 14.4 ms median and 28.9 ms p99 (`cargo bench -p vs-vision
//! --bench per_frame`, the baseline column), beyond the per-frame budget; cropping to
//! the board first did not bring it under 10 ms in a throwaway experiment. Inner
//! chessboard corners are saddle points of the intensity: the Hessian's determinant is
//! strongly negative there, and around them the intensity alternates dark, bright,
//! dark, bright. This detector
//! 1. keeps the local maxima of `I_xy^2 - I_xx I_yy` on a blurred image that pass
//!    that four-sector test on a small circle;
//! 2. grows a lattice from a seed and its two nearest neighbours at an angle, each new
//!    cell predicted by extrapolating its row or column (the board's perspective bends
//!    the lattice only slowly);
//! 3. accepts a grid of exactly the board's inner-corner count, as rows of
//!    `columns` points with the handedness of OpenCV's output.
//!
//! The corners it gives are coarse (whole pixels of the working scale); the caller
//! refines them with `cornerSubPix` at full resolution, as it does OpenCV's.

use crate::board::chessboard::BoardSize;
use nalgebra::Point2;
use opencv::core::{self, Mat, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;
use std::collections::HashMap;

/// What a detection attempt found.
#[derive(Debug, Clone, PartialEq)]
pub enum SaddleGrid {
    /// The board's corners, full-resolution pixels, rows of `columns` points.
    Found(Vec<Point2<f64>>),
    /// Fewer saddle points than half the board's corners: no board can be in view
    /// (a black, white or blank frame).
    TooFewSaddles,
    /// No lattice of the board's size among the saddle points. The board may still be
    /// there with some corners missed: a caller can try another detector where the
    /// largest lattice is most of the board.
    NoGrid {
        /// Cells of the largest lattice grown, for the caller to judge whether a board
        /// is likely there at all.
        largest_lattice: usize,
    },
}

/// Radius of the four-sector test, pixels of the working scale: inside the smallest
/// squares this detector is for (7 px at the working scale).
const SECTOR_RADIUS_PX: f64 = 3.0;
/// Least correlation of opposite points on the sector test's circle, relative to the
/// ring's variance: 1 for an ideal corner.
const POINT_SYMMETRY: f32 = 0.5;
/// Saddle candidates kept, strongest first.
const MAX_CANDIDATES: usize = 400;
/// Seeds tried before giving up.
const MAX_SEEDS: usize = 30;
/// A predicted cell accepts the nearest candidate within this fraction of the local
/// lattice step.
const CAPTURE_FRACTION: f64 = 0.35;

/// Finds `board` in `gray` (8-bit), working on the image downscaled by `downscale`.
pub fn find_saddle_grid(
    gray: &Mat,
    board: BoardSize,
    downscale: u32,
) -> opencv::Result<SaddleGrid> {
    let s = downscale.max(1) as i32;
    let small = if s > 1 {
        let mut out = Mat::default();
        let size = Size::new(gray.cols() / s, gray.rows() / s);
        imgproc::resize(gray, &mut out, size, 0.0, 0.0, imgproc::INTER_AREA)?;
        out
    } else {
        gray.clone()
    };
    let candidates = saddles(&small)?;
    let needed = board.corners();
    if 2 * candidates.len() < needed {
        return Ok(SaddleGrid::TooFewSaddles);
    }
    if candidates.len() < needed {
        return Ok(SaddleGrid::NoGrid { largest_lattice: 0 });
    }
    let scale = f64::from(s);
    let mut largest_lattice = 0;
    for seed in 0..candidates.len().min(MAX_SEEDS) {
        let mut reached = 0;
        if let Some(grid) = grow(&candidates, seed, board, &mut reached) {
            let full = grid
                .iter()
                .map(|p| Point2::new((p.x + 0.5) * scale - 0.5, (p.y + 0.5) * scale - 0.5))
                .collect();
            return Ok(SaddleGrid::Found(full));
        }
        largest_lattice = largest_lattice.max(reached);
    }
    Ok(SaddleGrid::NoGrid { largest_lattice })
}

/// A single-channel f32 image in row-major order.
struct Field {
    values: Vec<f32>,
    cols: i32,
    rows: i32,
}

impl Field {
    fn from_f32(f: &Mat) -> opencv::Result<Self> {
        let f = if f.is_continuous() {
            f.clone()
        } else {
            f.try_clone()?
        };
        Ok(Self {
            values: f.data_typed::<f32>()?.to_vec(),
            cols: f.cols(),
            rows: f.rows(),
        })
    }

    fn at(&self, x: i32, y: i32) -> f32 {
        let (x, y) = (x.clamp(0, self.cols - 1), y.clamp(0, self.rows - 1));
        self.values[(y * self.cols + x) as usize]
    }
}

/// Saddle points of an 8-bit image passing the four-sector test, strongest first,
/// pixels of that image.
fn saddles(image: &Mat) -> opencv::Result<Vec<Point2<f64>>> {
    let mut unit = Mat::default();
    image.convert_to(&mut unit, CV_32F, 1.0 / 255.0, 0.0)?;
    let mut src = Mat::default();
    imgproc::gaussian_blur(
        &unit,
        &mut src,
        Size::new(0, 0),
        1.0,
        1.0,
        core::BORDER_REFLECT,
    )?;
    let derivative = |dx: i32, dy: i32| -> opencv::Result<Field> {
        let mut out = Mat::default();
        imgproc::sobel(
            &src,
            &mut out,
            CV_32F,
            dx,
            dy,
            3,
            1.0,
            0.0,
            core::BORDER_REFLECT,
        )?;
        Field::from_f32(&out)
    };
    let (xx, yy, xy) = (derivative(2, 0)?, derivative(0, 2)?, derivative(1, 1)?);
    let smooth = Field::from_f32(&src)?;
    let response: Vec<f32> = (0..xx.values.len())
        .map(|i| xy.values[i] * xy.values[i] - xx.values[i] * yy.values[i])
        .collect();
    let max = response.iter().copied().fold(0f32, f32::max);
    // A flat or black frame: nothing to find (and no division by a zero maximum).
    if !(max > 1e-6) {
        return Ok(vec![]);
    }
    // Low: the four-sector test, not the response, rejects edges and texture.
    let threshold = 0.01 * max;
    let (cols, rows) = (smooth.cols, smooth.rows);
    let r_at = |x: i32, y: i32| response[(y * cols + x) as usize];
    let mut found: Vec<(f32, Point2<f64>)> = vec![];
    let border = SECTOR_RADIUS_PX as i32 + 2;
    for y in border..rows - border {
        for x in border..cols - border {
            let v = r_at(x, y);
            if v <= threshold {
                continue;
            }
            // A corner on a pixel edge gives equal responses on both sides: of equal
            // neighbours, the first in raster order wins.
            let is_max = (-2..=2).all(|dy: i32| {
                (-2..=2).all(|dx: i32| {
                    let w = r_at(x + dx, y + dy);
                    match (dy, dx).cmp(&(0, 0)) {
                        std::cmp::Ordering::Less => w < v,
                        std::cmp::Ordering::Equal => true,
                        std::cmp::Ordering::Greater => w <= v,
                    }
                })
            });
            if is_max && four_sectors(&smooth, x, y) {
                found.push((v, Point2::new(f64::from(x), f64::from(y))));
            }
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found.truncate(MAX_CANDIDATES);
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// Around a chessboard corner the intensity on a small circle crosses its mean exactly
/// four times (two dark and two bright sectors), with some contrast, and opposite
/// sectors are alike: point symmetry, which perspective keeps and which texture and
/// noise rarely have (without it, a uniform-noise frame left hundreds of candidates and
/// took 3.5 ms to reject).
fn four_sectors(image: &Field, x: i32, y: i32) -> bool {
    const SAMPLES: usize = 16;
    let ring: Vec<f32> = (0..SAMPLES)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / SAMPLES as f64;
            let (dx, dy) = (SECTOR_RADIUS_PX * a.cos(), SECTOR_RADIUS_PX * a.sin());
            image.at(x + dx.round() as i32, y + dy.round() as i32)
        })
        .collect();
    let mean = ring.iter().sum::<f32>() / SAMPLES as f32;
    let (lo, hi) = ring
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi - lo < 0.08 {
        return false;
    }
    let crossings = (0..SAMPLES)
        .filter(|&k| (ring[k] > mean) != (ring[(k + 1) % SAMPLES] > mean))
        .count();
    let (mut opposite, mut energy) = (0f32, 0f32);
    for k in 0..SAMPLES {
        let (a, b) = (ring[k] - mean, ring[(k + SAMPLES / 2) % SAMPLES] - mean);
        opposite += a * b;
        energy += a * a;
    }
    crossings == 4 && opposite > POINT_SYMMETRY * energy
}

/// Grows a lattice from candidate `seed`: the board's corners as rows of `columns`
/// points if the lattice is exactly the board. `reached` is set to the number of
/// cells the lattice grew to.
fn grow(
    candidates: &[Point2<f64>],
    seed: usize,
    board: BoardSize,
    reached: &mut usize,
) -> Option<Vec<Point2<f64>>> {
    let origin = candidates[seed];
    let mut by_distance: Vec<(f64, usize)> = candidates
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != seed)
        .map(|(i, p)| ((p - origin).norm(), i))
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
    let &(d1, first) = by_distance.first()?;
    let u = candidates[first] - origin;
    let &(_, second) = by_distance.iter().skip(1).take(6).find(|(d, i)| {
        let v = candidates[*i] - origin;
        let cos = u.dot(&v) / (u.norm() * v.norm());
        *d < 2.0 * d1 && cos.abs() < 0.64 // 50-130 degrees
    })?;
    let mut cells: HashMap<(i32, i32), usize> = HashMap::new();
    let mut used = vec![false; candidates.len()];
    for (cell, i) in [((0, 0), seed), ((1, 0), first), ((0, 1), second)] {
        cells.insert(cell, i);
        used[i] = true;
    }
    let limit = board.columns.max(board.rows) as i32;
    let at =
        |cells: &HashMap<(i32, i32), usize>, c: (i32, i32)| cells.get(&c).map(|&i| candidates[i]);
    loop {
        let mut added = false;
        let frontier: Vec<(i32, i32)> = cells.keys().copied().collect();
        for (i, j) in frontier {
            for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let next = (i + di, j + dj);
                if cells.contains_key(&next) {
                    continue;
                }
                let here = at(&cells, (i, j))?;
                // Extrapolate along the row or column; else borrow the step of a
                // neighbouring row or column.
                let step = at(&cells, (i - di, j - dj))
                    .map(|back| here - back)
                    .or_else(|| {
                        [(dj, di), (-dj, -di)].iter().find_map(|&(oi, oj)| {
                            let a = at(&cells, (i + oi, j + oj))?;
                            let b = at(&cells, (i + oi + di, j + oj + dj))?;
                            Some(b - a)
                        })
                    });
                let Some(step) = step else { continue };
                let predicted = here + step;
                let tolerance = CAPTURE_FRACTION * step.norm();
                let nearest = candidates
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| !used[k])
                    .map(|(k, p)| ((p - predicted).norm(), k))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((d, k)) = nearest {
                    if d <= tolerance {
                        cells.insert(next, k);
                        used[k] = true;
                        added = true;
                    }
                }
            }
        }
        *reached = cells.len();
        let (w, h) = extent(&cells);
        if w > limit || h > limit {
            return None; // a larger pattern than the board
        }
        if !added {
            break;
        }
    }
    let (cols, rows) = (board.columns as i32, board.rows as i32);
    let (w, h) = extent(&cells);
    if cells.len() != (cols * rows) as usize
        || !((w == cols && h == rows) || (w == rows && h == cols))
    {
        return None;
    }
    let (i0, j0) = (
        cells.keys().map(|c| c.0).min()?,
        cells.keys().map(|c| c.1).min()?,
    );
    // Rows of `columns` points: along i if the lattice is `columns` wide, else along j.
    let mut out = Vec::with_capacity(cells.len());
    for r in 0..rows {
        for c in 0..cols {
            let cell = if w == cols {
                (i0 + c, j0 + r)
            } else {
                (i0 + r, j0 + c)
            };
            out.push(at(&cells, cell)?);
        }
    }
    // OpenCV's handedness: the second row lies clockwise (in the image, y down) from
    // the first row's direction.
    let along = out[1] - out[0];
    let across = out[cols as usize] - out[0];
    if along.x * across.y - along.y * across.x < 0.0 {
        for row in out.chunks_mut(cols as usize) {
            row.reverse();
        }
    }
    Some(out)
}

fn extent(cells: &HashMap<(i32, i32), usize>) -> (i32, i32) {
    let span = |f: fn(&(i32, i32)) -> i32| {
        let (lo, hi) = cells
            .keys()
            .map(f)
            .fold((i32::MAX, i32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        hi - lo + 1
    };
    (span(|c| c.0), span(|c| c.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Rect, Scalar, CV_8UC1};

    /// A board of `columns x rows` inner corners (40 px squares, white margin), warped
    /// by `h` into a 640x480 image, and its inner corners' true positions.
    fn warped_board(
        columns: i32,
        rows: i32,
        h: &nalgebra::Matrix3<f64>,
    ) -> (Mat, Vec<Point2<f64>>) {
        let sq = 40;
        let (w, ht) = ((columns + 3) * sq, (rows + 3) * sq);
        let mut flat = Mat::new_rows_cols_with_default(ht, w, CV_8UC1, Scalar::all(255.0)).unwrap();
        for r in 0..=rows {
            for c in 0..=columns {
                if (r + c) % 2 == 0 {
                    let rect = Rect::new(sq + c * sq, sq + r * sq, sq, sq);
                    imgproc::rectangle(&mut flat, rect, Scalar::all(0.0), -1, imgproc::LINE_8, 0)
                        .unwrap();
                }
            }
        }
        let hm = Mat::from_slice_2d(&[
            [h[(0, 0)], h[(0, 1)], h[(0, 2)]],
            [h[(1, 0)], h[(1, 1)], h[(1, 2)]],
            [h[(2, 0)], h[(2, 1)], h[(2, 2)]],
        ])
        .unwrap();
        let mut out = Mat::default();
        imgproc::warp_perspective(
            &flat,
            &mut out,
            &hm,
            Size::new(640, 480),
            imgproc::INTER_LINEAR,
            core::BORDER_CONSTANT,
            Scalar::all(255.0),
        )
        .unwrap();
        let truth = (0..rows)
            .flat_map(|r| (0..columns).map(move |c| (r, c)))
            .map(|(r, c)| {
                // Pixel centres: the corner between squares sits at a half-pixel edge.
                let p = h * nalgebra::Vector3::new(
                    f64::from(2 * sq + c * sq) - 0.5,
                    f64::from(2 * sq + r * sq) - 0.5,
                    1.0,
                );
                Point2::new(p.x / p.z, p.y / p.z)
            })
            .collect();
        (out, truth)
    }

    fn tilt() -> nalgebra::Matrix3<f64> {
        let a: f64 = 0.3;
        nalgebra::Matrix3::new(
            0.9 * a.cos(),
            -0.9 * a.sin(),
            150.0,
            0.9 * a.sin(),
            0.9 * a.cos(),
            40.0,
            2e-4,
            -1e-4,
            1.0,
        )
    }

    #[test]
    fn a_tilted_board_is_found_in_rows_with_opencvs_handedness() {
        let board = BoardSize {
            columns: 9,
            rows: 6,
        };
        let (image, truth) = warped_board(9, 6, &tilt());
        for downscale in [1, 2] {
            let SaddleGrid::Found(mut corners) =
                find_saddle_grid(&image, board, downscale).unwrap()
            else {
                panic!("not found at downscale {downscale}");
            };
            crate::board::chessboard::canonical_order(&mut corners, board);
            let mut truth = truth.clone();
            crate::board::chessboard::canonical_order(&mut truth, board);
            let worst = corners
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(
                worst < 1.5 * f64::from(downscale),
                "downscale {downscale}: {worst} px"
            );
        }
    }

    #[test]
    fn a_black_frame_has_too_few_saddles_and_noise_no_grid() {
        let board = BoardSize {
            columns: 9,
            rows: 6,
        };
        let black = Mat::new_rows_cols_with_default(480, 640, CV_8UC1, Scalar::all(0.0)).unwrap();
        assert_eq!(
            find_saddle_grid(&black, board, 2).unwrap(),
            SaddleGrid::TooFewSaddles
        );
        let mut noise = black.clone();
        core::set_rng_seed(7).unwrap();
        core::randu(&mut noise, &Scalar::all(0.0), &Scalar::all(255.0)).unwrap();
        assert!(!matches!(
            find_saddle_grid(&noise, board, 2).unwrap(),
            SaddleGrid::Found(_)
        ));
    }

    /// A larger board must not yield a 9x6 piece of itself.
    #[test]
    fn a_larger_board_is_not_taken_for_the_target() {
        let board = BoardSize {
            columns: 9,
            rows: 6,
        };
        let (image, _) = warped_board(
            11,
            8,
            &nalgebra::Matrix3::new(0.8, 0.0, 40.0, 0.0, 0.8, 20.0, 0.0, 0.0, 1.0),
        );
        assert!(!matches!(
            find_saddle_grid(&image, board, 1).unwrap(),
            SaddleGrid::Found(_)
        ));
    }
}
