//! The header every sample starts with, and the [`Sample`] trait that ties a type to its name,
//! layout and validation.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::schema::Describe;
use crate::validate::Validate;

/// Stamped by the writer on every sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/Header/v1")]
pub struct Header {
    /// `CLOCK_MONOTONIC` time at which the sample was written, ns.
    pub stamp_ns: u64,
    /// Per-writer sequence number, starting at 1 and incremented for every sample: a jump is a
    /// lost sample, a restart shows as a new `writer_id`.
    pub seq: u64,
    /// Identifies the process instance that wrote the sample (pid and start time hashed).
    pub writer_id: u64,
}
crate::describe_struct!(Header { stamp_ns, seq, writer_id });

/// A sample type that can cross shared memory between Cairn processes.
///
/// All-zero bytes are a valid value of every sample (`Zeroable`), which is how publishers
/// initialise loans in place without building large samples on the stack.
pub trait Sample: Pod + ZeroCopySend + Describe + Validate + core::fmt::Debug + Send + Sync + 'static {
    /// The iceoryx2 type name, versioned: `cairn/JointState/v1`. Equal to the `#[type_name]`
    /// given to `ZeroCopySend` (a test checks every type).
    const TYPE_NAME: &'static str;
    /// The header of this sample.
    fn header(&self) -> &Header;
    /// The header, for the writer to stamp.
    fn header_mut(&mut self) -> &mut Header;
}

/// Implements [`Sample`] for a type whose first field is `header: Header`.
#[macro_export]
macro_rules! impl_sample {
    ($ty:ident, $name:literal) => {
        impl $crate::Sample for $ty {
            const TYPE_NAME: &'static str = $name;
            fn header(&self) -> &$crate::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::Header {
                &mut self.header
            }
        }
    };
}

/// Defines a `#[repr(u8)]` enumeration stored as a `u8` code in samples, with conversion from the
/// code and the variant count used by validation.
#[macro_export]
macro_rules! code_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $var:ident = $code:literal),* $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
        #[serde(rename_all = "snake_case")]
        #[repr(u8)]
        pub enum $name { $($(#[$vm])* $var = $code),* }
        impl $name {
            /// Number of variants; valid codes are `0..COUNT`.
            pub const COUNT: u8 = [$($code),*].len() as u8;
            /// The variant with code `code`, if any.
            pub fn from_code(code: u8) -> Option<Self> {
                match code { $($code => Some(Self::$var),)* _ => None }
            }
            /// The code stored in samples.
            pub fn code(self) -> u8 {
                self as u8
            }
        }
    };
}
