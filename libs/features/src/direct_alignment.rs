//! Refines the board's homography from the desired image to the current one by
//! aligning the images themselves (inverse-compositional Lucas-Kanade, Baker and
//! Matthews, IJCV 2004), starting from the corners' homography.
//!
//! Why: `cornerSubPix` places each corner with an error that depends on where the
//! corner falls between pixels (about 0.1 px on the rendered board, test
//! `rendered_corners_are_where_they_project`). Those errors cancel only where the
//! current image equals the desired one. The default board is 52 px wide at the goal,
//! so 1 cm along the axis moves its outer corners by 0.018 px: a lateral shift of a
//! fraction of a pixel moved `D`'s zero by up to 2 cm, and the epipoles of a sideways
//! offset of 6 cm at 4.3 m read a tenth of their size (`vservo run` recordings,
//! docs/RESULTS.md). The alignment uses every edge pixel of the board, at every
//! sub-pixel phase, so these errors average out; the corners are then the desired
//! ones mapped through the refined homography.
//!
//! The warp is a homography of the image, so it assumes no lens distortion over the
//! board ([`crate::board::frame_processor::FrameProcessor::new`] refuses the refinement otherwise).

use nalgebra::{Matrix3, Point2, SMatrix, SVector, Vector3};
use vs_imaging::GrayImage;

/// Template pixels whose gradient is below this (gray levels per pixel) are left out:
/// they carry no alignment information.
const MIN_GRADIENT: f32 = 2.0;
/// The iterations stop when the largest parameter step is below this (normalised
/// coordinates: about 1e-4 px).
const STEP_TOLERANCE: f64 = 1e-6;
/// At most this many iterations.
const MAX_ITERATIONS: usize = 30;

/// The desired image's board, prepared for alignment.
#[derive(Debug, Clone)]
pub struct AlignmentTemplate {
    /// Template pixels (desired-image coordinates).
    points: Vec<Point2<f64>>,
    values: Vec<f32>,
    /// Steepest-descent rows, one per pixel.
    steepest: Vec<SVector<f64, 8>>,
    /// The Gauss-Newton Hessian over every template pixel, `sum(sd sd^T)`: constant
    /// in the inverse-compositional form, so an iteration only subtracts the rows of
    /// pixels that the warp takes out of the image (none, on most frames).
    hessian: SMatrix<f64, 8, 8>,
    /// Pixel to normalised coordinates.
    normalise: Matrix3<f64>,
}

/// Whether `p` lies inside the convex polygon `q` (either orientation).
fn inside_convex(q: &[Point2<f64>], p: Point2<f64>) -> bool {
    let mut sign = 0.0;
    for i in 0..q.len() {
        let (a, b) = (q[i], q[(i + 1) % q.len()]);
        let cross = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
        if cross != 0.0 {
            if sign == 0.0 {
                sign = cross.signum();
            } else if cross.signum() != sign {
                return false;
            }
        }
    }
    true
}

fn apply(h: &Matrix3<f64>, p: &Point2<f64>) -> Option<Point2<f64>> {
    let y = h * Vector3::new(p.x, p.y, 1.0);
    (y.z.abs() > 1e-12).then(|| Point2::new(y.x / y.z, y.y / y.z))
}

