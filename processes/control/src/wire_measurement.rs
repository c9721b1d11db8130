//! A measurement on the wire ([`EpipoleMeasurement`], from vision) as the controller's
//! [`Measurement`]: the control process's one translation between iceoryx2's layout and
//! the laws' input, also used by `vservo replay`.

use vs_geometry::{Epipoles, FeatureError, PinholeCamera};
use vs_ipc_types::{EpipoleMeasurement, MeasurementStatus};
use vs_laws::measurement::{feature_u_range, image_u_range};
use vs_laws::Measurement;

/// The controller's view of a measurement on the wire; `None` if vision flagged
/// it invalid, or if a flag or the status is not a valid value (garbage in shared
/// memory): the control process then calls
/// [`Controller::on_invalid_measurement`](vs_laws::Controller::on_invalid_measurement).
pub fn measurement_from_wire(m: &EpipoleMeasurement) -> Option<Measurement> {
    if m.status.get() != Some(MeasurementStatus::Valid) {
        return None;
    }
    let epipoles_defined = m.epipoles_defined.get()?;
    let desired_centre_behind = m.desired_centre_behind.get()?;
    let rotation_defined = m.rotation_defined.get()?;
    let feature_error_defined = m.feature_error_defined.get()?;
    Some(Measurement {
        epipoles: epipoles_defined.then_some(Epipoles {
            e_au_m: m.e_au_m,
            e_du_m: m.e_du_m,
            desired_centre_behind,
        }),
        heading_error_rad: rotation_defined.then_some(m.heading_error_rad),
        features: feature_error_defined.then_some(FeatureError {
            d_m2: m.d_m2,
            desired_norm_sq_m2: m.desired_norm_sq_m2,
        }),
        // Pixels become metric coordinates with the camera:
        // [`measurement_from_wire_in_view`].
        feature_u_range_m: None,
        image_u_range_m: None,
    })
}

/// Whether vision flagged `m` as inconsistent with the frames before it (its heading
/// jumped faster than the robot turns): control neither acts on it nor counts it as a
/// lost target, so the last good measurement ages on and control holds at its
/// staleness limit if no good frame follows. The control process and `vservo replay`
/// both skip these.
pub fn is_flagged(m: &EpipoleMeasurement) -> bool {
    m.status == MeasurementStatus::Inconsistent
}

/// [`measurement_from_wire`], with the features' and the image's horizontal
/// extents from the current feature pixels and `camera` (the scene's camera, whose
/// `K` vision measures in). What the control process and `vservo replay` use.
pub fn measurement_from_wire_in_view(
    m: &EpipoleMeasurement,
    camera: &PinholeCamera,
) -> Option<Measurement> {
    let mut out = measurement_from_wire(m)?;
    let count = (m.feature_count as usize).min(m.features_px.len());
    out.feature_u_range_m = feature_u_range(
        camera,
        m.features_px[..count]
            .iter()
            .map(|p| f64::from(p[0]))
            .filter(|u| u.is_finite()),
    );
    out.image_u_range_m = Some(image_u_range(camera));
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_ipc_types::{WireBool, WireEnum};

    /// Garbage in shared memory (a `bool` byte that is neither 0 nor 1, a status code that
    /// names no status) makes the measurement invalid, never undefined behaviour.
    #[test]
    fn a_measurement_with_an_invalid_flag_or_status_is_not_a_measurement() {
        let good = EpipoleMeasurement {
            epipoles_defined: true.into(),
            rotation_defined: true.into(),
            ..Default::default()
        };
        assert!(measurement_from_wire(&good).is_some());
        for bad in [
            EpipoleMeasurement {
                epipoles_defined: WireBool::from_raw(2),
                ..good
            },
            EpipoleMeasurement {
                desired_centre_behind: WireBool::from_raw(255),
                ..good
            },
            EpipoleMeasurement {
                feature_error_defined: WireBool::from_raw(7),
                ..good
            },
            EpipoleMeasurement {
                status: WireEnum::<MeasurementStatus>::from_raw(99),
                ..good
            },
        ] {
            assert!(measurement_from_wire(&bad).is_none(), "{bad:?}");
        }
    }
}
