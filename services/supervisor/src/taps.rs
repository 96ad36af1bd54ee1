//! Header taps: a subscriber on a watched channel, of whatever type the channel carries, that
//! hands the supervisor each sample's header (the supervisor never looks past it).

use cairn_runtime::iceoryx2::port::listener::Listener;
use cairn_runtime::iceoryx2::prelude::ipc;
use cairn_runtime::{ChannelOpenError, Runtime, Subscriber};
use shared_types::{ChannelSpec, Header, Sample, SampleVisitor};

/// Samples a tap may queue between two wake-ups of the supervisor.
const TAP_BUFFER: usize = 64;

/// A subscriber that yields headers.
pub trait HeaderTap {
    /// The listener woken by every publish on the channel.
    fn listener(&self) -> &Listener<ipc::Service>;
    /// Calls `f` with the header of every queued valid sample; returns how many.
    fn drain(&self, f: &mut dyn FnMut(&Header)) -> usize;
    /// Samples refused by validation so far.
    fn invalid(&self) -> u64;
}

impl<T: Sample> HeaderTap for Subscriber<T> {
    fn listener(&self) -> &Listener<ipc::Service> {
        Subscriber::listener(self)
    }

    fn drain(&self, f: &mut dyn FnMut(&Header)) -> usize {
        let mut n = 0;
        while let Some(s) = self.receive() {
            f(s.header());
            n += 1;
        }
        self.drain_wakeups();
        n
    }

    fn invalid(&self) -> u64 {
        self.stats().invalid
    }
}

/// Opening a tap failed.
#[derive(Debug, thiserror::Error)]
pub enum TapOpenError {
    /// The channel's type is unknown to this build.
    #[error("channel `{channel}` carries `{type_name}`, a type this supervisor does not know")]
    UnknownType {
        /// Channel.
        channel: &'static str,
        /// Its type.
        type_name: &'static str,
    },
    /// iceoryx2 refused.
    #[error(transparent)]
    Open(#[from] ChannelOpenError),
}

/// Opens a header tap on `spec`.
pub fn open(runtime: &Runtime, spec: &'static ChannelSpec) -> Result<Box<dyn HeaderTap>, TapOpenError> {
    struct Open<'a> {
        runtime: &'a Runtime,
        spec: &'static ChannelSpec,
    }
    impl SampleVisitor for Open<'_> {
        type Output = Result<Box<dyn HeaderTap>, ChannelOpenError>;
        fn visit<T: Sample>(self) -> Self::Output {
            Ok(Box::new(self.runtime.subscriber_for_spec::<T>(*self.spec, TAP_BUFFER)?))
        }
    }
    shared_types::visit_type(spec.type_name, Open { runtime, spec })
        .ok_or(TapOpenError::UnknownType { channel: spec.name, type_name: spec.type_name })?
        .map_err(TapOpenError::from)
}
