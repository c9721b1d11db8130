//! `[supervisor] processes`: which of the pipeline's processes run on this host. One
//! host runs all four by default; a pipeline split across two hosts runs camera,
//! vision and the link on one, and drive, control and the link on the other.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Every process the supervisor can start, in the order it starts them (control last,
/// the link before the processes whose services cross it, the simulated ROS 2 robot
/// first: it stands for the hardware).
pub const START_ORDER: [&str; 6] = ["ros2-robot", "drive", "link", "camera", "vision", "control"];

/// The processes of this host: a set of [`START_ORDER`]'s names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessSet {
    runs: [bool; START_ORDER.len()],
}

impl Default for ProcessSet {
    /// The four processes of one host: drive, camera, vision, control.
    fn default() -> Self {
        Self::of(&["drive", "camera", "vision", "control"]).expect("known names")
    }
}

impl ProcessSet {
    /// The set of `names`; the first unknown name is the error.
    pub fn of(names: &[&str]) -> Result<Self, String> {
        let mut runs = [false; START_ORDER.len()];
        for n in names {
            let i = START_ORDER
                .iter()
                .position(|k| k == n)
                .ok_or_else(|| format!("unknown process {n:?}: one of {START_ORDER:?}"))?;
            if runs[i] {
                return Err(format!("{n:?} is listed twice"));
            }
            runs[i] = true;
        }
        Ok(Self { runs })
    }

    /// Whether `name` runs on this host.
    pub fn runs(&self, name: &str) -> bool {
        START_ORDER
            .iter()
            .position(|k| *k == name)
            .is_some_and(|i| self.runs[i])
    }

    /// The names, in [`START_ORDER`].
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        START_ORDER
            .iter()
            .zip(self.runs)
            .filter_map(|(n, r)| r.then_some(*n))
    }
}

impl Serialize for ProcessSet {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.names())
    }
}

impl<'de> Deserialize<'de> for ProcessSet {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let names = Vec::<String>::deserialize(d)?;
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        if refs.is_empty() {
            return Err(serde::de::Error::custom("no process to run"));
        }
        Self::of(&refs).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_lists_its_processes_in_start_order() {
        let s = ProcessSet::of(&["control", "link", "drive"]).unwrap();
        assert_eq!(s.names().collect::<Vec<_>>(), ["drive", "link", "control"]);
        assert!(s.runs("link") && !s.runs("camera"));
        assert_eq!(
            ProcessSet::default().names().collect::<Vec<_>>(),
            ["drive", "camera", "vision", "control"]
        );
        assert!(ProcessSet::of(&["drive", "drive"]).is_err());
        assert!(ProcessSet::of(&["motor"])
            .unwrap_err()
            .contains("unknown process"));
    }
}
