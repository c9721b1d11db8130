//! The per-frame API: one camera image in; the controller's epipoles, rotation and
//! features, or a typed reason why there are none.
//!
//! Chessboard target, homography path (the board is planar): the desired image is
//! processed once; each frame's corners are matched to it by their canonical order.

use crate::board::chessboard::{
    canonical_order, find_corners, subpix_half_window, BoardError, BoardSize,
};
use crate::board::corner_parity::{diagonal_contrast, parity_matches};
use crate::board::saddle_grid::{find_saddle_grid, SaddleGrid};
use crate::direct_alignment::{map_points, AlignmentTemplate};
use nalgebra::{Matrix3, Point2, Vector3};
use opencv::core::{Mat, Point2f, Size, TermCriteria, TermCriteria_Type, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use serde::{Deserialize, Serialize};
use vs_estimators::homography::PlanarMotion;
use vs_estimators::homography::{decompose_with_normal, dlt, plane_normal_from_model};
use vs_estimators::planar_motion_homography::refine_planar_motion;
use vs_estimators::plane_pose::{homography_pose, HomographyPose};
use vs_estimators::pure_rotation::{rotation_only_fit, PURE_ROTATION_MARGIN_PX};
use vs_estimators::NoMeasurement;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::distortion::undistort;
use vs_imaging::gray_image::GrayImage;

/// One frame's measurement, in the controller's units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameMeasurement {
    /// Undistorted corner pixels, in the order of the desired image.
    pub corners_px: Vec<[f64; 2]>,
    /// `e_au`, metres on the metric image plane; `None` at infinity or without baseline.
    pub e_au_m: Option<f64>,
    /// `e_du`, metres.
    pub e_du_m: Option<f64>,
    /// Cheirality: the desired camera centre lies behind the current camera.
    pub desired_centre_behind: bool,
    /// Rotation from the desired to the current camera frame, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Yaw of the current camera relative to the desired one about its vertical axis,
    /// radians: the heading error `theta - pi/2` that Remark 1 needs.
    pub heading_error_rad: f64,
    /// Correspondences consistent with the homography.
    pub inliers: usize,
    /// RMS transfer error over the inliers, pixels.
    pub rms_px: f64,
    /// Whether the corners were tracked from the previous frame (no full detection).
    pub tracked: bool,
    /// RMS error of the best pure rotation `x2 ~ K R K^-1 x1` (no translation) over
    /// the corners, pixels.
    pub rotation_only_rms_px: f64,
    /// A pure rotation explains the corners about as well as the homography does
    /// ([`PURE_ROTATION_MARGIN_PX`]): the baseline is too small to measure (Remark 1's
    /// case). `rotation` and `heading_error_rad` then come from that fit; the epipoles
    /// are kept (steps 1 and 2 cannot act without them) but their direction is noise.
    pub pure_rotation: bool,
}

/// Adjacent spacings along a row or a column of the grid may differ by this factor
/// (perspective changes them gradually: a few percent per square on the default
/// board, 20% at the closest oblique views); a corner that slid by a square makes one
/// spacing about zero, or two or more times its neighbour.
const MAX_ADJACENT_SPACING_RATIO: f64 = 1.6;

/// Whether the corners of a row-major grid of `columns` per row form a regular
/// lattice: along every row and every column, each spacing between neighbours is
/// within [`MAX_ADJACENT_SPACING_RATIO`] of the next, and no two corners lie closer
/// than half the median spacing in a row. A tracked corner that slid by a square
/// fails.
pub fn grid_regular(corners: &[Point2<f64>], columns: usize) -> bool {
    if columns < 2 || corners.len() < 2 || !corners.len().is_multiple_of(columns) {
        return true;
    }
    let rows = corners.len() / columns;
    let at = |r: usize, c: usize| corners[r * columns + c];
    let line_regular = |points: &[Point2<f64>]| {
        points.windows(3).all(|w| {
            let (a, b) = ((w[1] - w[0]).norm(), (w[2] - w[1]).norm());
            a > 0.0 && b > 0.0 && a.max(b) <= MAX_ADJACENT_SPACING_RATIO * a.min(b)
        })
    };
    let rows_regular = (0..rows).all(|r| {
        let row: Vec<_> = (0..columns).map(|c| at(r, c)).collect();
        line_regular(&row)
    });
    let columns_regular = (0..columns).all(|c| {
        let column: Vec<_> = (0..rows).map(|r| at(r, c)).collect();
        line_regular(&column)
    });
    rows_regular && columns_regular && corners_distinct(corners, columns)
}

