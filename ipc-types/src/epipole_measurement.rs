//! Vision -> control.

use crate::header::MessageHeader;
use crate::wire::{WireBool, WireEnum};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Most features one measurement carries.
pub const MAX_FEATURES: usize = 64;

/// Whether a measurement is valid, and if not, why.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u32)]
pub enum MeasurementStatus {
    /// Valid: the fields flagged as present may be used.
    #[default]
    Valid,
    /// The target was not found in the frame.
    NoTarget,
    /// Too few features were matched to estimate the geometry.
    TooFewFeatures,
    /// Some features fell outside the image.
    FeaturesOutOfView,
    /// The point configuration is degenerate for the estimator.
    Degenerate,
    /// The frame was malformed (size, format, truncated).
    BadFrame,
    /// The estimation failed numerically.
    EstimationFailed,
    /// No camera frame arrived within vision's frame deadline (camera down).
    NoFrame,
    /// Measured, but its heading jumped by more than the robot can turn since the
    /// last believed frame: flagged rather than acted on (vision's
    /// `heading_continuity`).
    Inconsistent,
}

crate::wire_code!(
    MeasurementStatus,
    "vs::MeasurementStatus",
    [
        Valid,
        NoTarget,
        TooFewFeatures,
        FeaturesOutOfView,
        Degenerate,
        BadFrame,
        EstimationFailed,
        NoFrame,
        Inconsistent
    ]
);

/// The model a measurement came from (the paper's epipolar geometry, or the singular
/// cases of its Remark 1).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum MeasurementMethod {
    /// No model: the measurement is invalid.
    #[default]
    None,
    /// The planar-motion fundamental matrix (non-planar points with a baseline).
    Fundamental,
    /// A homography's decomposition (planar points).
    Homography,
    /// A pure rotation: no measurable baseline, no epipoles (Remark 1).
    PureRotation,
}

crate::wire_code!(
    MeasurementMethod,
    "vs::MeasurementMethod",
    [None, Fundamental, Homography, PureRotation]
);

impl MeasurementMethod {
    /// Every method, in wire order.
    pub const ALL: [Self; 4] = [
        Self::None,
        Self::Fundamental,
        Self::Homography,
        Self::PureRotation,
    ];

    /// The name used in summaries, recordings and plots.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Fundamental => "fundamental",
            Self::Homography => "homography",
            Self::PureRotation => "pure_rotation",
        }
    }
}

/// Features, epipoles and rotation estimated from one frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vs::EpipoleMeasurement")]
#[repr(C)]
pub struct EpipoleMeasurement {
    /// Sequence and stage stamps (capture and vision).
    pub header: MessageHeader,
    /// Validity; when not [`MeasurementStatus::Valid`], nothing else may be used.
    pub status: WireEnum<MeasurementStatus>,
    /// The model that produced the measurement; [`MeasurementMethod::None`] when it is
    /// not valid. Recordings from before this field read as `None`.
    #[serde(default)]
    pub method: WireEnum<MeasurementMethod>,
    /// Whether the epipolar geometry is defined (Remark 1: not at `y = 0` or
    /// `phi - theta = pi/2`); `e_au_m`, `e_du_m` and `desired_centre_behind` are
    /// meaningful only then.
    pub epipoles_defined: WireBool,
    /// Epipole in the current image, metres on the metric image plane.
    pub e_au_m: f64,
    /// Epipole in the desired image, metres.
    pub e_du_m: f64,
    /// Cheirality: the desired camera centre lies behind the current camera.
    pub desired_centre_behind: WireBool,
    /// Whether `rotation` and `heading_error_rad` are meaningful.
    pub rotation_defined: WireBool,
    /// Rotation from the desired to the current camera frame, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Heading error `theta - pi/2` from `rotation`, radians (Remark 1).
    pub heading_error_rad: f64,
    /// Whether the step-3 feature error is meaningful.
    pub feature_error_defined: WireBool,
    /// Step 3's `D`, m^2.
    pub d_m2: f64,
    /// `sum ||p_d||^2`, m^2.
    pub desired_norm_sq_m2: f64,
    /// Number of entries of `features_px` in use.
    pub feature_count: u32,
    /// Correspondences consistent with the estimate.
    pub inliers: u32,
    /// RMS residual of the estimate, pixels.
    pub residual_px: f64,
    /// Current feature pixels `[u, v]`, in the order of the desired image.
    #[serde(with = "serde_big_array::BigArray")]
    pub features_px: [[f32; 2]; MAX_FEATURES],
}

impl Default for EpipoleMeasurement {
    fn default() -> Self {
        Self {
            header: MessageHeader::default(),
            status: MeasurementStatus::Valid.into(),
            method: MeasurementMethod::None.into(),
            epipoles_defined: WireBool::FALSE,
            e_au_m: 0.0,
            e_du_m: 0.0,
            desired_centre_behind: WireBool::FALSE,
            rotation_defined: WireBool::FALSE,
            rotation: [[0.0; 3]; 3],
            heading_error_rad: 0.0,
            feature_error_defined: WireBool::FALSE,
            d_m2: 0.0,
            desired_norm_sq_m2: 0.0,
            feature_count: 0,
            inliers: 0,
            residual_px: 0.0,
            features_px: [[0.0; 2]; MAX_FEATURES],
        }
    }
}

impl EpipoleMeasurement {
    /// An invalid measurement with its reason.
    pub fn invalid(header: MessageHeader, status: MeasurementStatus) -> Self {
        Self {
            header,
            status: status.into(),
            ..Self::default()
        }
    }
}