impl AlignmentTemplate {
    /// The pixels of `desired` inside `region` (a convex polygon in image pixels: the
    /// board's squares as a quadrilateral, or a plane's matches' hull) whose gradient
    /// is not negligible. `None` if fewer than 64 remain or `region` has fewer than
    /// three vertices.
    pub fn new(desired: GrayImage<'_>, region: &[Point2<f64>]) -> Option<Self> {
        if region.len() < 3 {
            return None;
        }
        let (lo_x, hi_x) = region
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.x), h.max(p.x)));
        let (lo_y, hi_y) = region
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.y), h.max(p.y)));
        let x0 = (lo_x.floor().max(1.0)) as usize;
        let y0 = (lo_y.floor().max(1.0)) as usize;
        let x1 = (hi_x.ceil() as usize).min(desired.width.saturating_sub(2));
        let y1 = (hi_y.ceil() as usize).min(desired.height.saturating_sub(2));
        let (cx, cy) = (0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y));
        let scale = (0.5 * (hi_x - lo_x).max(hi_y - lo_y)).max(1.0);
        let normalise = Matrix3::new(
            1.0 / scale,
            0.0,
            -cx / scale,
            0.0,
            1.0 / scale,
            -cy / scale,
            0.0,
            0.0,
            1.0,
        );
        let (mut points, mut values, mut steepest) = (vec![], vec![], vec![]);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = Point2::new(x as f64, y as f64);
                if !inside_convex(region, p) {
                    continue;
                }
                let gx = 0.5 * (desired.at(x + 1, y) - desired.at(x - 1, y));
                let gy = 0.5 * (desired.at(x, y + 1) - desired.at(x, y - 1));
                if gx.abs().max(gy.abs()) < MIN_GRADIENT {
                    continue;
                }
                let (xn, yn) = ((p.x - cx) / scale, (p.y - cy) / scale);
                let (gx, gy) = (f64::from(gx) * scale, f64::from(gy) * scale);
                steepest.push(SVector::<f64, 8>::from([
                    gx * xn,
                    gx * yn,
                    gx,
                    gy * xn,
                    gy * yn,
                    gy,
                    -(gx * xn + gy * yn) * xn,
                    -(gx * xn + gy * yn) * yn,
                ]));
                points.push(p);
                values.push(desired.at(x, y));
            }
        }
        let hessian = steepest
            .iter()
            .fold(SMatrix::<f64, 8, 8>::zeros(), |h, sd| {
                h + sd * sd.transpose()
            });
        (points.len() >= 64).then_some(Self {
            points,
            values,
            steepest,
            hessian,
            normalise,
        })
    }

    /// Template pixels used.
    pub fn pixel_count(&self) -> usize {
        self.points.len()
    }

    /// Refines `h0` (desired pixels to current pixels) on `current`, with a gain and
    /// an offset of the gray levels fitted at every iteration. Returns the refined
    /// homography and the RMS gray-level residual; `None` if the warp leaves the image
    /// for more than half the template or the normal equations are singular.
    pub fn align(&self, current: GrayImage<'_>, h0: &Matrix3<f64>) -> Option<(Matrix3<f64>, f64)> {
        self.align_counted(current, h0).map(|(h, rms, _)| (h, rms))
    }

    /// As [`Self::align`], with the number of iterations it took.
    pub fn align_counted(
        &self,
        current: GrayImage<'_>,
        h0: &Matrix3<f64>,
    ) -> Option<(Matrix3<f64>, f64, usize)> {
        let a = self.normalise;
        let a_inv = a.try_inverse()?;
        let mut h = *h0;
        let mut warped = vec![0f32; self.points.len()];
        let mut valid = vec![false; self.points.len()];
        let mut rms = f64::INFINITY;
        let mut iterations = 0;
        for _ in 0..MAX_ITERATIONS {
            iterations += 1;
            let mut n_valid = 0usize;
            let (mut st, mut sw, mut stt, mut stw) = (0.0, 0.0, 0.0, 0.0);
            for (i, p) in self.points.iter().enumerate() {
                let v = apply(&h, p).and_then(|q| current.sample(q.x, q.y));
                valid[i] = v.is_some();
                if let Some(v) = v {
                    warped[i] = v;
                    let t = f64::from(self.values[i]);
                    let w = f64::from(v);
                    n_valid += 1;
                    st += t;
                    sw += w;
                    stt += t * t;
                    stw += t * w;
                }
            }
            if 2 * n_valid < self.points.len() {
                return None;
            }
            let n = n_valid as f64;
            let var_t = stt / n - (st / n).powi(2);
            if !(var_t > 0.0) {
                return None;
            }
            let gain = (stw / n - st / n * sw / n) / var_t;
            let offset = sw / n - gain * st / n;
            if !(gain > 0.0) {
                return None;
            }
            let mut hessian = self.hessian;
            let mut b = SVector::<f64, 8>::zeros();
            let mut sq = 0.0;
            for i in 0..self.points.len() {
                if !valid[i] {
                    let sd = &self.steepest[i];
                    hessian -= sd * sd.transpose();
                    continue;
                }
                // Residual in template gray levels: (I(W(x)) - offset) / gain - T(x).
                let e = (f64::from(warped[i]) - offset) / gain - f64::from(self.values[i]);
                b += self.steepest[i] * e;
                sq += e * e;
            }
            rms = (sq / n).sqrt();
            let step = hessian.cholesky()?.solve(&b);
            let d = Matrix3::new(
                1.0 + step[0],
                step[1],
                step[2],
                step[3],
                1.0 + step[4],
                step[5],
                step[6],
                step[7],
                1.0,
            );
            h = h * a_inv * d.try_inverse()? * a;
            if step.amax() < STEP_TOLERANCE {
                break;
            }
        }
        Some((h, rms, iterations))
    }
}

/// The corners `desired` mapped through `h`.
pub fn map_points(h: &Matrix3<f64>, desired: &[Point2<f64>]) -> Option<Vec<Point2<f64>>> {
    desired.iter().map(|p| apply(h, p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth blob pattern, shifted by `(dx, dy)`.
    fn pattern(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
        let mut px = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f64 - dx, y as f64 - dy);
                let s = ((u * 0.31).sin() * (v * 0.23).cos() + (0.17 * (u + v)).sin()) * 60.0;
                px[y * w + x] = (128.0 + s).clamp(0.0, 255.0) as u8;
            }
        }
        px
    }

    #[test]
    fn alignment_recovers_a_sub_pixel_shift() {
        let (w, h) = (120, 100);
        let t = pattern(w, h, 0.0, 0.0);
        let c = pattern(w, h, 0.37, -0.21);
        let region = [
            Point2::new(20.0, 20.0),
            Point2::new(100.0, 20.0),
            Point2::new(100.0, 80.0),
            Point2::new(20.0, 80.0),
        ];
        let template = AlignmentTemplate::new(
            GrayImage {
                pixels: &t,
                width: w,
                height: h,
            },
            &region,
        )
        .unwrap();
        let (hm, _) = template
            .align(
                GrayImage {
                    pixels: &c,
                    width: w,
                    height: h,
                },
                &Matrix3::identity(),
            )
            .unwrap();
        let q = apply(&hm, &Point2::new(60.0, 50.0)).unwrap();
        // 8-bit quantisation of the pattern leaves a few thousandths of a pixel.
        assert!(
            (q.x - 60.37).abs() < 0.02 && (q.y - 49.79).abs() < 0.02,
            "{q}"
        );
    }

    #[test]
    fn a_flat_template_is_refused() {
        let flat = vec![100u8; 50 * 50];
        let img = GrayImage {
            pixels: &flat,
            width: 50,
            height: 50,
        };
        let region = [
            Point2::new(5.0, 5.0),
            Point2::new(45.0, 5.0),
            Point2::new(45.0, 45.0),
            Point2::new(5.0, 45.0),
        ];
        assert!(AlignmentTemplate::new(img, &region).is_none());
    }
}