/// Whether no two corners of a row-major grid of `columns` per row lie closer than
/// half the median distance between neighbours in a row.
fn corners_distinct(corners: &[Point2<f64>], columns: usize) -> bool {
    let mut spacing: Vec<f64> = corners
        .chunks(columns)
        .flat_map(|row| row.windows(2).map(|w| (w[1] - w[0]).norm()))
        .collect();
    if spacing.is_empty() {
        return true;
    }
    spacing.sort_by(f64::total_cmp);
    let half_median = 0.5 * spacing[spacing.len() / 2];
    corners.iter().enumerate().all(|(i, p)| {
        corners[i + 1..]
            .iter()
            .all(|q| (q - p).norm() >= half_median)
    })
}

/// Tuning of the per-frame pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrameConfig {
    /// Metric focal distance of the controller's image plane, metres. Default 0.04.
    pub focal_length_m: f64,
    /// Detect on an image downscaled by this factor, then refine at full resolution.
    /// Default 2: a quarter of the pixels; the refined corners match a full-resolution
    /// detection to well within 0.1 px (test `downscaled_detection_refines_to_full_resolution`).
    pub detection_downscale: u32,
    /// Track corners from the previous frame while the homography to the desired image
    /// explains them to within this RMS, pixels. 0 disables tracking. Default 1.
    pub tracking_rms_px: f64,
    /// Constrain the motion to the floor plane (camera axis horizontal): fit the
    /// homography's yaw and `t / d` only ([`vs_estimators::planar_motion_homography`]). Default off
    /// (the general case); the vision process turns it on for the robot.
    pub planar_motion: bool,
    /// Detect with [`crate::board::saddle_grid`] first, OpenCV's sector-based detector only
    /// where its saddle points form no grid. Default on; off, OpenCV's detector alone
    /// (the benchmark's comparison).
    pub saddle_detection: bool,
    /// Refine each frame's corners by aligning the image with the desired one
    /// ([`crate::direct_alignment`]): the desired corners mapped through the refined
    /// homography. Needs a camera without lens distortion. Default off.
    pub direct_alignment: bool,
    /// Decompose the homography with the plane normal the desired image gives
    /// ([`vs_estimators::homography::decompose_with_normal`]) rather than choosing between
    /// the two generic solutions by it. Default off.
    pub known_normal: bool,
}

impl Default for FrameConfig {
    fn default() -> Self {
        Self {
            focal_length_m: 0.04,
            detection_downscale: 2,
            tracking_rms_px: 1.0,
            planar_motion: false,
            saddle_detection: true,
            direct_alignment: false,
            known_normal: false,
        }
    }
}

/// Turns frames into measurements against a fixed desired image.
pub struct FrameProcessor {
    cal: CameraCalibration,
    board: BoardSize,
    cfg: FrameConfig,
    desired: Vec<Point2<f64>>,
    normal_prior: Vector3<f64>,
    /// The desired image's checker parity per corner ([`crate::board::corner_parity`]).
    desired_parity: Vec<Option<f64>>,
    previous_raw: Option<Vec<Point2<f64>>>,
    /// The corners of the frame before the previous one (for a constant-velocity
    /// prediction of the next corners).
    before_previous_raw: Option<Vec<Point2<f64>>>,
    /// The desired image's board for [`FrameConfig::direct_alignment`], with its
    /// corners in image pixels.
    alignment: Option<(AlignmentTemplate, Vec<Point2<f64>>)>,
}

fn criteria() -> opencv::Result<TermCriteria> {
    TermCriteria::new(
        TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32,
        30,
        0.01,
    )
}

/// A frame whose homography has no physically valid decomposition is measured as a
/// pure rotation if that explains its corners within this RMS, pixels.
const AT_GOAL_ROTATION_RMS_PX: f64 = 0.5;

