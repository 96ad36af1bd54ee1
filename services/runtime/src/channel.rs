//! Typed publishers and subscribers over iceoryx2, each paired with an event service so that
//! readers sleep until a sample arrives instead of spinning.
//!
//! A [`Publisher`] loans a zeroed sample in shared memory, lets the caller fill it, stamps the
//! [`Header`] (monotonic time, sequence number, writer id), refuses a sample that fails
//! `validate()`, sends it and wakes the channel's listeners. A [`Subscriber`] hands out samples
//! after validating them, and counts sequence gaps and invalid samples for the process's status
//! (logging a refusal at the 1st, 2nd, 4th, ... invalid sample of a channel).
//! Neither allocates after creation, but for that log line.

use std::cell::Cell;
use std::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerCreateError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError};
use iceoryx2::port::publisher::{Publisher as IoxPublisher, PublisherCreateError};
use iceoryx2::port::update_connections::{ConnectionFailure, UpdateConnections};
use iceoryx2::port::subscriber::{Subscriber as IoxSubscriber, SubscriberCreateError};
use iceoryx2::port::{LoanError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};
use iceoryx2::service::service_name::ServiceNameError;
use iceoryx2::sample::Sample as IoxSample;
use shared_types::{ChannelSpec, Header, Sample, SampleValidateError};

use crate::clock::monotonic_ns;
use crate::process::{ClassifyExit, ExitClass};

/// Most publishers on one channel: two lets a hot-swapped process overlap its predecessor.
pub const MAX_PUBLISHERS: usize = 4;
/// Most subscribers on one channel (consumers, supervisor, recorder, `cairn echo`...).
pub const MAX_SUBSCRIBERS: usize = 8;
/// Most nodes attached to one channel.
pub const MAX_NODES: usize = 24;

/// The channel carries another sample type than the one asked for: the ports would never
/// connect, so opening is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("channel `{channel}` carries {carries}, not {asked}")]
pub struct SampleTypeMismatch {
    /// Channel name.
    pub channel: &'static str,
    /// The type the channel carries.
    pub carries: &'static str,
    /// The type asked for.
    pub asked: &'static str,
}

/// A channel cannot be opened as asked, whatever shared memory holds: checked before every
/// open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ChannelCheckError {
    /// The channel carries another sample type.
    #[error(transparent)]
    WrongType(#[from] SampleTypeMismatch),
    /// The channel's name is not a valid iceoryx2 service name.
    #[error("channel name `{channel}` is not a valid iceoryx2 service name: {source}")]
    Name {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: ServiceNameError,
    },
}

/// Opening a channel's publish-subscribe service failed: the first step of opening a
/// publisher or a subscriber, and all of [`Runtime::pubsub_service`](crate::Runtime::pubsub_service).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ServiceOpenError {
    /// The channel's type or name is wrong.
    #[error(transparent)]
    Check(#[from] ChannelCheckError),
    /// iceoryx2 could neither open nor create the service (another QoS or payload layout
    /// than the registry's, shared memory exhausted or corrupted).
    #[error("cannot open the publish-subscribe service of `{channel}`: {source}")]
    PublishSubscribe {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenOrCreateError,
    },
}

