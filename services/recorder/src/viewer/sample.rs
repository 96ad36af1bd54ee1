//! Reading a typed sample from the bytes the recorder received, and why one is skipped.
//!
//! The bytes come straight from shared memory, where iceoryx2 aligns every payload, so the
//! sample is normally borrowed in place; bytes that are not aligned (a test's buffer, a file
//! read back) are copied into a heap box, never onto the stack (a point cloud is 1 MiB).

use std::ops::Deref;

use shared_types::{Header, Sample, SampleValidateError};

/// Why a sample gave no viewer message. Counted per source, never written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ViewerSkip {
    /// The bytes are not one sample of the source's type.
    #[error("{got} bytes where a {type_name} has {expected}")]
    WrongSize {
        /// The sample type.
        type_name: &'static str,
        /// Its size, bytes.
        expected: usize,
        /// The bytes received.
        got: usize,
    },
    /// The sample fails its type's validation (NaN, a length over capacity, an unknown code).
    #[error("invalid sample: {0}")]
    Invalid(SampleValidateError),
    /// A joint state whose joint count is not the robot's.
    #[error("{got} joints where the robot has {expected}")]
    JointCount {
        /// The robot's movable joints.
        expected: usize,
        /// The sample's `len`.
        got: usize,
    },
    /// The robot model refused the configuration.
    #[error("forward kinematics refused the joint angles: {0}")]
    Kinematics(String),
}

/// A sample borrowed from the received bytes, or copied when they were not aligned.
pub(crate) enum SampleRef<'a, T> {
    Borrowed(&'a T),
    Owned(Box<T>),
}

impl<T> Deref for SampleRef<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        match self {
            SampleRef::Borrowed(t) => t,
            SampleRef::Owned(b) => b,
        }
    }
}

/// The sample in `bytes`, validated.
pub(crate) fn read<T: Sample>(bytes: &[u8]) -> Result<SampleRef<'_, T>, ViewerSkip> {
    let expected = std::mem::size_of::<T>();
    if bytes.len() != expected {
        return Err(ViewerSkip::WrongSize { type_name: T::TYPE_NAME, expected, got: bytes.len() });
    }
    let sample = match bytemuck::try_from_bytes::<T>(bytes) {
        Ok(t) => SampleRef::Borrowed(t),
        Err(_) => {
            let mut b: Box<T> = bytemuck::zeroed_box();
            bytemuck::bytes_of_mut(&mut *b).copy_from_slice(bytes);
            SampleRef::Owned(b)
        }
    };
    sample.validate().map_err(ViewerSkip::Invalid)?;
    Ok(sample)
}

/// The header at the start of `bytes`, if there are enough of them.
pub(crate) fn header(bytes: &[u8]) -> Option<Header> {
    bytes.get(..std::mem::size_of::<Header>()).map(bytemuck::pod_read_unaligned)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{Problem, Pulse};

    #[test]
    fn unaligned_bytes_are_copied_and_bad_ones_are_refused_with_the_reason() {
        let mut p: Pulse = bytemuck::Zeroable::zeroed();
        p.header.seq = 9;
        let mut buf = vec![0u8; std::mem::size_of::<Pulse>() + 1];
        buf[1..].copy_from_slice(bytemuck::bytes_of(&p));
        assert_eq!(read::<Pulse>(&buf[1..]).map(|s| s.header.seq), Ok(9));
        assert_eq!(header(&buf[1..]).map(|h| h.seq), Some(9));
        assert!(matches!(read::<Pulse>(&buf), Err(ViewerSkip::WrongSize { got, .. }) if got == buf.len()));
        assert_eq!(header(&buf[..10]), None);
        p.values[0] = f64::NAN;
        let e = read::<Pulse>(bytemuck::bytes_of(&p)).err();
        assert!(matches!(e, Some(ViewerSkip::Invalid(SampleValidateError { problem: Problem::NotFinite { .. }, .. }))), "{e:?}");
    }
}
