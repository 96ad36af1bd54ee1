//! The `sim` backend: the same CAN frames, carried over the simulator's shared-memory bus
//! channels. A cycle's command frames go out as one `CAN_TX` batch (a lockstep simulator advances
//! one control period when it arrives); the simulated motors' replies come back on `CAN_RX`.

use std::time::Duration;

use cairn_runtime::{Publisher, PublisherOpenError, Runtime, Subscriber, SubscriberOpenError, Wake};
use shared_types::channels::{CAN_RX, CAN_TX};
use shared_types::{CanFrame, CanFrameBatch, MAX_CAN_FRAMES};

use crate::bus::{Bus, BusReceiveError, BusSendError, Frames};

/// Opening the simulator's bus channels failed.
#[derive(Debug, thiserror::Error)]
pub enum SimBusOpenError {
    /// `CAN_TX` could not be opened for writing.
    #[error(transparent)]
    Tx(#[from] PublisherOpenError),
    /// `CAN_RX` could not be opened for reading.
    #[error(transparent)]
    Rx(#[from] SubscriberOpenError),
}

/// The simulator's bus.
pub struct SimBus {
    tx: Publisher<CanFrameBatch>,
    rx: Subscriber<CanFrameBatch>,
    late: u64,
    /// The header stamp of the newest reply batch taken.
    reply_stamp_ns: Option<u64>,
}

impl SimBus {
    /// Opens `CAN_TX` for writing and `CAN_RX` for reading (woken on publish, so the wait for
    /// replies sleeps instead of spinning).
    pub fn open(runtime: &Runtime) -> Result<Self, SimBusOpenError> {
        Ok(Self { tx: runtime.publisher(&CAN_TX)?, rx: runtime.subscriber_with(&CAN_RX, CAN_RX.spec.buffer, Wake::OnPublish)?, late: 0, reply_stamp_ns: None })
    }

    /// Batches the simulator refused by validation so far.
    pub fn invalid_batches(&self) -> u64 {
        self.rx.stats().invalid
    }
}

impl Bus for SimBus {
    type Frame = CanFrame;

    fn send(&mut self, frames: &[CanFrame]) -> Result<(), BusSendError> {
        // Replies still queued belong to an earlier cycle whose deadline passed: drop them, so a
        // late reply is never taken for a fresh one.
        while let Some(b) = self.rx.receive() {
            self.late += u64::from(b.len);
        }
        let n = frames.len().min(MAX_CAN_FRAMES);
        self.tx
            .publish(|b| {
                b.len = n as u32;
                b.frames[..n].copy_from_slice(&frames[..n]);
            })
            .map(|_| ())
            .map_err(BusSendError::Channel)
    }

    fn receive_until(&mut self, deadline_ns: u64, expected: usize, replies: &mut Frames) -> Result<usize, BusReceiveError> {
        let start = replies.len();
        loop {
            while let Some(b) = self.rx.receive() {
                self.reply_stamp_ns = Some(b.header.stamp_ns);
                let n = (b.len as usize).min(MAX_CAN_FRAMES);
                for f in &b.frames[..n] {
                    replies.push(*f);
                }
            }
            let now = cairn_runtime::monotonic_ns();
            if replies.len() - start >= expected || replies.remaining() == 0 || now >= deadline_ns {
                return Ok(replies.len() - start);
            }
            self.rx.wait(Duration::from_nanos(deadline_ns - now));
        }
    }

    fn late_frames(&self) -> u64 {
        self.late
    }

    fn reply_stamp_ns(&self) -> Option<u64> {
        self.reply_stamp_ns
    }
}
