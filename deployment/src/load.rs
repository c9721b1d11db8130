//! Reading and checking a deployment file.

use serde::de::DeserializeOwned;
use std::path::Path;
use thiserror::Error;

/// Why a deployment file is unusable.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, or a value of the wrong type. The message names
    /// the key (its dotted path, where the value had one) and toml shows the line.
    #[error("{path}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// toml's message.
        message: String,
    },
    /// A value is well-formed but out of range.
    #[error("{path}: `{key}` {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// Dotted key, for example `camera.rate_hz`.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A range or consistency violation found after parsing: the key and the reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InvalidKey {
    /// Dotted key.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

impl InvalidKey {
    /// A violation of `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Checks a parsed file's ranges.
pub trait Validate {
    /// The first violation, if any.
    fn validate(&self) -> Result<(), InvalidKey>;
}

/// Parses `text` (named `path` in errors) and validates it.
pub fn parse<T: DeserializeOwned + Validate>(text: &str, path: &str) -> Result<T, ConfigError> {
    let syntax = |message: String| ConfigError::Syntax {
        path: path.to_string(),
        message,
    };
    let document = toml::Deserializer::parse(text).map_err(|e| syntax(e.to_string()))?;
    // serde_path_to_error keeps the dotted path of the value that failed: toml's own
    // message shows the line, but for a value of the wrong shape (a table where an
    // enum belongs) the line alone does not say which key it is.
    let value: T = serde_path_to_error::deserialize(document).map_err(|e| {
        let key = e.path().to_string();
        let inner = e.into_inner();
        syntax(if key.is_empty() || key == "." {
            inner.to_string()
        } else {
            format!("`{key}`: {inner}")
        })
    })?;
    value.validate().map_err(|e| ConfigError::Invalid {
        path: path.to_string(),
        key: e.key,
        reason: e.reason,
    })?;
    Ok(value)
}

/// Reads, parses and validates the file at `path`.
pub fn load<T: DeserializeOwned + Validate>(path: &Path) -> Result<T, ConfigError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: shown.clone(),
        source,
    })?;
    parse(&text, &shown)
}

/// Loads the file at `path`, or without one validates the built-in defaults: what a
/// process does with its `--config` option.
pub fn load_or_default<T: DeserializeOwned + Validate + Default>(
    path: Option<&Path>,
) -> Result<T, ConfigError> {
    match path {
        Some(p) => load(p),
        None => {
            let value = T::default();
            value.validate().map_err(|e| ConfigError::Invalid {
                path: "(built-in defaults)".into(),
                key: e.key,
                reason: e.reason,
            })?;
            Ok(value)
        }
    }
}

/// `Ok` if `value` is finite and in `[min, max]`, else the violation of `key`.
pub fn check_range(key: &str, value: f64, min: f64, max: f64) -> Result<(), InvalidKey> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(InvalidKey::new(
            key,
            format!("must be in [{min}, {max}], got {value}"),
        ))
    }
}
