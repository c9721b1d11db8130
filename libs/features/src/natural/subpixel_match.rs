//! Sub-pixel refinement of feature matches: translational Lucas-Kanade, inverse
//! compositional (Baker and Matthews, IJCV 2004), with each patch's mean removed.
//!
//! Why: ORB places its finest-level keypoints on whole pixels and its coarser ones on
//! a coarser grid, so a match is quantised to +-0.5 px or more. Each keypoint is only a
//! place to sample: the refinement keeps the desired point where it is and moves the
//! current one until the patch around it matches the desired patch, so both name the
//! same scene point to a fraction of a pixel. Refining each image's keypoint on its own
//! (`cornerSubPix`) does not: it moves each to its own image's corner estimate.

use nalgebra::Point2;
use opencv::core::Mat;
use opencv::prelude::*;

/// The refinement's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubpixelConfig {
    /// Half the patch side, pixels (the patch is `2 r + 1` square). Default 4 (see
    /// `docs/RESULTS.md`, "Two views of a natural scene", for 3 to 9).
    pub half_window_px: i32,
    /// Iterations at most. Default 20.
    pub max_iterations: usize,
    /// Stop when a step is below this, pixels. Default 0.01.
    pub step_tolerance_px: f64,
    /// A point that moved further than this from its match is left where the match
    /// put it (the patch did not lock on). Default 1.5.
    pub max_shift_px: f64,
    /// The patch's gradient must have a smallest eigenvalue of its structure tensor
    /// at least this, gray levels^2 per pixel (no texture in one direction: the
    /// refinement would slide along it). Default 10: with 1 gray level of noise and a
    /// 9x9 patch, a standard deviation of about 0.035 px along the weakest direction.
    pub min_eigenvalue: f64,
}

impl Default for SubpixelConfig {
    fn default() -> Self {
        Self {
            half_window_px: 4,
            max_iterations: 20,
            step_tolerance_px: 0.01,
            max_shift_px: 1.5,
            min_eigenvalue: 10.0,
        }
    }
}

/// A borrowed 8-bit single-channel image.
struct Gray<'a> {
    data: &'a [u8],
    step: usize,
    cols: i32,
    rows: i32,
}

impl<'a> Gray<'a> {
    fn of(m: &'a Mat) -> Option<Self> {
        if m.typ() != opencv::core::CV_8UC1 || m.empty() {
            return None;
        }
        Some(Self {
            data: m.data_bytes().ok()?,
            step: *m.mat_step().first()?,
            cols: m.cols(),
            rows: m.rows(),
        })
    }

    fn at(&self, x: i32, y: i32) -> f64 {
        f64::from(self.data[y as usize * self.step + x as usize])
    }

    /// Bilinear sample; `None` outside the image (one pixel of border kept for the
    /// gradient).
    fn sample(&self, x: f64, y: f64) -> Option<f64> {
        let (x0, y0) = (x.floor(), y.floor());
        if x0 < 1.0
            || y0 < 1.0
            || x0 + 2.0 >= f64::from(self.cols)
            || y0 + 2.0 >= f64::from(self.rows)
        {
            return None;
        }
        let (ax, ay) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i32, y0 as i32);
        let top = self.at(xi, yi) * (1.0 - ax) + self.at(xi + 1, yi) * ax;
        let bottom = self.at(xi, yi + 1) * (1.0 - ax) + self.at(xi + 1, yi + 1) * ax;
        Some(top * (1.0 - ay) + bottom * ay)
    }
}