/// Both images are blurred by this before they are aligned, pixels: bilinear
/// interpolation of the rendered board's one-pixel edges biased the scale (`D`'s zero
/// 0.9-1.5 cm off 5-30 cm from the goal; 0.24-0.51 cm at 1 px of blur, 0.24-0.41 cm
/// at 1.5 px: `cargo run --release -p vs-vision --example d_bias_along_axis`).
const ALIGNMENT_BLUR_SIGMA_PX: f64 = 1.5;

/// `image` blurred by [`ALIGNMENT_BLUR_SIGMA_PX`], continuous.
fn blurred(image: &impl opencv::core::ToInputArray) -> opencv::Result<Mat> {
    let mut out = Mat::default();
    imgproc::gaussian_blur(
        image,
        &mut out,
        Size::new(0, 0),
        ALIGNMENT_BLUR_SIGMA_PX,
        ALIGNMENT_BLUR_SIGMA_PX,
        opencv::core::BORDER_REPLICATE,
    )?;
    Ok(out)
}

/// The board's inner corners in its own frame (unit squares), row by row.
fn board_model(board: BoardSize) -> Vec<Point2<f64>> {
    (0..board.rows)
        .flat_map(|r| (0..board.columns).map(move |c| Point2::new(f64::from(c), f64::from(r))))
        .collect()
}

/// The template of the desired board: its squares out to half a square beyond the
/// outer corners (all its inner edges, none of its border).
fn alignment_template(
    gray: &Mat,
    raw: &[Point2<f64>],
    board: BoardSize,
) -> Result<AlignmentTemplate, NoMeasurement> {
    let (cols, rows) = (board.columns as usize, board.rows as usize);
    let to_image = dlt(&board_model(board), raw)
        .ok_or_else(|| NoMeasurement::Degenerate("desired board homography".into()))?;
    let (c1, r1) = (cols as f64 - 0.5, rows as f64 - 0.5);
    let quad = [(-0.5, -0.5), (c1, -0.5), (c1, r1), (-0.5, r1)].map(|(x, y)| {
        let p = to_image * nalgebra::Vector3::new(x, y, 1.0);
        Point2::new(p.x / p.z, p.y / p.z)
    });
    let smooth = blurred(gray).map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
    let image = GrayImage::of_mat(&smooth).map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
    AlignmentTemplate::new(image, &quad)
        .ok_or_else(|| NoMeasurement::Degenerate("desired board has no edges to align".into()))
}

fn to_gray(image: &Mat) -> Result<Mat, NoMeasurement> {
    crate::board::chessboard::to_gray(image).map_err(|e| NoMeasurement::BadFrame(e.to_string()))
}

/// Refines approximate corners at full resolution with `cornerSubPix`.
fn refine_corners(
    gray: &Mat,
    approx: &[Point2<f64>],
    window: i32,
) -> Result<Vec<Point2<f64>>, NoMeasurement> {
    let mut c: Vector<Point2f> = approx
        .iter()
        .map(|p| Point2f::new(p.x as f32, p.y as f32))
        .collect();
    let crit = criteria().map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
    imgproc::corner_sub_pix(
        gray,
        &mut c,
        Size::new(window, window),
        Size::new(-1, -1),
        crit,
    )
    .map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
    Ok(c.iter()
        .map(|p| Point2::new(f64::from(p.x), f64::from(p.y)))
        .collect())
}