/// Opening a [`Publisher`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PublisherOpenError {
    /// The channel's publish-subscribe service could not be opened.
    #[error(transparent)]
    Service(#[from] ServiceOpenError),
    /// iceoryx2 refused the publisher port (the channel has its most publishers already, or
    /// shared memory is exhausted).
    #[error("cannot create a publisher on `{channel}`: {source}")]
    Port {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: PublisherCreateError,
    },
    /// The channel's event service could not be opened or created.
    #[error("cannot open the event service of `{channel}`: {source}")]
    Events {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// iceoryx2 refused the notifier that wakes the channel's readers.
    #[error("cannot create a notifier on `{channel}`: {source}")]
    Notifier {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: NotifierCreateError,
    },
}

/// Opening a [`Subscriber`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SubscriberOpenError {
    /// The channel's publish-subscribe service could not be opened.
    #[error(transparent)]
    Service(#[from] ServiceOpenError),
    /// iceoryx2 refused the subscriber port (the channel has its most subscribers already, or
    /// shared memory is exhausted).
    #[error("cannot create a subscriber on `{channel}`: {source}")]
    Port {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: SubscriberCreateError,
    },
    /// The channel's event service could not be opened or created.
    #[error("cannot open the event service of `{channel}`: {source}")]
    Events {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// iceoryx2 refused the listener that wakes this subscriber.
    #[error("cannot create a listener on `{channel}`: {source}")]
    Listener {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: ListenerCreateError,
    },
}

/// Counting the ports of an existing channel failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PortCountError {
    /// The channel's type or name is wrong.
    #[error(transparent)]
    Check(#[from] ChannelCheckError),
    /// The service could not be opened; `DoesNotExist` when no process has created it.
    #[error("cannot open the publish-subscribe service of `{channel}`: {source}")]
    Open {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenError,
    },
}

/// Publishing a sample failed. The sample was not sent.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PublishError {
    /// The filled sample failed validation.
    #[error("refused to publish on `{channel}`: {source}")]
    Invalid {
        /// Channel name.
        channel: &'static str,
        /// What was wrong.
        source: SampleValidateError,
    },
    /// Shared memory could not be loaned (every slot in use).
    #[error("cannot loan a sample on `{channel}`: {}", loan_reason(*source))]
    Loan {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: LoanError,
    },
    /// Sending failed.
    #[error("cannot send on `{channel}`: {}", send_reason(*source))]
    Send {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        source: SendError,
    },
}

// Opening a channel of the registry fails only at run time (shared memory, port limits); a
// wrong type or name is a build's bug, not something the configuration can fix.
impl ClassifyExit for PublisherOpenError {
    fn exit_class(&self) -> ExitClass {
        ExitClass::Runtime
    }
}

impl ClassifyExit for SubscriberOpenError {
    fn exit_class(&self) -> ExitClass {
        ExitClass::Runtime
    }
}

/// The service name of `spec`, opened as `T`. A channel opened as a type other than its
/// registered one would never connect: refused.
fn checked_name<T: Sample>(spec: &ChannelSpec) -> Result<ServiceName, ChannelCheckError> {
    let channel = spec.name;
    if spec.type_name != T::TYPE_NAME {
        return Err(SampleTypeMismatch { channel, carries: spec.type_name, asked: T::TYPE_NAME }.into());
    }
    ServiceName::new(channel).map_err(|source| ChannelCheckError::Name { channel, source })
}

type PubSubFactory<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Opens (or creates) the publish-subscribe service of `spec` with the registry's QoS, so every
/// process opens it with the same settings. Returns the service's name too, for its event
/// service.
pub(crate) fn open_pubsub<T: Sample>(node: &Node<ipc::Service>, spec: &ChannelSpec) -> Result<(ServiceName, PubSubFactory<T>), ServiceOpenError> {
    let channel = spec.name;
    let name = checked_name::<T>(spec)?;
    let factory = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .history_size(spec.history)
        .subscriber_max_buffer_size(spec.buffer)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|source| ServiceOpenError::PublishSubscribe { channel, source })?;
    Ok((name, factory))
}

/// Opens (or creates) the event service named `name`, paired with a channel.
fn open_event(node: &Node<ipc::Service>, name: &ServiceName) -> Result<EventFactory, EventOpenOrCreateError> {
    node.service_builder(name)
        .event()
        .max_notifiers(MAX_PUBLISHERS * 2)
        .max_listeners(MAX_SUBSCRIBERS * 2)
        .max_nodes(MAX_NODES)
        .open_or_create()
}

/// Publishers and subscribers currently connected to an existing channel (for `cairn topics`).
pub(crate) fn port_counts<T: Sample>(node: &Node<ipc::Service>, spec: &ChannelSpec) -> Result<(usize, usize), PortCountError> {
    let channel = spec.name;
    let name = checked_name::<T>(spec)?;
    let factory = node.service_builder(&name).publish_subscribe::<T>().open().map_err(|source| PortCountError::Open { channel, source })?;
    let dynamic = factory.dynamic_config();
    Ok((dynamic.number_of_publishers(), dynamic.number_of_subscribers()))
}

/// Writes samples of `T` on one channel.
pub struct Publisher<T: Sample> {
    spec: ChannelSpec,
    publisher: IoxPublisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    // Kept to count the channel's listeners: with none (every reader polls), the publish skips
    // the wake-up, which costs about as much as the rest of a publish.
    events: EventFactory,
    writer_id: u64,
    seq: u64,
}

impl<T: Sample> Publisher<T> {
    pub(crate) fn open(node: &Node<ipc::Service>, spec: ChannelSpec, writer_id: u64) -> Result<Self, PublisherOpenError> {
        let channel = spec.name;
        let (name, service) = open_pubsub::<T>(node, &spec)?;
        let publisher = service.publisher_builder().create().map_err(|source| PublisherOpenError::Port { channel, source })?;
        let events = open_event(node, &name).map_err(|source| PublisherOpenError::Events { channel, source })?;
        let notifier = events.notifier_builder().create().map_err(|source| PublisherOpenError::Notifier { channel, source })?;
        Ok(Self { spec, publisher, notifier, events, writer_id, seq: 0 })
    }

    /// The channel written.
    pub fn spec(&self) -> &ChannelSpec {
        &self.spec
    }

