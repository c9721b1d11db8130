//! One shape for every process's view of the deployment file: the sections that every
//! process reads (`[iceoryx]`, `[scene]`) and the process's own, named by its
//! [`Section::KEY`]. Each process crate declares its section in its `src/config.rs` and
//! names the file type `ProcessFile<ItsConfig>`.

use crate::load::{InvalidKey, Validate};
use crate::scene::{IceoryxConfig, SceneConfig};
use serde::de::{DeserializeOwned, IgnoredAny, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::marker::PhantomData;

/// A process's own section of the deployment file.
pub trait Section: DeserializeOwned + Default {
    /// The section's table: `camera`, `vision`, `control` or `drive`.
    const KEY: &'static str;
    /// Checks the section's values, in the scene the process runs in; the error names
    /// the key.
    fn validate_in(&self, scene: &SceneConfig) -> Result<(), InvalidKey>;
}

/// One process's view of the deployment file. The other processes' sections are
/// skipped here: the supervisor reads the whole file strictly before it starts
/// anything, so a key that no process knows is still an error.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProcessFile<S> {
    /// `[iceoryx]`.
    pub iceoryx: IceoryxConfig,
    /// `[scene]`: the camera, the target, and the simulated robot's initial pose.
    pub scene: SceneConfig,
    /// The process's own section, `[S::KEY]`.
    pub section: S,
}

impl<S: Section> Validate for ProcessFile<S> {
    fn validate(&self) -> Result<(), InvalidKey> {
        self.scene.validate()?;
        self.section.validate_in(&self.scene)
    }
}

impl<'de, S: Section> Deserialize<'de> for ProcessFile<S> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct FileVisitor<S>(PhantomData<S>);
        impl<'de, S: Section> Visitor<'de> for FileVisitor<S> {
            type Value = ProcessFile<S>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(
                    f,
                    "a deployment file with [iceoryx], [scene] and [{}]",
                    S::KEY
                )
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut file = ProcessFile::<S>::default();
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "iceoryx" => file.iceoryx = map.next_value()?,
                        "scene" => file.scene = map.next_value()?,
                        k if k == S::KEY => file.section = map.next_value()?,
                        _ => {
                            map.next_value::<IgnoredAny>()?;
                        }
                    }
                }
                Ok(file)
            }
        }
        deserializer.deserialize_map(FileVisitor(PhantomData))
    }
}
