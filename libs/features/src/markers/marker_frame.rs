//! The per-frame API for the non-planar marker target: one image in; the epipoles,
//! rotation and matched corners from the fundamental-matrix path
//! ([`vs_estimators::epipolar_measurement`]), or a typed reason.
//!
//! The desired image is detected once. Each frame's markers are matched to it by id
//! and corner index, so markers may leave the view; at least two must stay (eight
//! corners, the fewest the estimators take).

use crate::markers::detection::{correspondences, detect};
use nalgebra::Point2;
use opencv::core::Mat;
use opencv::prelude::*;
use std::collections::HashMap;
use vs_estimators::epipolar_measurement::{EpipolarConfig, EpipolarMeasurement, EpipolarMeasurer};
use vs_estimators::no_measurement::NoMeasurement;
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::distortion::undistort;

/// Markers a frame must share with the desired image.
pub const MIN_COMMON_MARKERS: usize = 2;

/// One frame's measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerMeasurement {
    /// The two-view measurement.
    pub epipolar: EpipolarMeasurement,
    /// Ids of the markers seen in both images, increasing.
    pub common_ids: Vec<i32>,
    /// Their undistorted corners in the desired image, pixels, four per id.
    pub desired_px: Vec<Point2<f64>>,
    /// The same corners in this frame.
    pub current_px: Vec<Point2<f64>>,
}

/// Turns frames into measurements against a fixed desired image.
pub struct MarkerFrameProcessor {
    cal: CameraCalibration,
    desired: HashMap<i32, [Point2<f64>; 4]>,
    measurer: EpipolarMeasurer,
}

impl MarkerFrameProcessor {
    /// Detects the desired image's markers once; at least [`MIN_COMMON_MARKERS`] must
    /// be found.
    pub fn new(
        cal: CameraCalibration,
        desired_image: &Mat,
        cfg: EpipolarConfig,
    ) -> Result<Self, NoMeasurement> {
        let desired = undistorted_markers(desired_image, &cal)?;
        if desired.len() < MIN_COMMON_MARKERS {
            return Err(NoMeasurement::NoTarget);
        }
        let measurer = EpipolarMeasurer::new(cal.k, cfg);
        Ok(Self {
            cal,
            desired,
            measurer,
        })
    }

    /// Markers found in the desired image.
    pub fn desired_markers(&self) -> usize {
        self.desired.len()
    }

    /// Processes one frame (BGR or gray, 8-bit).
    pub fn process(&mut self, image: &Mat) -> Result<MarkerMeasurement, NoMeasurement> {
        let current = undistorted_markers(image, &self.cal)?;
        let (desired_px, current_px, common_ids) = correspondences(&self.desired, &current);
        if common_ids.is_empty() {
            return Err(NoMeasurement::NoTarget);
        }
        if common_ids.len() < MIN_COMMON_MARKERS {
            return Err(NoMeasurement::TooFewMatches(desired_px.len()));
        }
        let epipolar = self.measurer.measure(&desired_px, &current_px)?;
        Ok(MarkerMeasurement {
            epipolar,
            common_ids,
            desired_px,
            current_px,
        })
    }
}

/// The markers of `image`, corners undistorted with `cal`.
fn undistorted_markers(
    image: &Mat,
    cal: &CameraCalibration,
) -> Result<HashMap<i32, [Point2<f64>; 4]>, NoMeasurement> {
    let bad = |e: opencv::Error| NoMeasurement::BadFrame(e.to_string());
    if image.empty() || image.depth() != opencv::core::CV_8U {
        return Err(NoMeasurement::BadFrame(
            "expected a non-empty 8-bit image".into(),
        ));
    }
    let raw = detect(image).map_err(bad)?;
    let mut out = HashMap::with_capacity(raw.len());
    for (id, corners) in raw {
        let u = undistort(&corners, cal).map_err(bad)?;
        if u.len() == 4 && u.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
            out.insert(id, [u[0], u[1], u[2], u[3]]);
        }
    }
    Ok(out)
}