    /// Samples sent so far.
    pub fn sent(&self) -> u64 {
        self.seq
    }

    /// Connects the readers that joined since the last sample and hands them the channel's
    /// history (iceoryx2 does so only on a send or on this call). A writer that sends once and
    /// then rarely (an operator's goal) calls it in its loop, so that a reader started later (a
    /// hot-swapped planner) still gets the newest sample.
    pub fn update_connections(&self) -> Result<(), ConnectionFailure> {
        self.publisher.update_connections()
    }

    /// Loans a zeroed sample, lets `fill` write it, stamps the header with the current
    /// monotonic time, validates, sends and wakes listeners. Returns the header sent.
    pub fn publish(&mut self, fill: impl FnOnce(&mut T)) -> Result<Header, PublishError> {
        self.publish_stamped(monotonic_ns(), fill)
    }

    /// As [`publish`](Self::publish), with the stamp given (simulated or lock-step time).
    pub fn publish_stamped(&mut self, stamp_ns: u64, fill: impl FnOnce(&mut T)) -> Result<Header, PublishError> {
        self.send_sample(stamp_ns, fill, true)
    }

    /// As [`publish`](Self::publish) but without validating: for fault injection only (tests
    /// and fuzzing that check a reader refuses what a broken or hostile writer sends). Every
    /// process publishes through the validating calls.
    pub fn publish_unvalidated(&mut self, fill: impl FnOnce(&mut T)) -> Result<Header, PublishError> {
        self.send_sample(monotonic_ns(), fill, false)
    }

    fn send_sample(&mut self, stamp_ns: u64, fill: impl FnOnce(&mut T), validate: bool) -> Result<Header, PublishError> {
        let channel = self.spec.name;
        let mut loan = self.publisher.loan_uninit().map_err(|source| PublishError::Loan { channel, source })?;
        // SAFETY: every sample type is `Zeroable`: all-zero bytes are a valid value.
        let mut sample = unsafe {
            loan.payload_mut().as_mut_ptr().write_bytes(0, 1);
            loan.assume_init()
        };
        let payload = sample.payload_mut();
        fill(payload);
        let header = Header { stamp_ns, seq: self.seq + 1, writer_id: self.writer_id };
        *payload.header_mut() = header;
        if validate {
            payload.validate().map_err(|source| PublishError::Invalid { channel, source })?;
        }
        sample.send().map_err(|source| PublishError::Send { channel, source })?;
        self.seq += 1;
        if self.events.dynamic_config().number_of_listeners() > 0 {
            // A listener that cannot be woken still gets the sample at its next read; not an error.
            let _ = self.notifier.notify();
        }
        Ok(header)
    }
}

fn loan_reason(e: LoanError) -> &'static str {
    match e {
        LoanError::OutOfMemory => "out of shared memory",
        LoanError::ExceedsMaxLoans => "too many samples loaned at once",
        _ => "loan failed",
    }
}

fn send_reason(e: SendError) -> &'static str {
    match e {
        SendError::ConnectionBrokenSinceSenderNoLongerExists => "connection broken",
        SendError::ConnectionCorrupted => "connection corrupted",
        _ => "send failed",
    }
}

/// How a subscriber learns of new samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// With a listener on the channel's event service: readers sleep until a publish wakes them
    /// (iceoryx2 WaitSet or [`Subscriber::wait`]).
    OnPublish,
    /// Without: the reader polls (a periodic loop reading the latest value each tick, or a
    /// busy-polling reader). Publishers then skip the wake-up system call for this reader.
    Poll,
}

/// What a subscriber has seen: the basis of every reader's status fields.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReceiveStats {
    /// Valid samples handed out.
    pub received: u64,
    /// Samples lost before this reader saw them, from sequence-number jumps of one writer.
    pub gaps: u64,
    /// Samples refused by `validate()`.
    pub invalid: u64,
    /// Writer changes (a restarted or swapped publisher).
    pub writer_changes: u64,
    /// The last validation failure, if any.
    pub last_invalid: Option<SampleValidateError>,
}

/// A received, validated sample, still in shared memory.
pub struct Received<T: Sample> {
    sample: IoxSample<ipc::Service, T, ()>,
}

impl<T: Sample> core::ops::Deref for Received<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.sample.payload()
    }
}

impl<T: Sample> Received<T> {
    /// The sample's raw bytes, exactly as they crossed shared memory.
    pub fn bytes(&self) -> &[u8] {
        bytemuck::bytes_of(self.sample.payload())
    }
}