impl FrameProcessor {
    /// Processes the desired image once. Its board must be found.
    pub fn new(
        cal: CameraCalibration,
        board: BoardSize,
        desired_image: &Mat,
        cfg: FrameConfig,
    ) -> Result<Self, NoMeasurement> {
        let mut raw = find_corners(desired_image, board).map_err(|e| match e {
            BoardError::NotFound => NoMeasurement::NoTarget,
            other => NoMeasurement::BadFrame(other.to_string()),
        })?;
        // The per-frame path orders every frame from the image and then like the
        // desired image (`orient_like_desired`): the same rule for the desired image
        // and the frames, so a frame whose checker contrast is too weak for the
        // board-frame order still matches the desired order.
        canonical_order(&mut raw, board);
        let desired = undistort(&raw, &cal).map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
        let normal_prior = dlt(&board_model(board), &desired)
            .and_then(|h| plane_normal_from_model(&h, &cal.k))
            .ok_or_else(|| NoMeasurement::Degenerate("desired board pose".into()))?;
        let gray = to_gray(desired_image)?;
        let desired_parity = diagonal_contrast(&gray, &raw, board.columns as usize);
        let alignment = if cfg.direct_alignment {
            if cal.distortion.iter().any(|&d| d != 0.0) {
                return Err(NoMeasurement::BadFrame(
                    "direct alignment needs a camera without lens distortion".into(),
                ));
            }
            let template = alignment_template(&gray, &raw, board)?;
            Some((template, raw.clone()))
        } else {
            None
        };
        Ok(Self {
            cal,
            board,
            cfg,
            desired,
            normal_prior,
            desired_parity,
            previous_raw: None,
            before_previous_raw: None,
            alignment,
        })
    }

    /// Whether one homography from the desired corners explains tracked corners `raw`
    /// as the track's test asks (RMS within `tracking_rms_px` over the corners within
    /// 1 px, at least 90% of them), by a direct linear fit.
    fn tracked_fit_acceptable(&self, raw: &[Point2<f64>]) -> bool {
        let Ok(current) = undistort(raw, &self.cal) else {
            return false;
        };
        let Some(h) = dlt(&self.desired, &current) else {
            return false;
        };
        let errors: Vec<f64> = self
            .desired
            .iter()
            .zip(&current)
            .filter_map(|(d, c)| {
                let p = h * Vector3::new(d.x, d.y, 1.0);
                (p.z.abs() > 1e-12).then(|| (Point2::new(p.x / p.z, p.y / p.z) - c).norm())
            })
            .collect();
        let inliers: Vec<f64> = errors.iter().copied().filter(|e| *e <= 1.0).collect();
        let rms = (inliers.iter().map(|e| e * e).sum::<f64>() / inliers.len().max(1) as f64).sqrt();
        inliers.len() * 10 >= self.board.corners() * 9 && rms <= self.cfg.tracking_rms_px
    }

    /// With [`FrameConfig::direct_alignment`], the desired corners mapped through the
    /// homography aligned on `gray` from the one `raw` gives; else `raw`. An alignment
    /// that fails, or moves a corner by more than a pixel, leaves `raw`.
    fn aligned(&self, gray: &Mat, raw: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
        let Some((template, desired_raw)) = &self.alignment else {
            return raw;
        };
        let refined = dlt(desired_raw, &raw).and_then(|h0| {
            // Blur only the board's neighbourhood: its corners' box, plus the half
            // square the template reaches beyond them, and the blur's support.
            let square_px = raw
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .fold(0.0, f64::max)
                .min(f64::from(gray.cols()));
            let margin = 4.0 * ALIGNMENT_BLUR_SIGMA_PX + 0.6 * square_px + 2.0;
            let (lo, hi) = raw.iter().fold(
                (
                    Point2::new(f64::MAX, f64::MAX),
                    Point2::new(f64::MIN, f64::MIN),
                ),
                |(lo, hi), p| {
                    (
                        Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
                        Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
                    )
                },
            );
            let x0 = (lo.x - margin).floor().max(0.0) as i32;
            let y0 = (lo.y - margin).floor().max(0.0) as i32;
            let x1 = ((hi.x + margin).ceil() as i32).min(gray.cols());
            let y1 = ((hi.y + margin).ceil() as i32).min(gray.rows());
            if x1 - x0 < 8 || y1 - y0 < 8 {
                return None;
            }
            let roi = Mat::roi(gray, opencv::core::Rect::new(x0, y0, x1 - x0, y1 - y0)).ok()?;
            let blurred = blurred(&roi).ok()?;
            let image = GrayImage::of_mat(&blurred).ok()?;
            let (ox, oy) = (f64::from(x0), f64::from(y0));
            let to_roi = Matrix3::new(1.0, 0.0, -ox, 0.0, 1.0, -oy, 0.0, 0.0, 1.0);
            let from_roi = Matrix3::new(1.0, 0.0, ox, 0.0, 1.0, oy, 0.0, 0.0, 1.0);
            let (h, _) = template.align(image, &(to_roi * h0))?;
            map_points(&(from_roi * h), desired_raw)
        });
        refined
            .filter(|mapped| mapped.iter().zip(&raw).all(|(a, b)| (a - b).norm() < 1.0))
            .unwrap_or(raw)
    }

