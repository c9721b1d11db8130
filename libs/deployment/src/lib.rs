//! The deployment file: one TOML per deployment (`configs/sim.toml` is the default),
//! with a section per process plus the sections they share.
//!
//! Each process reads the shared sections and its own, strictly (unknown keys are
//! errors); the supervisor reads the whole file strictly before starting anything, so
//! a bad file starts nothing. Every error names the file, the key and the reason.
#![warn(missing_docs)]

pub mod link;
pub mod load;
pub mod process;
pub mod process_file;
pub mod scene;

pub use link::{CrossingService, LinkConfig, LinkTls};
pub use load::{check_range, load, load_or_default, parse, ConfigError, InvalidKey, Validate};
pub use process::{announce_ready, init_logging, READY_LINE};
pub use process_file::{ProcessFile, Section};
pub use scene::{IceoryxConfig, InitialPose, SceneConfig};
