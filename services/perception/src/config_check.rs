//! The errors a setting's check gives, and the range check every section uses (apart from
//! `config`, so that the stages' sections depend on it and `config` on them, with no cycle).

/// A setting out of its range, or settings that contradict each other.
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
}

/// `value` must be finite and within `[min, max]`.
pub fn check_range(key: &'static str, value: f64, min: f64, max: f64) -> Result<(), PerceptionConfigError> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(PerceptionConfigError::OutOfRange { key, value, min, max })
    }
}