    /// Detects the board on the downscaled image, and refines the corners at full
    /// resolution. First [`crate::board::saddle_grid`] (with [`FrameConfig::saddle_detection`]):
    /// a frame with fewer saddle points than half the board's corners, or whose largest
    /// lattice of them is smaller than half the board, holds no board; one whose
    /// saddle points form a larger lattice but not the board's goes on to OpenCV's
    /// sector-based detector (`findChessboardCornersSB`).
    ///
    /// Measured for OpenCV's detectors on the 25 real left images (640x512), a
    /// uniform-noise and a black frame, single-threaded:
    /// - half size, sector-based: 25/25 boards, 12.4 ms median (26.6 max), 9 ms on
    ///   noise, 6 ms on black;
    /// - half size, classic detector with adaptive threshold: 25/25, 0.6 s on noise;
    /// - half size with the classic fast check: 2-3/25;
    /// - full size, classic with adaptive threshold: 25/25, 7.9 s on noise.
    fn detect(&self, gray: &Mat) -> Result<Vec<Point2<f64>>, NoMeasurement> {
        let s = self.cfg.detection_downscale.max(1);
        let size = Size::new(self.board.columns as i32, self.board.rows as i32);
        if self.cfg.saddle_detection {
            match find_saddle_grid(gray, self.board, s) {
                Ok(SaddleGrid::Found(coarse)) => return self.refine_detection(gray, &coarse, s),
                Ok(SaddleGrid::TooFewSaddles) => return Err(NoMeasurement::NoTarget),
                // A board in view gives most of its lattice even where a few corners
                // are missed; less than half of it is texture or noise.
                Ok(SaddleGrid::NoGrid { largest_lattice })
                    if 2 * largest_lattice < self.board.corners() =>
                {
                    return Err(NoMeasurement::NoTarget)
                }
                Ok(SaddleGrid::NoGrid { .. }) | Err(_) => {} // OpenCV's detector decides
            }
        }
        if s > 1 {
            let mut small = Mat::default();
            let dsize = Size::new(gray.cols() / s as i32, gray.rows() / s as i32);
            imgproc::resize(gray, &mut small, dsize, 0.0, 0.0, imgproc::INTER_AREA)
                .map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
            let mut corners = Vector::<Point2f>::new();
            let found =
                calib3d::find_chessboard_corners_sb(&small, size, &mut corners, 0).unwrap_or(false);
            if !found || corners.len() != self.board.corners() {
                return Err(NoMeasurement::NoTarget);
            }
            let scaled: Vec<Point2<f64>> = corners
                .iter()
                .map(|p| {
                    Point2::new(
                        (f64::from(p.x) + 0.5) * f64::from(s) - 0.5,
                        (f64::from(p.y) + 0.5) * f64::from(s) - 0.5,
                    )
                })
                .collect();
            return self.refine_detection(gray, &scaled, s);
        }
        let mut raw = find_corners(gray, self.board).map_err(|e| match e {
            BoardError::NotFound => NoMeasurement::NoTarget,
            other => NoMeasurement::BadFrame(other.to_string()),
        })?;
        canonical_order(&mut raw, self.board);
        Ok(raw)
    }

    /// Refines corners found on an image downscaled by `s` at full resolution: a window
    /// of at most `5 + 2 s` pixels first (the coarse corners are within about `s`
    /// pixels), then the board's own window; canonical order.
    fn refine_detection(
        &self,
        gray: &Mat,
        coarse: &[Point2<f64>],
        s: u32,
    ) -> Result<Vec<Point2<f64>>, NoMeasurement> {
        let half = subpix_half_window(coarse, self.board);
        let mut refined = refine_corners(gray, coarse, half.min(5 + 2 * s as i32))?;
        refined = refine_corners(gray, &refined, half)?;
        canonical_order(&mut refined, self.board);
        Ok(refined)
    }

    /// The desired image's undistorted corner pixels, in canonical order.
    pub fn desired_corners_px(&self) -> Vec<[f64; 2]> {
        self.desired.iter().map(|p| [p.x, p.y]).collect()
    }

