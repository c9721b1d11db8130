//! From a per-frame result to the message the controller receives.

use vs_estimators::epipolar_measurement::EpipolarModel;
use vs_estimators::no_measurement::NoMeasurement;
use vs_features::board::frame_processor::FrameMeasurement;
use vs_features::epipolar_frame::EpipolarFrame;
use vs_geometry::PinholeCamera;
use vs_geometry::{FeatureError, FeatureNorm};
use vs_ipc_types::{
    EpipoleMeasurement, MeasurementMethod, MeasurementStatus, MessageHeader, MAX_FEATURES,
};

/// The wire status of a reason for no measurement.
pub fn status_of(reason: &NoMeasurement) -> MeasurementStatus {
    match reason {
        NoMeasurement::BadFrame(_) => MeasurementStatus::BadFrame,
        NoMeasurement::NoTarget => MeasurementStatus::NoTarget,
        NoMeasurement::TooFewMatches(_) => MeasurementStatus::TooFewFeatures,
        NoMeasurement::Degenerate(_) => MeasurementStatus::Degenerate,
    }
}

/// What every measurement message carries, whichever path produced it.
struct Geometry<'a> {
    method: MeasurementMethod,
    /// `(e_au, e_du, desired_centre_behind)` when both epipoles are defined.
    epipoles: Option<(f64, f64, bool)>,
    rotation: [[f64; 3]; 3],
    heading_error_rad: f64,
    /// Current and desired feature pixels, in the same order.
    current_px: &'a [[f64; 2]],
    desired_px: &'a [[f64; 2]],
    inliers: usize,
    rms_px: f64,
}

/// The message of `g`: `D` from the current and desired pixels in `camera`'s metric
/// units, formed as `norm` says, and the first [`MAX_FEATURES`] current pixels.
fn message(
    header: MessageHeader,
    g: &Geometry,
    camera: &PinholeCamera,
    norm: FeatureNorm,
) -> EpipoleMeasurement {
    let metric = |pts: &[[f64; 2]]| {
        pts.iter()
            .map(|p| camera.px_to_metric(&nalgebra::Point2::new(p[0], p[1])))
            .map(|q| [q.x, q.y])
            .collect::<Vec<_>>()
    };
    let features = FeatureError::from_points(&metric(g.current_px), &metric(g.desired_px), norm);
    let mut out = EpipoleMeasurement {
        header,
        status: MeasurementStatus::Valid.into(),
        method: g.method.into(),
        ..EpipoleMeasurement::default()
    };
    if let Some((e_au, e_du, behind)) = g.epipoles {
        (
            out.epipoles_defined,
            out.e_au_m,
            out.e_du_m,
            out.desired_centre_behind,
        ) = (true.into(), e_au, e_du, behind.into());
    }
    (out.rotation_defined, out.rotation, out.heading_error_rad) =
        (true.into(), g.rotation, g.heading_error_rad);
    if let Some(f) = features {
        (out.feature_error_defined, out.d_m2, out.desired_norm_sq_m2) =
            (true.into(), f.d_m2, f.desired_norm_sq_m2);
    }
    out.feature_count = g.current_px.len().min(MAX_FEATURES) as u32;
    for (slot, p) in out.features_px.iter_mut().zip(g.current_px) {
        *slot = [p[0] as f32, p[1] as f32];
    }
    out.inliers = g.inliers as u32;
    out.residual_px = g.rms_px;
    out
}

/// The message for one frame's measurement: epipoles, rotation, `D` (from the current
/// and desired corner pixels, in `camera`'s metric units, formed as `norm` says) and
/// the first [`MAX_FEATURES`] corners.
pub fn to_wire(
    header: MessageHeader,
    m: &FrameMeasurement,
    desired_px: &[[f64; 2]],
    camera: &PinholeCamera,
    norm: FeatureNorm,
) -> EpipoleMeasurement {
    let g = Geometry {
        method: if m.pure_rotation {
            MeasurementMethod::PureRotation
        } else {
            MeasurementMethod::Homography
        },
        epipoles: m
            .e_au_m
            .zip(m.e_du_m)
            .map(|(a, d)| (a, d, m.desired_centre_behind)),
        rotation: m.rotation,
        heading_error_rad: m.heading_error_rad,
        current_px: &m.corners_px,
        desired_px,
        inliers: m.inliers,
        rms_px: m.rms_px,
    };
    message(header, &g, camera, norm)
}

/// The wire method of a model of the fundamental-matrix path.
pub fn method_of(model: EpipolarModel) -> MeasurementMethod {
    match model {
        EpipolarModel::Fundamental => MeasurementMethod::Fundamental,
        EpipolarModel::Homography => MeasurementMethod::Homography,
        EpipolarModel::PureRotation => MeasurementMethod::PureRotation,
    }
}

/// The message for one frame of a non-planar target: the model's epipoles and
/// rotation; `D` (eq. 32) over the correspondences of this frame, both sums over the
/// same points, so that it stays defined as features enter and leave the view; the
/// first [`MAX_FEATURES`] current points.
pub fn epipolar_to_wire(
    header: MessageHeader,
    m: &EpipolarFrame,
    camera: &PinholeCamera,
    norm: FeatureNorm,
) -> EpipoleMeasurement {
    let arrays = |pts: &[nalgebra::Point2<f64>]| pts.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
    let (current_px, desired_px) = (arrays(&m.current_px), arrays(&m.desired_px));
    let e = &m.epipolar;
    let g = Geometry {
        method: method_of(e.model),
        epipoles: e
            .e_au_m
            .zip(e.e_du_m)
            .map(|(a, d)| (a, d, e.desired_centre_behind)),
        rotation: vs_estimators::pose_error::rotation_rows(&e.rotation),
        heading_error_rad: e.heading_error_rad,
        current_px: &current_px,
        desired_px: &desired_px,
        inliers: e.inliers,
        rms_px: e.rms_px,
    };
    message(header, &g, camera, norm)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measurement(corners: Vec<[f64; 2]>) -> FrameMeasurement {
        FrameMeasurement {
            corners_px: corners,
            e_au_m: Some(0.01),
            e_du_m: None,
            desired_centre_behind: true,
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            heading_error_rad: 0.0,
            inliers: 4,
            rms_px: 0.1,
            tracked: false,
            rotation_only_rms_px: 3.0,
            pure_rotation: false,
        }
    }

    #[test]
    fn an_undefined_epipole_is_flagged_and_d_is_in_metric_units() {
        let cam = PinholeCamera::wide_120();
        let desired = [
            [300.0, 200.0],
            [340.0, 200.0],
            [340.0, 280.0],
            [300.0, 280.0],
        ];
        // The same square twice as large: D = 3 * desired spread.
        let current = vec![
            [280.0, 160.0],
            [360.0, 160.0],
            [360.0, 320.0],
            [280.0, 320.0],
        ];
        let w = to_wire(
            MessageHeader::new(3),
            &measurement(current),
            &desired,
            &cam,
            FeatureNorm::Centred,
        );
        assert!(w.epipoles_defined == false, "e_du is undefined");
        assert!(w.feature_error_defined.is_true() && w.rotation_defined.is_true());
        assert!((w.d_m2 - 3.0 * w.desired_norm_sq_m2).abs() < 1e-12 * w.desired_norm_sq_m2);
        assert_eq!(
            (w.feature_count, w.features_px[1], w.header.sequence),
            (4, [360.0, 160.0], 3)
        );
    }
}
