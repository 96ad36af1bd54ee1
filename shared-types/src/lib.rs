//! # shared-types: the contract between Cairn's processes
//!
//! Every payload that crosses shared memory is defined here, as a `#[repr(C)]` struct of fixed
//! capacity (arrays with a length field; no pointers, no heap), deriving iceoryx2's
//! `ZeroCopySend` with a versioned `#[type_name]`, and bytemuck's `Pod` (which proves at compile
//! time that a type has no padding, so its bytes can be recorded bit-exact). Every sample starts
//! with a [`Header`] (monotonic stamp, sequence number, writer id) and has a
//! [`validate()`](Validate::validate) that names the field it rejects.
//!
//! Channel names live only in [`channels`]. Conventions: SI units, with the unit and the frame in
//! each field name (`foot_pos_world_m`); world frame z-up; quaternions stored x, y, z, w.
//!
//! This crate owns layouts and validation only: it opens no shared memory.
#![warn(missing_docs)]

pub mod channels;
mod header;
pub mod schema;
pub mod text;
pub mod types;
mod validate;

pub use channels::{Channel, ChannelSpec};
pub use header::{Header, Sample};
pub use types::*;
pub use validate::{Check, Problem, SampleValidateError, Validate};

/// Calls a generic function for a sample type known only by its iceoryx2 type name, as found
/// in a discovered service (recorder, `cairn echo`, supervisor).
pub trait SampleVisitor {
    /// What the visit returns.
    type Output;
    /// Called with the concrete type.
    fn visit<T: Sample>(self) -> Self::Output;
}

macro_rules! all_sample_types {
    ($m:ident) => {
        $m!(JointState, JointCommand, Imu, CanFrameBatch, EthercatPdoBatch, PointCloud, PlanarRegions, HeightMap,
            PerceptionStatus,
            FootstepPlan, VelocityCommand, GoalPose, OperatorMode, EstimatorState, ControllerStatus, GroundTruth,
            SupervisorHealth, EStop, SupervisorRequest, SupervisorReply, RecorderStats, Pulse)
    };
}

/// Dispatches `visitor` on the sample type named `type_name`; `None` for a type this build does
/// not know.
pub fn visit_type<V: SampleVisitor>(type_name: &str, visitor: V) -> Option<V::Output> {
    macro_rules! dispatch {
        ($($t:ident),*) => {
            $(if type_name == <$t as Sample>::TYPE_NAME { return Some(visitor.visit::<$t>()); })*
        };
    }
    all_sample_types!(dispatch);
    None
}

/// The iceoryx2 type names of every sample type.
pub fn all_type_names() -> Vec<&'static str> {
    macro_rules! names {
        ($($t:ident),*) => { vec![$(<$t as Sample>::TYPE_NAME),*] };
    }
    all_sample_types!(names)
}

/// The layout of the sample type named `type_name`.
pub fn describe_type(type_name: &str) -> Option<schema::TypeDesc> {
    struct D;
    impl SampleVisitor for D {
        type Output = schema::TypeDesc;
        fn visit<T: Sample>(self) -> schema::TypeDesc {
            T::describe()
        }
    }
    visit_type(type_name, D)
}