/// Normalised cross-correlation of the `(2 r + 1)`-square patches around `desired` in
/// `desired_image` and around `current` in `current_image` (8-bit gray, bilinear
/// samples): 1 for patches equal up to gain and offset. `None` at the border or for a
/// patch without contrast.
pub fn patch_ncc(
    desired_image: &Mat,
    current_image: &Mat,
    desired: &Point2<f64>,
    current: &Point2<f64>,
    half_window_px: i32,
) -> Option<f64> {
    let (d_img, c_img) = (Gray::of(desired_image)?, Gray::of(current_image)?);
    let r = half_window_px.max(1);
    let (mut sd, mut sc, mut sdd, mut scc, mut sdc, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for dy in -r..=r {
        for dx in -r..=r {
            let (ox, oy) = (f64::from(dx), f64::from(dy));
            let a = d_img.sample(desired.x + ox, desired.y + oy)?;
            let b = c_img.sample(current.x + ox, current.y + oy)?;
            (sd, sc, sdd, scc, sdc, n) = (
                sd + a,
                sc + b,
                sdd + a * a,
                scc + b * b,
                sdc + a * b,
                n + 1.0,
            );
        }
    }
    let var_d = sdd - sd * sd / n;
    let var_c = scc - sc * sc / n;
    let cov = sdc - sd * sc / n;
    (var_d > 1e-9 && var_c > 1e-9).then(|| cov / (var_d * var_c).sqrt())
}

/// Refines `current[i]` so that the patch around it in `current_image` matches the
/// patch around `desired[i]` in `desired_image` (both 8-bit gray). Points that do not
/// lock on are left as they were. Returns how many were refined.
pub fn refine_matches(
    desired_image: &Mat,
    current_image: &Mat,
    desired: &[Point2<f64>],
    current: &mut [Point2<f64>],
    cfg: &SubpixelConfig,
) -> usize {
    let (Some(d_img), Some(c_img)) = (Gray::of(desired_image), Gray::of(current_image)) else {
        return 0;
    };
    let r = cfg.half_window_px.max(1);
    let n = ((2 * r + 1) * (2 * r + 1)) as usize;
    let mut template = Vec::with_capacity(n);
    let mut grad = Vec::with_capacity(n);
    let mut samples = Vec::with_capacity(n);
    let mut refined = 0;
    'points: for (d, c) in desired.iter().zip(current.iter_mut()) {
        template.clear();
        grad.clear();
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (d.x + f64::from(dx), d.y + f64::from(dy));
                let (Some(t), Some(xp), Some(xm), Some(yp), Some(ym)) = (
                    d_img.sample(x, y),
                    d_img.sample(x + 1.0, y),
                    d_img.sample(x - 1.0, y),
                    d_img.sample(x, y + 1.0),
                    d_img.sample(x, y - 1.0),
                ) else {
                    continue 'points;
                };
                template.push(t);
                grad.push([0.5 * (xp - xm), 0.5 * (yp - ym)]);
            }
        }
        let mean_t = template.iter().sum::<f64>() / n as f64;
        let gx_mean = grad.iter().map(|g| g[0]).sum::<f64>() / n as f64;
        let gy_mean = grad.iter().map(|g| g[1]).sum::<f64>() / n as f64;
        // The mean-removed gradients: the bias compensation's Jacobian.
        for g in grad.iter_mut() {
            g[0] -= gx_mean;
            g[1] -= gy_mean;
        }
        let (mut hxx, mut hxy, mut hyy) = (0.0, 0.0, 0.0);
        for g in &grad {
            hxx += g[0] * g[0];
            hxy += g[0] * g[1];
            hyy += g[1] * g[1];
        }
        let trace = hxx + hyy;
        let det = hxx * hyy - hxy * hxy;
        let min_eig = 0.5 * (trace - (trace * trace - 4.0 * det).max(0.0).sqrt());
        if min_eig / (n as f64) < cfg.min_eigenvalue || det <= 0.0 {
            continue;
        }
        let start = *c;
        let mut p = start;
        let mut locked = false;
        for _ in 0..cfg.max_iterations {
            samples.clear();
            for dy in -r..=r {
                for dx in -r..=r {
                    match c_img.sample(p.x + f64::from(dx), p.y + f64::from(dy)) {
                        Some(v) => samples.push(v),
                        None => continue 'points,
                    }
                }
            }
            let mean_i = samples.iter().sum::<f64>() / n as f64;
            let (mut bx, mut by) = (0.0, 0.0);
            for ((i, t), g) in samples.iter().zip(&template).zip(&grad) {
                let e = (i - mean_i) - (t - mean_t);
                bx += g[0] * e;
                by += g[1] * e;
            }
            // Inverse compositional: the template's step, applied inverted.
            let sx = (hyy * bx - hxy * by) / det;
            let sy = (hxx * by - hxy * bx) / det;
            p = Point2::new(p.x - sx, p.y - sy);
            if (p - start).norm() > cfg.max_shift_px {
                continue 'points;
            }
            if sx.hypot(sy) < cfg.step_tolerance_px {
                locked = true;
                break;
            }
        }
        if locked {
            *c = p;
            refined += 1;
        }
    }
    refined
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, CV_8UC1};

    /// A smooth texture, shifted by `(sx, sy)` pixels.
    fn texture(sx: f64, sy: f64) -> Mat {
        let mut m = Mat::new_rows_cols_with_default(120, 160, CV_8UC1, Scalar::all(0.0)).unwrap();
        for y in 0..120 {
            for x in 0..160 {
                let (u, v) = (f64::from(x) - sx, f64::from(y) - sy);
                let val = 128.0
                    + 50.0 * (0.31 * u).sin() * (0.23 * v).cos()
                    + 40.0 * (0.17 * u + 0.29 * v).sin();
                *m.at_2d_mut::<u8>(y, x).unwrap() = val.round().clamp(0.0, 255.0) as u8;
            }
        }
        m
    }

    #[test]
    fn a_quantised_match_is_moved_to_the_true_sub_pixel_shift() {
        let (sx, sy) = (0.37, -0.42);
        let (a, b) = (texture(0.0, 0.0), texture(sx, sy));
        let desired = vec![
            Point2::new(50.0, 40.0),
            Point2::new(90.0, 70.0),
            Point2::new(120.0, 60.0),
        ];
        // The matches on whole pixels, as ORB gives them.
        let mut current: Vec<_> = desired.iter().map(|p| Point2::new(p.x, p.y)).collect();
        let n = refine_matches(&a, &b, &desired, &mut current, &SubpixelConfig::default());
        assert_eq!(n, 3);
        for (d, c) in desired.iter().zip(&current) {
            assert!((c.x - d.x - sx).abs() < 0.05, "{c:?} from {d:?}");
            assert!((c.y - d.y - sy).abs() < 0.05, "{c:?} from {d:?}");
        }
    }

    #[test]
    fn a_patch_without_texture_or_at_the_border_is_left_alone() {
        let flat = Mat::new_rows_cols_with_default(60, 60, CV_8UC1, Scalar::all(90.0)).unwrap();
        let desired = vec![Point2::new(30.0, 30.0), Point2::new(1.0, 1.0)];
        let mut current = desired.clone();
        let n = refine_matches(
            &flat,
            &flat,
            &desired,
            &mut current,
            &SubpixelConfig::default(),
        );
        assert_eq!(n, 0);
        assert_eq!(current, desired);
    }
}
