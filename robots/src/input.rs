//! Input checks shared by every algorithm entry point.
//!
//! Owns [`DynamicsInputError`]. All algorithms share one failure mode, a state vector or frame
//! index that does not fit the model, so they share this one enum instead of one identical enum
//! per algorithm (a deliberate exception to the one-enum-per-operation house rule).

use crate::data::Data;
use crate::model::Model;

/// A state vector or frame index passed to an algorithm does not fit the model.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DynamicsInputError {
    /// A vector argument has the wrong length.
    #[error("argument `{argument}` has length {got}, the model needs {expected}")]
    WrongLength {
        /// Argument name (`q`, `v`, `a`, `tau`, ...).
        argument: &'static str,
        /// Length the model needs.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The `Data` was created for a different model.
    #[error("data was created for another model ({bodies} bodies, frames or nv differ; this model has {expected_bodies} bodies): use Data::new(&model)")]
    DataForAnotherModel {
        /// Bodies the data was sized for.
        bodies: usize,
        /// Bodies of this model.
        expected_bodies: usize,
    },
    /// A frame index is out of range.
    #[error("frame index {frame} is out of range: the model has {count} frames")]
    UnknownFrame {
        /// Index given.
        frame: usize,
        /// Number of frames in the model.
        count: usize,
    },
    /// An output matrix has the wrong shape.
    #[error("output `{argument}` is {got_rows}x{got_cols}, expected {expected_rows}x{expected_cols}")]
    WrongShape {
        /// Argument name.
        argument: &'static str,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
        /// Rows given.
        got_rows: usize,
        /// Columns given.
        got_cols: usize,
    },
}

#[inline]
pub(crate) fn check_len(argument: &'static str, x: &[f64], expected: usize) -> Result<(), DynamicsInputError> {
    if x.len() == expected {
        Ok(())
    } else {
        Err(DynamicsInputError::WrongLength { argument, expected, got: x.len() })
    }
}

/// Checks `q` and that `data` was sized for this model (a `Data` of another model would make
/// the sweeps index out of bounds).
#[inline]
pub(crate) fn check_q(model: &Model, data: &Data, q: &[f64]) -> Result<(), DynamicsInputError> {
    check_data(model, data)?;
    check_len("q", q, model.nq)
}

#[inline]
fn check_data(model: &Model, data: &Data) -> Result<(), DynamicsInputError> {
    if data.v.len() != model.nbodies() || data.mass_matrix.nrows() != model.nv || data.world_X_frame.len() != model.frames.len() {
        return Err(DynamicsInputError::DataForAnotherModel {
            bodies: data.v.len(),
            expected_bodies: model.nbodies(),
        });
    }
    Ok(())
}

#[inline]
pub(crate) fn check_v(argument: &'static str, model: &Model, v: &[f64]) -> Result<(), DynamicsInputError> {
    check_len(argument, v, model.nv)
}

#[inline]
pub(crate) fn check_frame(model: &Model, data: &Data, frame: usize) -> Result<(), DynamicsInputError> {
    check_data(model, data)?;
    if frame < model.frames.len() {
        Ok(())
    } else {
        Err(DynamicsInputError::UnknownFrame { frame, count: model.frames.len() })
    }
}

/// Checks `data`, `q`, `v` and `a` at once (the common signature of second-order sweeps).
#[inline]
pub(crate) fn check_q_v_a(model: &Model, data: &Data, q: &[f64], v: &[f64], a: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    check_v("v", model, v)?;
    check_v("a", model, a)
}
