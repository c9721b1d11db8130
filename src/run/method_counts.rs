//! Measurements counted by the model that produced them
//! ([`vs_ipc_types::MeasurementMethod`]): over the whole run, and over step 2 alone,
//! where the paper's scheme needs the epipoles (eqs. 23-30) and so the fundamental
//! matrix on a non-planar target.

use serde::Serialize;
use std::collections::BTreeMap;
use vs_ipc_types::{EpipoleMeasurement, MeasurementMethod, MeasurementStatus};

/// Counts per method name (`fundamental`, `homography`, `pure_rotation`, `none`);
/// every name is present, zero or not.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct MethodCounts(BTreeMap<&'static str, u64>);

impl Default for MethodCounts {
    fn default() -> Self {
        Self(
            MeasurementMethod::ALL
                .iter()
                .map(|m| (m.name(), 0))
                .collect(),
        )
    }
}

impl MethodCounts {
    /// Counts `m`: its method, or `none` when it is invalid or its method code is not
    /// one (a reader never trusts a model it cannot name).
    pub fn count(&mut self, m: &EpipoleMeasurement) {
        let method = match (m.status.get(), m.method.get()) {
            (Some(MeasurementStatus::Valid), Some(method)) => method,
            _ => MeasurementMethod::None,
        };
        *self.0.entry(method.name()).or_default() += 1;
    }

    /// The count of `method`.
    #[cfg(test)]
    pub fn get(&self, method: MeasurementMethod) -> u64 {
        self.0.get(method.name()).copied().unwrap_or(0)
    }

    /// All measurements counted.
    #[cfg(test)]
    pub fn total(&self) -> u64 {
        self.0.values().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_ipc_types::MessageHeader;

    #[test]
    fn invalid_measurements_count_as_none_whatever_their_method_says() {
        let mut counts = MethodCounts::default();
        let mut m = EpipoleMeasurement {
            method: MeasurementMethod::Fundamental.into(),
            ..EpipoleMeasurement::default()
        };
        counts.count(&m);
        m.status = MeasurementStatus::NoTarget.into();
        counts.count(&m);
        counts.count(&EpipoleMeasurement::invalid(
            MessageHeader::new(1),
            MeasurementStatus::Degenerate,
        ));
        assert_eq!(counts.get(MeasurementMethod::Fundamental), 1);
        assert_eq!(counts.get(MeasurementMethod::None), 2);
        assert_eq!(counts.total(), 3);
        let json = serde_json::to_value(&counts).unwrap();
        assert_eq!(json["pure_rotation"], 0);
        assert_eq!(json["homography"], 0);
    }
}
