//! The bus abstraction every backend implements, and the fixed-capacity frame buffer the cycle
//! passes through it.
//!
//! A control cycle is one exchange: send the batch of command frames, then collect replies until
//! they have all arrived or the cycle's reply deadline passes. That is also the shape of
//! EtherCAT's cyclic process-data exchange (one frame out carrying every slave's outputs, the
//! same frame back with their inputs), so the coming `ethercat` backend implements
//! [`Bus::exchange`] directly with its own `Frame` type instead of a send and a receive.
//!
//! Backends own their I/O and may read the wall clock (deadlines are absolute
//! `CLOCK_MONOTONIC` ns); the driver core never sees either.

use std::io;
use std::sync::Arc;

use bytemuck::Zeroable;
use cairn_runtime::PublishError;
use shared_types::{CanFrame, MAX_CAN_FRAMES};

/// A fixed-capacity batch of frames: the driver's cycle never allocates.
#[derive(Clone, Copy)]
pub struct Frames<F: Copy + Zeroable = CanFrame> {
    buf: [F; MAX_CAN_FRAMES],
    len: usize,
}

impl<F: Copy + Zeroable> Default for Frames<F> {
    fn default() -> Self {
        Self { buf: [F::zeroed(); MAX_CAN_FRAMES], len: 0 }
    }
}

impl<F: Copy + Zeroable> core::fmt::Debug for Frames<F> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Frames(len {})", self.len)
    }
}

impl<F: Copy + Zeroable> Frames<F> {
    /// Appends `frame`; returns false (and drops it) when the batch is full.
    pub fn push(&mut self, frame: F) -> bool {
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = frame;
                self.len += 1;
                true
            }
            None => false,
        }
    }

    /// The frames held.
    pub fn as_slice(&self) -> &[F] {
        &self.buf[..self.len]
    }

    /// Number of frames held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes every frame.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Room left.
    pub fn remaining(&self) -> usize {
        MAX_CAN_FRAMES - self.len
    }
}

// The errors below are built in the 1 kHz cycle: they hold the system's error and a shared
// interface name, never a formatted `String`, so a failing bus allocates nothing per cycle (the
// driver formats them only when its rate-limited log prints).

/// Sending a batch failed.
#[derive(Debug, thiserror::Error)]
pub enum BusSendError {
    /// A frame names a bus index the backend has no interface for.
    #[error("frame for bus {bus}, but only {buses} bus(es) are configured")]
    NoSuchBus {
        /// The frame's bus index.
        bus: u8,
        /// Buses configured.
        buses: usize,
    },
    /// The interface refused the frame.
    #[error("cannot send on bus {bus} ({interface}): {source}")]
    Io {
        /// Bus index.
        bus: u8,
        /// Interface name.
        interface: Arc<str>,
        /// The system's reason.
        source: io::Error,
    },
    /// The simulator's bus channel refused the batch.
    #[error(transparent)]
    Channel(#[from] PublishError),
}

/// Receiving replies failed (a quiet bus is not an error: it returns fewer frames).
#[derive(Debug, thiserror::Error)]
pub enum BusReceiveError {
    /// Reading an interface failed.
    #[error("cannot receive on bus {bus} ({interface}): {source}")]
    Io {
        /// Bus index.
        bus: u8,
        /// Interface name.
        interface: Arc<str>,
        /// The system's reason.
        source: io::Error,
    },
    /// Waiting for the interfaces to become readable failed.
    #[error("cannot wait for replies (ppoll): {0}")]
    Poll(io::Error),
}

/// One cycle's exchange failed.
#[derive(Debug, thiserror::Error)]
pub enum BusExchangeError {
    /// Sending failed.
    #[error(transparent)]
    Send(#[from] BusSendError),
    /// Receiving failed.
    #[error(transparent)]
    Receive(#[from] BusReceiveError),
}

/// A bus the driver talks to its motors over.
pub trait Bus {
    /// The frame type carried (CAN frames for `socketcan` and `sim`).
    type Frame: Copy + Zeroable;

    /// Sends one cycle's batch.
    fn send(&mut self, frames: &[Self::Frame]) -> Result<(), BusSendError>;

    /// Appends received frames to `replies` until `expected` frames are held or the monotonic
    /// time `deadline_ns` passes (or `replies` is full). Returns the frames appended.
    fn receive_until(&mut self, deadline_ns: u64, expected: usize, replies: &mut Frames<Self::Frame>) -> Result<usize, BusReceiveError>;

    /// One cycle: clears `replies`, sends `frames`, and collects up to `expected` replies until
    /// `deadline_ns`.
    fn exchange(
        &mut self,
        frames: &[Self::Frame],
        expected: usize,
        deadline_ns: u64,
        replies: &mut Frames<Self::Frame>,
    ) -> Result<usize, BusExchangeError> {
        replies.clear();
        self.send(frames)?;
        Ok(self.receive_until(deadline_ns, expected, replies)?)
    }

    /// Replies that arrived after their cycle's deadline and were dropped so they cannot be
    /// taken for the next cycle's.
    fn late_frames(&self) -> u64 {
        0
    }

    /// The stamp of the newest reply batch, where the bus carries one (the simulator's: its
    /// simulated time in lockstep); `None` on a real bus.
    fn reply_stamp_ns(&self) -> Option<u64> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_batch_refuses_more_frames_instead_of_growing() {
        let mut f: Frames = Frames::default();
        for _ in 0..MAX_CAN_FRAMES {
            assert!(f.push(CanFrame::zeroed()));
        }
        assert!(!f.push(CanFrame::zeroed()));
        assert_eq!((f.len(), f.remaining()), (MAX_CAN_FRAMES, 0));
        f.clear();
        assert!(f.is_empty());
    }
}
