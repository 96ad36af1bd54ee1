//! Perception's settings (`services/perception/perception.toml`): one section per stage, each
//! validated at load with an error that names the key.

use std::path::Path;

use serde::Deserialize;

use crate::cell_map::MapConfig;
use crate::filter::FilterConfig;
use crate::height_map::HeightMapConfig;
use crate::normals::NormalConfig;
use crate::segment::SegmentConfig;

/// A setting out of its range, or a config file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionConfigError {
    /// A number outside its range.
    #[error("{key}: {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The full key, `section.name`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// Settings that contradict each other.
    #[error("{key}: {why}")]
    Inconsistent {
        /// The full key at fault.
        key: &'static str,
        /// What is wrong.
        why: String,
    },
    /// A section's own check failed (its message names the key).
    #[error("{section}: {message}")]
    Section {
        /// The section.
        section: &'static str,
        /// Its error.
        message: String,
    },
    /// The file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this config.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (it names the key).
        message: String,
    },
}

/// `value` must be finite and within `[min, max]`.
pub fn check_range(key: &'static str, value: f64, min: f64, max: f64) -> Result<(), PerceptionConfigError> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(PerceptionConfigError::OutOfRange { key, value, min, max })
    }
}

/// Every stage's settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Range, mixed-point and self filtering of each sweep.
    pub filter: FilterConfig,
    /// The cell map sweeps are integrated into.
    pub map: MapConfig,
    /// Normals per cell.
    pub normals: NormalConfig,
    /// Region growing.
    pub segmentation: SegmentConfig,
    /// The foothold height map.
    pub height_map: HeightMapConfig,
}

impl PerceptionConfig {
    /// Checks every section.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        self.filter.validate()?;
        self.map.validate()?;
        self.normals.validate()?;
        self.segmentation.validate()?;
        self.height_map.validate()
    }

    /// Parses and validates TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, PerceptionConfigError> {
        let config: Self = toml::from_str(text).map_err(|e| PerceptionConfigError::Parse { path: source.to_string(), message: e.to_string() })?;
        config.validate()?;
        Ok(config)
    }

    /// Reads, parses and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, PerceptionConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| PerceptionConfigError::Read { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_validate_and_errors_name_the_key() {
        PerceptionConfig::default().validate().unwrap();
        let e = PerceptionConfig::from_toml_str("[map]\nresolution_m = -1.0\n", "t").unwrap_err();
        assert!(e.to_string().contains("map.resolution_m"), "{e}");
        let e = PerceptionConfig::from_toml_str("[normals]\nradius = 1\n", "t").unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }
}
