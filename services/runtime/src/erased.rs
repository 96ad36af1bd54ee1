//! Subscribers of a type known only at run time: the supervisor's header taps, `cairn echo` and
//! `cairn hz` open a channel by its registry entry and read headers and raw bytes, never the
//! typed payload. One implementation, dispatched once on the type name.

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::ipc;
use shared_types::{ChannelSpec, Header, Sample, SampleVisitor};

use crate::channel::{PortCountError, ReceiveStats, Subscriber, SubscriberOpenError};
use crate::Runtime;

/// A subscriber whose payload type was chosen at run time.
pub trait AnySubscriber {
    /// The channel read.
    fn spec(&self) -> &ChannelSpec;
    /// The listener woken by every publish on the channel (present: run-time typed subscribers
    /// are opened with [`Wake::OnPublish`](crate::Wake)).
    fn listener(&self) -> Option<&Listener<ipc::Service>>;
    /// Sleeps until a publish or `timeout`; see [`Subscriber::wait`].
    fn wait(&self, timeout: core::time::Duration) -> bool;
    /// Receives one valid sample and calls `f` with its header and raw bytes; false when none
    /// is queued.
    fn receive_raw(&self, f: &mut dyn FnMut(&Header, &[u8])) -> bool;
    /// Counts so far.
    fn stats(&self) -> ReceiveStats;
    /// Consumes pending wake-ups.
    fn drain_wakeups(&self);
}

impl<T: Sample> AnySubscriber for Subscriber<T> {
    fn spec(&self) -> &ChannelSpec {
        Subscriber::spec(self)
    }

    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        Subscriber::listener(self)
    }

    fn wait(&self, timeout: core::time::Duration) -> bool {
        Subscriber::wait(self, timeout)
    }

    fn receive_raw(&self, f: &mut dyn FnMut(&Header, &[u8])) -> bool {
        match self.receive() {
            Some(s) => {
                f(s.header(), s.bytes());
                true
            }
            None => false,
        }
    }

    fn stats(&self) -> ReceiveStats {
        Subscriber::stats(self)
    }

    fn drain_wakeups(&self) {
        Subscriber::drain_wakeups(self)
    }
}

/// Opening a run-time typed subscriber failed.
#[derive(Debug, thiserror::Error)]
pub enum AnySubscriberOpenError {
    /// The channel's type is unknown to this build.
    #[error("channel `{channel}` carries `{type_name}`, a type this build does not know")]
    UnknownType {
        /// Channel.
        channel: &'static str,
        /// Its type.
        type_name: &'static str,
    },
    /// iceoryx2 refused.
    #[error(transparent)]
    Open(#[from] SubscriberOpenError),
}

impl Runtime {
    /// A subscriber on `spec` of whatever type it carries, queueing at most `buffer` samples.
    pub fn any_subscriber(&self, spec: ChannelSpec, buffer: usize) -> Result<Box<dyn AnySubscriber>, AnySubscriberOpenError> {
        struct Open<'a> {
            runtime: &'a Runtime,
            spec: ChannelSpec,
            buffer: usize,
        }
        impl SampleVisitor for Open<'_> {
            type Output = Result<Box<dyn AnySubscriber>, SubscriberOpenError>;
            fn visit<T: Sample>(self) -> Self::Output {
                Ok(Box::new(self.runtime.subscriber_for_spec::<T>(self.spec, self.buffer)?))
            }
        }
        shared_types::visit_type(spec.type_name, Open { runtime: self, spec, buffer })
            .ok_or(AnySubscriberOpenError::UnknownType { channel: spec.name, type_name: spec.type_name })?
            .map_err(AnySubscriberOpenError::from)
    }

    /// Publishers and subscribers on `spec` of whatever type it carries; `None` for a type this
    /// build does not know.
    pub fn any_port_counts(&self, spec: &ChannelSpec) -> Option<Result<(usize, usize), PortCountError>> {
        struct Counts<'a> {
            runtime: &'a Runtime,
            spec: &'a ChannelSpec,
        }
        impl SampleVisitor for Counts<'_> {
            type Output = Result<(usize, usize), PortCountError>;
            fn visit<T: Sample>(self) -> Self::Output {
                self.runtime.port_counts::<T>(self.spec)
            }
        }
        shared_types::visit_type(spec.type_name, Counts { runtime: self, spec })
    }
}
