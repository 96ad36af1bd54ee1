//! Typed publishers and subscribers over iceoryx2, each paired with an event service so that
//! readers sleep until a sample arrives instead of spinning.
//!
//! A [`Publisher`] loans a zeroed sample in shared memory, lets the caller fill it, stamps the
//! [`Header`] (monotonic time, sequence number, writer id), refuses a sample that fails
//! `validate()`, sends it and wakes the channel's listeners. A [`Subscriber`] hands out samples
//! after validating them, and counts sequence gaps and invalid samples for the process's status.
//! Neither allocates after creation.

use std::cell::Cell;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample as IoxSample;
use shared_types::{ChannelSpec, Header, Sample, SampleValidateError};

use crate::clock::monotonic_ns;

/// Most publishers on one channel: two lets a hot-swapped process overlap its predecessor.
pub const MAX_PUBLISHERS: usize = 4;
/// Most subscribers on one channel (consumers, supervisor, recorder, `cairn echo`...).
pub const MAX_SUBSCRIBERS: usize = 8;
/// Most nodes attached to one channel.
pub const MAX_NODES: usize = 24;

/// Opening a channel failed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("cannot open channel `{channel}` ({what}): {reason}")]
pub struct ChannelOpenError {
    /// Channel name.
    pub channel: &'static str,
    /// Which part failed (service, publisher, subscriber, event, notifier, listener).
    pub what: &'static str,
    /// iceoryx2's reason.
    pub reason: String,
}

/// Publishing a sample failed. The sample was not sent.
#[derive(Debug, Clone, thiserror::Error)]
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
    #[error("cannot loan a sample on `{channel}`: {reason}")]
    Loan {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: &'static str,
    },
    /// Sending failed.
    #[error("cannot send on `{channel}`: {reason}")]
    Send {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: &'static str,
    },
}

fn open_err(channel: &'static str, what: &'static str) -> impl FnOnce(&dyn core::fmt::Debug) -> ChannelOpenError {
    move |e| ChannelOpenError { channel, what, reason: format!("{e:?}") }
}

/// A channel opened as a type other than its registered one would never connect: refuse it.
pub(crate) fn check_type<T: Sample>(spec: &ChannelSpec) -> Result<(), ChannelOpenError> {
    if spec.type_name == T::TYPE_NAME {
        Ok(())
    } else {
        Err(ChannelOpenError { channel: spec.name, what: "type", reason: format!("channel carries {}, not {}", spec.type_name, T::TYPE_NAME) })
    }
}

fn service_name(spec: &ChannelSpec) -> Result<ServiceName, ChannelOpenError> {
    ServiceName::new(spec.name).map_err(|e| open_err(spec.name, "service name")(&e))
}

/// Opens (or creates) the publish-subscribe service of `spec` with the registry's QoS, so every
/// process opens it with the same settings.
pub(crate) fn open_pubsub<T: Sample>(
    node: &Node<ipc::Service>,
    spec: &ChannelSpec,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>, ChannelOpenError> {
    node.service_builder(&service_name(spec)?)
        .publish_subscribe::<T>()
        .history_size(spec.history)
        .subscriber_max_buffer_size(spec.buffer)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| open_err(spec.name, "publish-subscribe service")(&e))
}

/// Opens (or creates) the event service paired with `spec`.
pub(crate) fn open_event(
    node: &Node<ipc::Service>,
    spec: &ChannelSpec,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, ChannelOpenError> {
    node.service_builder(&service_name(spec)?)
        .event()
        .max_notifiers(MAX_PUBLISHERS * 2)
        .max_listeners(MAX_SUBSCRIBERS * 2)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| open_err(spec.name, "event service")(&e))
}

/// Publishers and subscribers currently connected to an existing channel (for `cairn topics`).
pub(crate) fn port_counts<T: Sample>(node: &Node<ipc::Service>, spec: &ChannelSpec) -> Result<(usize, usize), ChannelOpenError> {
    check_type::<T>(spec)?;
    let factory = node
        .service_builder(&service_name(spec)?)
        .publish_subscribe::<T>()
        .open()
        .map_err(|e| open_err(spec.name, "publish-subscribe service")(&e))?;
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
    events: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
    writer_id: u64,
    seq: u64,
}

impl<T: Sample> Publisher<T> {
    pub(crate) fn open(node: &Node<ipc::Service>, spec: ChannelSpec, writer_id: u64) -> Result<Self, ChannelOpenError> {
        check_type::<T>(&spec)?;
        let publisher = open_pubsub::<T>(node, &spec)?
            .publisher_builder()
            .create()
            .map_err(|e| open_err(spec.name, "publisher")(&e))?;
        let events = open_event(node, &spec)?;
        let notifier = events.notifier_builder().create().map_err(|e| open_err(spec.name, "notifier")(&e))?;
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

    /// Loans a zeroed sample, lets `fill` write it, stamps the header with the current
    /// monotonic time, validates, sends and wakes listeners. Returns the header sent.
    pub fn publish(&mut self, fill: impl FnOnce(&mut T)) -> Result<Header, PublishError> {
        self.publish_stamped(monotonic_ns(), fill)
    }

    /// As [`publish`](Self::publish), with the stamp given (simulated or lock-step time).
    pub fn publish_stamped(&mut self, stamp_ns: u64, fill: impl FnOnce(&mut T)) -> Result<Header, PublishError> {
        let channel = self.spec.name;
        let mut loan = self.publisher.loan_uninit().map_err(|e| PublishError::Loan { channel, reason: loan_reason(e) })?;
        // SAFETY: every sample type is `Zeroable`: all-zero bytes are a valid value.
        let mut sample = unsafe {
            loan.payload_mut().as_mut_ptr().write_bytes(0, 1);
            loan.assume_init()
        };
        let payload = sample.payload_mut();
        fill(payload);
        let header = Header { stamp_ns, seq: self.seq + 1, writer_id: self.writer_id };
        *payload.header_mut() = header;
        payload.validate().map_err(|source| PublishError::Invalid { channel, source })?;
        sample.send().map_err(|e| PublishError::Send { channel, reason: send_reason(e) })?;
        self.seq += 1;
        if self.events.dynamic_config().number_of_listeners() > 0 {
            // A listener that cannot be woken still gets the sample at its next read; not an error.
            let _ = self.notifier.notify();
        }
        Ok(header)
    }
}

fn loan_reason(e: iceoryx2::port::LoanError) -> &'static str {
    match e {
        iceoryx2::port::LoanError::OutOfMemory => "out of shared memory",
        iceoryx2::port::LoanError::ExceedsMaxLoans => "too many samples loaned at once",
        _ => "loan failed",
    }
}

fn send_reason(e: iceoryx2::port::SendError) -> &'static str {
    match e {
        iceoryx2::port::SendError::ConnectionBrokenSinceSenderNoLongerExists => "connection broken",
        iceoryx2::port::SendError::ConnectionCorrupted => "connection corrupted",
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
    pub(crate) fn open(node: &Node<ipc::Service>, spec: ChannelSpec, buffer: usize, wake: Wake) -> Result<Self, ChannelOpenError> {
        check_type::<T>(&spec)?;
        let subscriber = open_pubsub::<T>(node, &spec)?
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, spec.buffer))
            .create()
            .map_err(|e| open_err(spec.name, "subscriber")(&e))?;
        let listener = match wake {
            Wake::OnPublish => Some(
                open_event(node, &spec)?
                    .listener_builder()
                    .create()
                    .map_err(|e| open_err(spec.name, "listener")(&e))?,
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
