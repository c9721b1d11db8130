//! The per-frame API for non-planar targets: one image in; the fundamental-matrix
//! path's measurement ([`vs_estimators::epipolar_measurement`]) with the matched points, or a
//! typed reason. Two sources of correspondences against the desired image:
//! - `markers`: ArUco markers matched by id and corner ([`MarkerFrameProcessor`]);
//! - `natural`: ORB features matched by descriptor ([`OrbMatcher`]), for any textured
//!   scene.

use crate::markers::marker_frame::MarkerFrameProcessor;
use crate::natural::orb_matcher::OrbMatcher;
use nalgebra::Point2;
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;
use vs_estimators::epipolar_measurement::{EpipolarConfig, EpipolarMeasurement, EpipolarMeasurer};
use vs_estimators::no_measurement::NoMeasurement;
use vs_estimators::robust::inliers_of;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::distortion::undistort;

/// ORB features extracted from each image of the natural path.
pub const ORB_FEATURES: i32 = 1500;

/// Fewest ORB matches the natural path measures from: the planar-motion `F` needs 3
/// per sample, RANSAC a margin of inliers beyond them.
pub const MIN_NATURAL_MATCHES: usize = 16;

/// One frame's measurement and the correspondences it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct EpipolarFrame {
    /// The two-view measurement.
    pub epipolar: EpipolarMeasurement,
    /// Undistorted points in the desired image, pixels.
    pub desired_px: Vec<Point2<f64>>,
    /// The same points in this frame, in the same order.
    pub current_px: Vec<Point2<f64>>,
}

/// Where the correspondences come from.
enum Source {
    Markers(MarkerFrameProcessor),
    Natural {
        matcher: OrbMatcher,
        cal: CameraCalibration,
        measurer: EpipolarMeasurer,
    },
}

/// Turns frames of a non-planar target into measurements against one desired image.
pub struct EpipolarFrames {
    source: Source,
}

fn bad(e: opencv::Error) -> NoMeasurement {
    NoMeasurement::BadFrame(e.to_string())
}

/// 8-bit gray of a BGR or gray image.
pub fn gray_of(image: &Mat) -> Result<Mat, NoMeasurement> {
    if image.empty() || image.depth() != opencv::core::CV_8U {
        return Err(NoMeasurement::BadFrame(
            "expected a non-empty 8-bit image".into(),
        ));
    }
    match image.channels() {
        1 => Ok(image.clone()),
        3 => {
            let mut g = Mat::default();
            imgproc::cvt_color(image, &mut g, imgproc::COLOR_BGR2GRAY, 0).map_err(bad)?;
            Ok(g)
        }
        c => Err(NoMeasurement::BadFrame(format!("{c} channels"))),
    }
}

impl EpipolarFrames {
    /// The marker path: the desired image's markers are detected once.
    pub fn markers(
        cal: CameraCalibration,
        desired: &Mat,
        cfg: EpipolarConfig,
    ) -> Result<Self, NoMeasurement> {
        let gray = gray_of(desired)?;
        Ok(Self {
            source: Source::Markers(MarkerFrameProcessor::new(cal, &gray, cfg)?),
        })
    }

    /// The natural path: the desired image's ORB features are extracted once; it
    /// must have at least [`MIN_NATURAL_MATCHES`].
    pub fn natural(
        cal: CameraCalibration,
        desired: &Mat,
        cfg: EpipolarConfig,
    ) -> Result<Self, NoMeasurement> {
        let gray = gray_of(desired)?;
        let matcher = OrbMatcher::new(&gray, ORB_FEATURES).map_err(bad)?;
        if matcher.desired_features() < MIN_NATURAL_MATCHES {
            return Err(NoMeasurement::NoTarget);
        }
        let measurer = EpipolarMeasurer::new(cal.k, cfg);
        Ok(Self {
            source: Source::Natural {
                matcher,
                cal,
                measurer,
            },
        })
    }

    /// Processes one frame (BGR or gray, 8-bit).
    pub fn process(&mut self, image: &Mat) -> Result<EpipolarFrame, NoMeasurement> {
        let gray = gray_of(image)?;
        match &mut self.source {
            Source::Markers(p) => {
                let m = p.process(&gray)?;
                Ok(EpipolarFrame {
                    epipolar: m.epipolar,
                    desired_px: m.desired_px,
                    current_px: m.current_px,
                })
            }
            Source::Natural {
                matcher,
                cal,
                measurer,
            } => {
                let (d, c) = matcher.matches(&gray).map_err(bad)?;
                if d.is_empty() {
                    return Err(NoMeasurement::NoTarget);
                }
                if d.len() < MIN_NATURAL_MATCHES {
                    return Err(NoMeasurement::TooFewMatches(d.len()));
                }
                let desired_px = undistort(&d, cal).map_err(bad)?;
                let current_px = undistort(&c, cal).map_err(bad)?;
                let epipolar = measurer.measure(&desired_px, &current_px)?;
                // Mismatched descriptors would bias D: it is formed on the inliers.
                let (desired_px, current_px) =
                    inliers_of(&desired_px, &current_px, &epipolar.inlier_mask);
                Ok(EpipolarFrame {
                    epipolar,
                    desired_px,
                    current_px,
                })
            }
        }
    }
}