    /// Processes one frame (BGR or gray).
    pub fn process(&mut self, image: &Mat) -> Result<FrameMeasurement, NoMeasurement> {
        if image.empty() {
            return Err(NoMeasurement::BadFrame("empty image".into()));
        }
        let min = crate::board::chessboard::MIN_SIDE_PX;
        if image.cols() < min || image.rows() < min {
            return Err(NoMeasurement::BadFrame(format!(
                "{}x{} is smaller than {min}x{min}",
                image.cols(),
                image.rows()
            )));
        }
        let gray = to_gray(image)?;
        // Track: refine the previous corners in this frame and accept them if one
        // homography still explains them against the desired image.
        if let (Some(prev), true) = (self.previous_raw.clone(), self.cfg.tracking_rms_px > 0.0) {
            // Start from a constant-velocity prediction: the board moves steadily in
            // step 1's rotation, by more than half an 8-px square per frame at 2 rad/s.
            let predicted: Vec<Point2<f64>> = match &self.before_previous_raw {
                Some(pp) if pp.len() == prev.len() => {
                    prev.iter().zip(pp).map(|(p, q)| p + (p - q)).collect()
                }
                _ => prev.clone(),
            };
            let refined = refine_corners(&gray, &predicted, subpix_half_window(&prev, self.board));
            // A grid shifted by one square still fits a homography: check the parity.
            // A single corner that slid by a square (onto its neighbour two squares
            // away, or diagonally off the board's end onto the outer corner of its
            // last square: both keep the parity) is one outlier of the homography,
            // within the 90% allowed below, and would be tracked on for ever, biasing
            // step 3's `D` (measured: the run ended 15-49 cm from the goal after a
            // vision restart). Check that the grid is regular.
            let refined = refined.ok().filter(|raw| {
                grid_regular(raw, self.board.columns as usize)
                    && parity_matches(
                        &diagonal_contrast(&gray, raw, self.board.columns as usize),
                        &self.desired_parity,
                    )
            });
            // The track is judged on the tracked corners themselves: the aligned ones
            // are the desired corners mapped through one homography, which fits them
            // exactly whatever the frame shows.
            let judged = refined.and_then(|raw| {
                let accepted = if self.alignment.is_some() {
                    self.tracked_fit_acceptable(&raw)
                } else {
                    true
                };
                accepted.then(|| self.aligned(&gray, raw))
            });
            if let Some(raw) = judged {
                if let Ok(m) = self.measure(raw, true) {
                    // 90% of the corners: on the real rig 2 of 54 corners near the image
                    // border exceed 1 px of transfer error even when detected afresh.
                    if m.rms_px <= self.cfg.tracking_rms_px
                        && m.inliers * 10 >= self.board.corners() * 9
                    {
                        return Ok(m);
                    }
                }
            }
        }
        // The last frame's corners, kept for the next frame's constant-velocity
        // prediction: without them, a track lost in fast motion (step 1's turn moves
        // the board 6-9 px a frame, more than half a square) was lost again on every
        // following frame, each a full detection (8-15 ms, against 1-2 ms tracked),
        // until the motion slowed: 7 and 12 frames in a row in the default run, the
        // vision stage's p99.
        let last = self.previous_raw.take();
        self.before_previous_raw = None;
        let mut raw = self.detect(&gray)?;
        self.orient_like_desired(&gray, &mut raw);
        let raw = self.aligned(&gray, raw);
        let detected = self.measure(raw, false);
        if detected.is_ok() {
            self.before_previous_raw = last.filter(|l| {
                self.previous_raw
                    .as_ref()
                    .is_some_and(|p| p.len() == l.len())
            });
        }
        detected
    }

