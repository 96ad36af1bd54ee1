//! The samples of a recording that replay needs, found by their header: the controller's
//! statuses (grouped by controller instance) and commands, and the inputs the statuses name.

use std::collections::HashMap;

use cairn_recorder::Recording;
use shared_types::{Header, Sample};

use super::ReplayError;

/// One channel's samples by header, checked to be of this build's type `T`.
pub(crate) struct Samples<'r> {
    topic: &'static str,
    by_header: HashMap<(u64, u64, u64), &'r [u8]>,
}

fn key(h: &Header) -> (u64, u64, u64) {
    (h.writer_id, h.seq, h.stamp_ns)
}

fn header_of(bytes: &[u8]) -> Header {
    bytemuck::pod_read_unaligned(&bytes[..size_of::<Header>()])
}

impl<'r> Samples<'r> {
    /// The samples of `topic`, which must be recorded as `T` (size checked); an absent channel
    /// is empty when not `required`.
    pub(crate) fn of<T: Sample>(recording: &'r Recording, topic: &'static str, required: bool) -> Result<Self, ReplayError> {
        let mut by_header = HashMap::new();
        let Some(channel) = recording.channels.get(topic) else {
            return if required { Err(ReplayError::MissingChannel { topic }) } else { Ok(Self { topic, by_header }) };
        };
        if channel.type_name != T::TYPE_NAME {
            return Err(ReplayError::WrongType { topic, found: channel.type_name.clone(), expected: T::TYPE_NAME });
        }
        for (index, m) in channel.messages.iter().enumerate() {
            if m.data.len() != size_of::<T>() {
                return Err(ReplayError::BadSample { topic, index, len: m.data.len(), expected: size_of::<T>() });
            }
            // A sample recorded twice is the same bytes: keep the first.
            by_header.entry(key(&header_of(&m.data))).or_insert(m.data.as_slice());
        }
        Ok(Self { topic, by_header })
    }

    /// Every sample, in no particular order.
    pub(crate) fn all<T: Sample>(&self) -> impl Iterator<Item = T> + '_ {
        self.by_header.values().map(|b| bytemuck::pod_read_unaligned(b))
    }

    /// The sample with header `h`, copied to the heap (planar regions are 0.8 MB); the error
    /// names the tick (`writer_id`, `tick`) that applied it.
    pub(crate) fn get<T: Sample>(&self, h: &Header, writer_id: u64, tick: u64) -> Result<Box<T>, ReplayError> {
        let bytes = self.by_header.get(&key(h)).ok_or(ReplayError::MissingSample { topic: self.topic, header: *h, writer_id, tick })?;
        let mut out: Box<T> = bytemuck::zeroed_box();
        bytemuck::bytes_of_mut(&mut *out).copy_from_slice(bytes);
        Ok(out)
    }

    /// The sample with header `h` if `h` differs from `before` (a new sample was taken), else
    /// `None`.
    pub(crate) fn new_since<T: Sample>(&self, h: &Header, before: &Header, writer_id: u64, tick: u64) -> Result<Option<Box<T>>, ReplayError> {
        if h == before {
            Ok(None)
        } else {
            self.get(h, writer_id, tick).map(Some)
        }
    }
}
