//! TOML configuration loading with errors that name the key.
//!
//! Every tunable of every process is a serde struct with `deny_unknown_fields` and documented
//! defaults. [`load`] reports a wrong type or an unknown key with its full path
//! (`process[2].restart.max_backoff_s`) through `serde_path_to_error`, and then runs the
//! config's own [`ValidateConfig`] checks, whose errors name their key too.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// A value that parsed but is not acceptable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct ConfigValueError {
    /// Full key path, e.g. `process[1].command`.
    pub key: String,
    /// What is wrong with it.
    pub message: String,
}

impl ConfigValueError {
    /// An error on `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self { key: key.into(), message: message.into() }
    }
}

/// Checks a parsed config beyond what its types say.
pub trait ValidateConfig {
    /// Returns the first unacceptable value, naming its key.
    fn validate(&self) -> Result<(), ConfigValueError>;
}

/// Loading a config file failed.
#[derive(Debug, thiserror::Error)]
pub enum ConfigLoadError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML, or a key has the wrong type or is unknown.
    #[error("config {path}: key `{key}`: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Full key path (`.` for the top level).
        key: String,
        /// The parser's message.
        message: String,
    },
    /// A value is out of bounds or inconsistent.
    #[error("config {path}: {source}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key and the problem.
        source: ConfigValueError,
    },
}

impl crate::process::ClassifyExit for ConfigLoadError {
    fn exit_class(&self) -> crate::process::ExitClass {
        // A config file that cannot be read is as much a configuration error as a bad key.
        crate::process::ExitClass::Config
    }
}

/// Parses `text` (from `path`, for messages) as `T` and validates it.
pub fn parse<T: DeserializeOwned + ValidateConfig>(text: &str, path: &Path) -> Result<T, ConfigLoadError> {
    let de = toml::Deserializer::new(text);
    let value: T = serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        // toml's message carries the line and a caret; keep just its last line of prose.
        let message = e.inner().message().trim().to_string();
        ConfigLoadError::Parse { path: path.to_path_buf(), key, message }
    })?;
    value.validate().map_err(|source| ConfigLoadError::Invalid { path: path.to_path_buf(), source })?;
    Ok(value)
}

/// Reads, parses and validates the TOML file at `path`.
pub fn load<T: DeserializeOwned + ValidateConfig>(path: &Path) -> Result<T, ConfigLoadError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigLoadError::Read { path: path.to_path_buf(), source })?;
    parse(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        rate_hz: f64,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Outer {
        inner: Vec<Inner>,
    }

    impl ValidateConfig for Outer {
        fn validate(&self) -> Result<(), ConfigValueError> {
            for (i, x) in self.inner.iter().enumerate() {
                if x.rate_hz <= 0.0 {
                    return Err(ConfigValueError::new(format!("inner[{i}].rate_hz"), "must be positive"));
                }
            }
            Ok(())
        }
    }

    fn parse_err(text: &str) -> String {
        parse::<Outer>(text, Path::new("x.toml")).unwrap_err().to_string()
    }

    #[test]
    fn a_wrong_type_names_the_key() {
        let e = parse_err("[[inner]]\nrate_hz = 1.0\n[[inner]]\nrate_hz = \"fast\"\n");
        assert!(e.starts_with("config x.toml: key `inner[1].rate_hz`: invalid type: string \"fast\", expected f64"), "{e}");
    }

    #[test]
    fn an_unknown_key_names_the_key() {
        let e = parse_err("[[inner]]\nrate_hz = 1.0\nrate = 2\n");
        assert!(e.contains("`inner[0]") && e.contains("unknown field `rate`"), "{e}");
    }

    #[test]
    fn a_bad_value_names_the_key() {
        let e = parse_err("[[inner]]\nrate_hz = -1.0\n");
        assert_eq!(e, "config x.toml: `inner[0].rate_hz`: must be positive");
    }
}