    /// Puts freshly detected corners in the desired image's order where the board
    /// tells its two ends apart. `canonical_order` decides from the image alone (the
    /// list runs down and to the right), which picks the wrong end of a board rolled
    /// by more than about 90 degrees against the desired view: on the real rig, left02
    /// against left01 gave a heading error of 167 degrees. With an odd number of
    /// corners per row plus column (9x6, not 7x5) reversing the list swaps the checker
    /// parity at every corner, so the parity says which order is the desired one.
    fn orient_like_desired(&self, gray: &Mat, raw: &mut [Point2<f64>]) {
        if (self.board.columns + self.board.rows).is_multiple_of(2) {
            return; // both ends alike: the image-based order is all there is
        }
        let columns = self.board.columns as usize;
        if parity_matches(&diagonal_contrast(gray, raw, columns), &self.desired_parity) {
            return;
        }
        raw.reverse();
        if !parity_matches(&diagonal_contrast(gray, raw, columns), &self.desired_parity) {
            raw.reverse(); // neither order is clear (weak contrast): keep the image's
        }
    }

    fn measure(
        &mut self,
        raw: Vec<Point2<f64>>,
        tracked: bool,
    ) -> Result<FrameMeasurement, NoMeasurement> {
        let current =
            undistort(&raw, &self.cal).map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
        if current
            .iter()
            .any(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(NoMeasurement::BadFrame("non-finite corner".into()));
        }
        let pose = match homography_pose(
            &self.desired,
            &current,
            &self.cal.k,
            &self.cal.k,
            &self.normal_prior,
            500,
        ) {
            Ok(pose) => pose,
            // At the goal the homography is the identity up to noise, and its
            // decomposition may have no physically valid solution. A pure rotation
            // that explains the corners is then the measurement: the heading and `D`
            // step 3 needs, without epipoles (no baseline). Reported as degenerate,
            // these frames held the robot at the goal, and a replay of the JPEG
            // frames judged 3-5 of them otherwise (`tests/integration/pipeline.rs`).
            Err(reason) => match rotation_only_fit(&self.cal.k, &self.desired, &current) {
                Some((r_only, rms)) if rms <= AT_GOAL_ROTATION_RMS_PX => HomographyPose {
                    motion: PlanarMotion {
                        r: r_only,
                        t_over_d: Vector3::zeros(),
                        n: self.normal_prior,
                    },
                    inliers: current.len(),
                    rms_px: rms,
                    h_px: Matrix3::identity(),
                },
                _ => return Err(NoMeasurement::Degenerate(reason)),
            },
        };
        let mut best = pose.motion;
        if self.cfg.known_normal && pose.motion.t_over_d != Vector3::zeros() {
            if let Some(m) = decompose_with_normal(
                &pose.h_px,
                &self.cal.k,
                &self.cal.k,
                &self.desired,
                &self.normal_prior,
            ) {
                best = m;
            }
        }
        let mut rms_px = pose.rms_px;
        if self.cfg.planar_motion {
            let (m, rms) = refine_planar_motion(
                &self.desired,
                &current,
                &self.cal.k,
                &self.normal_prior,
                &best,
            )
            .ok_or_else(|| NoMeasurement::Degenerate("planar-motion fit diverged".into()))?;
            (best, rms_px) = (m, rms);
        }
        let r: Matrix3<f64> = best.r;
        let t = best.t_over_d;
        let f = self.cfg.focal_length_m;
        let rotation_only = rotation_only_fit(&self.cal.k, &self.desired, &current);
        let rotation_only_rms_px = rotation_only.map_or(f64::INFINITY, |(_, rms)| rms);
        let pure_rotation = rotation_only_rms_px <= rms_px + PURE_ROTATION_MARGIN_PX;
        // Without a visible baseline the decomposition trades rotation for translation
        // (0.3 degrees of an 8-degree turn on the default board); the 3-parameter fit
        // does not. The epipoles keep the decomposition's `R` and `t`, as a pair.
        let reported = match rotation_only {
            Some((r_only, _)) if pure_rotation => r_only,
            _ => r,
        };
        let project = |v: &Vector3<f64>| {
            (t.norm() > 1e-9 && v.z.abs() > 1e-9 * v.norm()).then(|| f * v.x / v.z)
        };
        let current_in_desired = -(r.transpose() * t);
        self.before_previous_raw = self.previous_raw.replace(raw);
        Ok(FrameMeasurement {
            corners_px: current.iter().map(|p| [p.x, p.y]).collect(),
            e_au_m: project(&t),
            e_du_m: project(&current_in_desired),
            desired_centre_behind: t.z < 0.0,
            rotation: [
                [reported[(0, 0)], reported[(0, 1)], reported[(0, 2)]],
                [reported[(1, 0)], reported[(1, 1)], reported[(1, 2)]],
                [reported[(2, 0)], reported[(2, 1)], reported[(2, 2)]],
            ],
            heading_error_rad: reported[(0, 2)].atan2(reported[(0, 0)]),
            inliers: pose.inliers,
            rms_px,
            tracked,
            rotation_only_rms_px,
            pure_rotation,
        })
    }

