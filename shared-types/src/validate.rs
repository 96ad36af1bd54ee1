//! Sample validation: the checks every reader runs before it uses a sample.
//!
//! `validate()` never allocates, so the 1 kHz loop can call it on every sample; the error names
//! the type, the field and (for arrays) the element that was wrong.

use core::fmt;

/// What was wrong with one field of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Problem {
    /// The value is NaN or infinite.
    NotFinite {
        /// The offending value.
        value: f64,
    },
    /// The value lies outside its physical bounds.
    OutOfRange {
        /// The offending value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// A length field exceeds the fixed capacity of its array.
    LengthAboveCapacity {
        /// The length the sample claims.
        len: u64,
        /// The capacity of the array.
        capacity: u64,
    },
    /// An enumeration code that no variant has.
    UnknownCode {
        /// The offending code.
        value: u64,
    },
    /// A quaternion whose norm is not 1 (within 1e-3).
    NotUnitQuaternion {
        /// The norm found.
        norm: f64,
    },
    /// A text field that is not UTF-8 or not NUL-terminated within its capacity.
    BadText,
}

/// A sample failed validation: `{type}.{field}[{index}]` and what was wrong with it.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub struct SampleValidateError {
    /// Short type name, e.g. `JointCommand`.
    pub type_name: &'static str,
    /// Field name, e.g. `q_des`.
    pub field: &'static str,
    /// Element index for array fields.
    pub index: Option<usize>,
    /// What was wrong.
    pub problem: Problem,
}

impl fmt::Display for SampleValidateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.type_name, self.field)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        match self.problem {
            Problem::NotFinite { value } => write!(f, " is {value}, not a finite number"),
            Problem::OutOfRange { value, min, max } => {
                write!(f, " is {value}, outside [{min}, {max}]")
            }
            Problem::LengthAboveCapacity { len, capacity } => {
                write!(f, " length {len} exceeds the capacity {capacity}")
            }
            Problem::UnknownCode { value } => write!(f, " has unknown code {value}"),
            Problem::NotUnitQuaternion { norm } => {
                write!(f, " is not a unit quaternion (norm {norm})")
            }
            Problem::BadText => write!(f, " is not NUL-terminated UTF-8 text"),
        }
    }
}

/// A sample type that can check itself.
pub trait Validate {
    /// Checks every field: finite, within physical bounds, lengths within capacity.
    fn validate(&self) -> Result<(), SampleValidateError>;
}

/// Field checks for one type; the building block of every `validate()`.
#[derive(Clone, Copy)]
pub struct Check {
    type_name: &'static str,
}

impl Check {
    /// Checks fields of the type called `type_name`.
    pub const fn new(type_name: &'static str) -> Self {
        Self { type_name }
    }

    fn err(&self, field: &'static str, index: Option<usize>, problem: Problem) -> SampleValidateError {
        SampleValidateError { type_name: self.type_name, field, index, problem }
    }

    /// `value` must be finite.
    pub fn finite(&self, field: &'static str, value: f64) -> Result<(), SampleValidateError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, None, Problem::NotFinite { value }))
        }
    }

    /// Every element of `values` must be finite.
    pub fn all_finite(&self, field: &'static str, values: &[f64]) -> Result<(), SampleValidateError> {
        // Branch-free pass first (it vectorises); look for the culprit only when there is one.
        if values.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return Ok(());
        }
        let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        Err(self.err(field, Some(i), Problem::NotFinite { value: values[i] }))
    }

    /// Every element of `values` (single precision) must be finite.
    pub fn all_finite_f32(&self, field: &'static str, values: &[f32]) -> Result<(), SampleValidateError> {
        if values.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return Ok(());
        }
        let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        Err(self.err(field, Some(i), Problem::NotFinite { value: f64::from(values[i]) }))
    }

    /// `value` must be finite and within `[min, max]`.
    pub fn range(&self, field: &'static str, value: f64, min: f64, max: f64) -> Result<(), SampleValidateError> {
        self.finite(field, value)?;
        if value < min || value > max {
            return Err(self.err(field, None, Problem::OutOfRange { value, min, max }));
        }
        Ok(())
    }

    /// Every element of `values` must be finite and within `[min, max]`.
    pub fn all_in_range(&self, field: &'static str, values: &[f64], min: f64, max: f64) -> Result<(), SampleValidateError> {
        // NaN fails both comparisons and infinities fail one, so this pass also checks finiteness
        // (bounds are finite); it is branch-free and vectorises, the loop below runs on failure.
        if values.iter().fold(true, |ok, &v| ok & (v >= min) & (v <= max)) && min.is_finite() && max.is_finite() {
            return Ok(());
        }
        for (i, &value) in values.iter().enumerate() {
            if !value.is_finite() {
                return Err(self.err(field, Some(i), Problem::NotFinite { value }));
            }
            if value < min || value > max {
                return Err(self.err(field, Some(i), Problem::OutOfRange { value, min, max }));
            }
        }
        Ok(())
    }

    /// A length field must not exceed its array's capacity.
    pub fn len(&self, field: &'static str, len: u32, capacity: usize) -> Result<usize, SampleValidateError> {
        if len as usize > capacity {
            Err(self.err(field, None, Problem::LengthAboveCapacity { len: u64::from(len), capacity: capacity as u64 }))
        } else {
            Ok(len as usize)
        }
    }

    /// An enumeration code must be below `count` (codes are 0..count).
    pub fn code(&self, field: &'static str, index: Option<usize>, value: u8, count: u8) -> Result<(), SampleValidateError> {
        if value < count {
            Ok(())
        } else {
            Err(self.err(field, index, Problem::UnknownCode { value: u64::from(value) }))
        }
    }

    /// A quaternion stored x, y, z, w must be finite and of unit norm (within 1e-3).
    pub fn unit_quaternion(&self, field: &'static str, q_xyzw: &[f64; 4]) -> Result<(), SampleValidateError> {
        self.all_finite(field, q_xyzw)?;
        let norm = q_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-3 {
            return Err(self.err(field, None, Problem::NotUnitQuaternion { norm }));
        }
        Ok(())
    }

    /// A fixed-capacity text field must be NUL-terminated UTF-8.
    pub fn text(&self, field: &'static str, bytes: &[u8]) -> Result<(), SampleValidateError> {
        crate::text::as_str(bytes).map(|_| ()).ok_or(self.err(field, None, Problem::BadText))
    }
}
