//! Header taps: a subscriber on each watched channel, of whatever type it carries; the
//! supervisor reads only each sample's header.

use cairn_runtime::{AnySubscriber, AnySubscriberOpenError, Runtime};
use shared_types::{ChannelSpec, Header};

/// Samples a tap may queue between two wake-ups of the supervisor.
const TAP_BUFFER: usize = 64;

/// Opens a header tap on `spec`.
pub fn open(runtime: &Runtime, spec: &'static ChannelSpec) -> Result<Box<dyn AnySubscriber>, AnySubscriberOpenError> {
    runtime.any_subscriber(*spec, TAP_BUFFER)
}

/// Calls `f` with the header of every queued valid sample of `tap`; returns how many.
pub fn drain(tap: &dyn AnySubscriber, f: &mut dyn FnMut(&Header)) -> usize {
    let mut n = 0;
    while tap.receive_raw(&mut |h, _| f(h)) {
        n += 1;
    }
    tap.drain_wakeups();
    n
}