    /// Processes a raw RGB8 or gray buffer, validating its size first.
    pub fn process_buffer(
        &mut self,
        bytes: &[u8],
        width: usize,
        height: usize,
        channels: usize,
    ) -> Result<FrameMeasurement, NoMeasurement> {
        let bgr = image_from_buffer(bytes, width, height, channels)?;
        self.process(&bgr)
    }
}

/// A raw RGB8 or gray buffer as an OpenCV image (BGR or gray), its size checked first.
pub fn image_from_buffer(
    bytes: &[u8],
    width: usize,
    height: usize,
    channels: usize,
) -> Result<Mat, NoMeasurement> {
    if !(channels == 1 || channels == 3) {
        return Err(NoMeasurement::BadFrame(format!(
            "{channels} channels; expected 1 or 3"
        )));
    }
    let expected = width
        .checked_mul(height)
        .and_then(|p| p.checked_mul(channels))
        .ok_or_else(|| NoMeasurement::BadFrame("size overflows".into()))?;
    if bytes.len() != expected {
        return Err(NoMeasurement::BadFrame(format!(
            "{} bytes for a {width}x{height}x{channels} frame of {expected}",
            bytes.len()
        )));
    }
    let flat = Mat::from_slice(bytes).map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
    let img = flat
        .reshape(channels as i32, height as i32)
        .map_err(|e| NoMeasurement::BadFrame(e.to_string()))?
        .try_clone()
        .map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
    let bgr = if channels == 3 {
        let mut out = Mat::default();
        imgproc::cvt_color(&img, &mut out, imgproc::COLOR_RGB2BGR, 0)
            .map_err(|e| NoMeasurement::BadFrame(e.to_string()))?;
        out
    } else {
        img
    };
    Ok(bgr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_corner_that_slid_by_a_square_makes_the_grid_irregular() {
        // 7x5 corners, 8.6 px apart, like the default board from 14 m.
        let grid: Vec<Point2<f64>> = (0..5)
            .flat_map(|r| {
                (0..7).map(move |c| Point2::new(263.0 + 8.6 * c as f64, 221.0 + 8.6 * r as f64))
            })
            .collect();
        assert!(grid_regular(&grid, 7));
        // Corner 0 two rows down, onto corner 14 (the parity is the same there).
        let mut slid = grid.clone();
        slid[0] = grid[14] + nalgebra::Vector2::new(0.3, -0.2);
        assert!(!grid_regular(&slid, 7));
        // Corner 0 a square up and left, off the board (seen in a run).
        let mut off = grid.clone();
        off[0] = grid[0] - nalgebra::Vector2::new(8.6, 8.6);
        assert!(!grid_regular(&off, 7));
        // An interior corner onto its right neighbour.
        let mut onto = grid.clone();
        onto[17] = grid[18];
        assert!(!grid_regular(&onto, 7));
        // Perspective: spacings growing 15% per square along the rows stay regular.
        let persp: Vec<Point2<f64>> = (0..5)
            .flat_map(|r| {
                (0..7).map(move |c| {
                    let u: f64 = (0..c).map(|k| 8.0 * 1.15f64.powi(k)).sum();
                    Point2::new(263.0 + u, 221.0 + 8.6 * r as f64 * 1.15f64.powi(c))
                })
            })
            .collect();
        assert!(grid_regular(&persp, 7));
        // Sub-pixel noise on every corner is fine.
        let noisy: Vec<_> = grid
            .iter()
            .enumerate()
            .map(|(i, p)| p + nalgebra::Vector2::new(0.4 * ((i % 3) as f64 - 1.0), 0.3))
            .collect();
        assert!(grid_regular(&noisy, 7));
    }
}
