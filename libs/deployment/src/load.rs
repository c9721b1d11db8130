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
///
/// A file may begin with `extends = "OTHER.toml"` (relative to its own folder): it is
/// then that file with this one's keys laid over it, table by table (a two-host
/// deployment is the one-host file plus its `[link]` and `[supervisor] processes`).
pub fn load<T: DeserializeOwned + Validate>(path: &Path) -> Result<T, ConfigError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: shown.clone(),
        source,
    })?;
    if !text.lines().any(|l| l.trim_start().starts_with("extends")) {
        return parse(&text, &shown);
    }
    let merged = extended_table(path, &text, 0)?;
    let text = toml::to_string(&merged).map_err(|e| ConfigError::Syntax {
        path: shown.clone(),
        message: e.to_string(),
    })?;
    parse(&text, &shown)
}

/// Files a chain of `extends` may hold.
const MAX_EXTENDS_DEPTH: usize = 4;

/// The table of `text` (the file at `path`) laid over the file it extends, if any.
fn extended_table(path: &Path, text: &str, depth: usize) -> Result<toml::Table, ConfigError> {
    let shown = path.display().to_string();
    let syntax = |message: String| ConfigError::Syntax {
        path: shown.clone(),
        message,
    };
    let mut table: toml::Table = toml::from_str(text).map_err(|e| syntax(e.to_string()))?;
    let Some(base) = table.remove("extends") else {
        return Ok(table);
    };
    let base = base
        .as_str()
        .ok_or_else(|| syntax("`extends`: a file name, as a string".into()))?;
    if depth >= MAX_EXTENDS_DEPTH {
        return Err(syntax(format!(
            "`extends`: more than {MAX_EXTENDS_DEPTH} files deep (a cycle?)"
        )));
    }
    let base_path = path.parent().unwrap_or(Path::new(".")).join(base);
    let base_text = std::fs::read_to_string(&base_path).map_err(|source| ConfigError::Read {
        path: format!("{} (extended by {shown})", base_path.display()),
        source,
    })?;
    let mut merged = extended_table(&base_path, &base_text, depth + 1)?;
    lay_over(&mut merged, table);
    Ok(merged)
}

/// `top`'s keys over `base`'s: tables merge key by key, anything else replaces.
fn lay_over(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => lay_over(b, t),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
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

#[cfg(test)]
mod extends_tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct File {
        a: Section,
        b: Option<Section>,
    }
    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Section {
        x: i64,
        y: Option<Vec<String>>,
    }
    impl Validate for File {
        fn validate(&self) -> Result<(), InvalidKey> {
            Ok(())
        }
    }

    #[test]
    fn a_file_extends_another_table_by_table() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("base.toml"), "[a]\nx = 1\ny = [\"p\"]\n").unwrap();
        let top = dir.path().join("top.toml");
        std::fs::write(&top, "extends = \"base.toml\"\n[a]\nx = 2\n[b]\nx = 3\n").unwrap();
        let f: File = load(&top).unwrap();
        assert_eq!(
            f.a,
            Section {
                x: 2,
                y: Some(vec!["p".into()])
            }
        );
        assert_eq!(f.b, Some(Section { x: 3, y: None }));
    }

    #[test]
    fn a_missing_base_or_a_cycle_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let top = dir.path().join("top.toml");
        std::fs::write(&top, "extends = \"gone.toml\"\n[a]\nx = 2\n").unwrap();
        let e = load::<File>(&top).unwrap_err().to_string();
        assert!(e.contains("gone.toml") && e.contains("extended by"), "{e}");
        std::fs::write(&top, "extends = \"top.toml\"\n[a]\nx = 2\n").unwrap();
        let e = load::<File>(&top).unwrap_err().to_string();
        assert!(e.contains("a cycle"), "{e}");
    }
}
