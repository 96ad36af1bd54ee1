//! Why building or solving the whole-body QP failed.

use cairn_robots::DynamicsInputError;

use super::status::QpStatus;
use crate::privileged_configuration::NullSpaceProjectError;

/// Why [`InverseDynamicsQp::new`](super::InverseDynamicsQp::new) refused to build a solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseDynamicsQpCreateError {
    /// The model's root joint is not a free flyer.
    #[error("the whole-body QP needs a floating-base model (free-flyer root joint)")]
    NotFloatingBase,
    /// A foot frame index is out of range.
    #[error("foot frame {frame} is out of range: the model has {count} frames")]
    UnknownFootFrame {
        /// Index given.
        frame: usize,
        /// Frames of the model.
        count: usize,
    },
    /// A configuration value is out of its range.
    #[error("inverse_dynamics_qp config `{key}`: {message}")]
    BadConfig {
        /// Key name.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// Why [`InverseDynamicsQp::solve`](super::InverseDynamicsQp::solve) produced no usable
/// solution. The output keeps the previous solution except for `status` and `iterations`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseDynamicsQpSolveError {
    /// `q`, `v` or the data do not fit the model.
    #[error(transparent)]
    Dynamics(#[from] DynamicsInputError),
    /// An input slice has the wrong length.
    #[error("input `{argument}` has length {got}, expected {expected}")]
    WrongLength {
        /// Argument name.
        argument: &'static str,
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An input holds a NaN or infinity.
    #[error("input `{argument}` is not finite")]
    NotFinite {
        /// Argument name.
        argument: &'static str,
    },
    /// A foot in contact has a zero or non-finite contact normal.
    #[error("foot {foot} is in contact but its contact normal is zero or not finite")]
    BadContactNormal {
        /// Foot index.
        foot: usize,
    },
    /// The floating-base inertia is not positive definite (a broken model).
    #[error("the floating-base block of the mass matrix is not positive definite")]
    SingularBaseInertia,
    /// The null-space projector failed.
    #[error(transparent)]
    NullSpace(#[from] NullSpaceProjectError),
    /// Clarabel refused the problem data.
    #[error("clarabel refused the problem: {message}")]
    SolverSetup {
        /// Clarabel's message.
        message: String,
    },
    /// Clarabel ran but returned no usable solution.
    #[error("the QP was not solved: {status:?}")]
    NotSolved {
        /// Clarabel's outcome.
        status: QpStatus,
    },
}