/// Reads samples of `T` from one channel.
pub struct Subscriber<T: Sample> {
    spec: ChannelSpec,
    subscriber: IoxSubscriber<ipc::Service, T, ()>,
    // None for a polling subscriber: then no publisher pays a wake-up system call for it.
    listener: Option<Listener<ipc::Service>>,
    // Cells let `receive` take `&self`, so a subscriber's listener can stay attached to a
    // WaitSet (which borrows it) while samples are read.
    last_writer: Cell<u64>,
    last_seq: Cell<u64>,
    // Counters apart from the (larger, rarely written) last failure, to keep the hot path's
    // copies small.
    counts: Cell<ReceiveCounts>,
    last_invalid: Cell<Option<SampleValidateError>>,
}

#[derive(Debug, Clone, Copy, Default)]
struct ReceiveCounts {
    received: u64,
    gaps: u64,
    invalid: u64,
    writer_changes: u64,
}

impl<T: Sample> Subscriber<T> {
    pub(crate) fn open(node: &Node<ipc::Service>, spec: ChannelSpec, buffer: usize, wake: Wake) -> Result<Self, SubscriberOpenError> {
        let channel = spec.name;
        let (name, service) = open_pubsub::<T>(node, &spec)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, spec.buffer))
            .create()
            .map_err(|source| SubscriberOpenError::Port { channel, source })?;
        let listener = match wake {
            Wake::OnPublish => Some(
                open_event(node, &name)
                    .map_err(|source| SubscriberOpenError::Events { channel, source })?
                    .listener_builder()
                    .create()
                    .map_err(|source| SubscriberOpenError::Listener { channel, source })?,
            ),
            Wake::Poll => None,
        };
        Ok(Self { spec, subscriber, listener, last_writer: Cell::new(0), last_seq: Cell::new(0), counts: Cell::new(ReceiveCounts::default()), last_invalid: Cell::new(None) })
    }

    /// The channel read.
    pub fn spec(&self) -> &ChannelSpec {
        &self.spec
    }

    /// Counts so far.
    pub fn stats(&self) -> ReceiveStats {
        let c = self.counts.get();
        ReceiveStats { received: c.received, gaps: c.gaps, invalid: c.invalid, writer_changes: c.writer_changes, last_invalid: self.last_invalid.get() }
    }

    /// The listener woken on every publish, to attach to a `WaitSet` that waits on several
    /// channels; `None` for a polling subscriber.
    pub fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }

    /// The next valid sample, if one is queued. Invalid samples are counted and skipped, never
    /// returned.
    pub fn receive(&self) -> Option<Received<T>> {
        loop {
            let sample = match self.subscriber.receive() {
                Ok(Some(s)) => s,
                _ => return None,
            };
            let payload = sample.payload();
            let mut counts = self.counts.get();
            if let Err(e) = payload.validate() {
                counts.invalid += 1;
                self.counts.set(counts);
                self.last_invalid.set(Some(e));
                // At the 1st, 2nd, 4th, ... refusal: a stream of bad samples shows in the log
                // without flooding it (or the 1 kHz loop's time).
                if counts.invalid.is_power_of_two() {
                    tracing::warn!(channel = self.spec.name, refused = counts.invalid, error = %e, "refused an invalid sample");
                }
                continue;
            }
            self.track(payload.header(), &mut counts);
            counts.received += 1;
            self.counts.set(counts);
            return Some(Received { sample });
        }
    }

    /// Drains the queue and returns the newest valid sample, if any arrived.
    pub fn latest(&self) -> Option<Received<T>> {
        let mut newest = None;
        while let Some(s) = self.receive() {
            newest = Some(s);
        }
        newest
    }

    /// Sleeps until a sample is published on the channel or `timeout` passes, then drains the
    /// wake-ups. Returns whether a wake-up arrived; samples are then read with `receive`. A
    /// polling subscriber checks its queue every 100 us instead.
    pub fn wait(&self, timeout: Duration) -> bool {
        match &self.listener {
            Some(l) => matches!(l.timed_wait(|_| {}, timeout), Ok(n) if n > 0),
            None => {
                let end = std::time::Instant::now() + timeout;
                loop {
                    if self.subscriber.has_samples().unwrap_or(false) {
                        return true;
                    }
                    let left = end.saturating_duration_since(std::time::Instant::now());
                    if left.is_zero() {
                        return false;
                    }
                    std::thread::sleep(left.min(Duration::from_micros(100)));
                }
            }
        }
    }

    /// Consumes pending wake-ups without blocking (after a `WaitSet` reported this listener).
    pub fn drain_wakeups(&self) {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
    }

    fn track(&self, h: &Header, stats: &mut ReceiveCounts) {
        if h.writer_id != self.last_writer.get() {
            if self.last_writer.get() != 0 {
                stats.writer_changes += 1;
            }
            self.last_writer.set(h.writer_id);
        } else if h.seq > self.last_seq.get() + 1 {
            stats.gaps += h.seq - self.last_seq.get() - 1;
        }
        self.last_seq.set(h.seq);
    }
}
