//! System samples: supervisor health, e-stop, supervisor requests, recorder statistics, and the
//! synthetic pulse used by runtime tests and benchmarks.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Processes in a health sample.
pub const MAX_PROCESSES: usize = 16;
/// Channels in a health or recorder-stats sample.
pub const MAX_CHANNELS: usize = 32;
/// Capacity of an executable's path in a [`SupervisorRequest`], bytes including the NUL.
pub const EXECUTABLE_PATH_CAPACITY: usize = 256;
/// Capacity of a process name, bytes including the NUL.
pub const PROCESS_NAME_CAPACITY: usize = 32;
/// Capacity of a channel name, bytes including the NUL.
pub const CHANNEL_NAME_CAPACITY: usize = 48;

crate::code_enum! {
    /// Lifecycle of a supervised process.
    ProcessState {
        /// Not started (yet), or stopped on request.
        Stopped = 0,
        /// Spawned, not yet publishing every channel it must.
        Starting = 1,
        /// Publishing.
        Running = 2,
        /// Died; waiting for its back-off to restart it.
        BackingOff = 3,
        /// Died and will not be restarted (policy or restart limit).
        Failed = 4,
    }
}

crate::code_enum! {
    /// What a [`SupervisorRequest`] asks for.
    SupervisorAction {
        /// Start a configured process.
        Start = 0,
        /// Stop a process.
        Stop = 1,
        /// Hot-swap: start `replacement`, wait until it publishes, make it active, stop `process`.
        Swap = 2,
        /// Release the e-stop.
        Rearm = 3,
    }
}

/// Health of one supervised process.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/ProcessHealth/v1")]
pub struct ProcessHealth {
    /// Process name from the launch file.
    pub name: [u8; PROCESS_NAME_CAPACITY],
    /// [`ProcessState`] code.
    pub state: u8,
    /// 1 when this process is the active one of its role (hot-swap).
    pub active: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 2],
    /// Current pid, 0 when not running.
    pub pid: u32,
    /// Restarts since the supervisor started.
    pub restarts: u32,
    /// Exit status of the last death: the exit code, or minus the signal number.
    pub last_exit: i32,
    /// Deadline misses on the channels this process must publish.
    pub deadline_misses: u64,
    /// Time of the last deadline miss, `CLOCK_MONOTONIC` ns (0 for none).
    pub last_deadline_miss_ns: u64,
}
crate::describe_struct!(ProcessHealth { name (text), state, active, _pad, pid, restarts, last_exit, deadline_misses, last_deadline_miss_ns });

/// Health of one watched channel.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/ChannelHealth/v1")]
pub struct ChannelHealth {
    /// Channel name from the registry.
    pub name: [u8; CHANNEL_NAME_CAPACITY],
    /// Measured rate over the last health period, Hz.
    pub rate_hz: f64,
    /// Configured deadline, ns.
    pub deadline_ns: u64,
    /// Samples seen since start.
    pub samples: u64,
    /// Samples lost, from sequence-number jumps.
    pub gaps: u64,
    /// Deadline misses since start.
    pub deadline_misses: u64,
    /// Time of the last sample, `CLOCK_MONOTONIC` ns.
    pub last_sample_ns: u64,
    /// Time the current or last deadline miss was detected, ns (0 for none).
    pub last_deadline_miss_ns: u64,
    /// 1 while the channel is past its deadline.
    pub late: u8,
    /// 1 when a miss on this channel escalates to e-stop.
    pub critical: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 6],
}
crate::describe_struct!(ChannelHealth { name (text), rate_hz, deadline_ns, samples, gaps, deadline_misses, last_sample_ns, last_deadline_miss_ns, late, critical, _pad });

/// The supervisor's view of the deployment.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/SupervisorHealth/v1")]
pub struct SupervisorHealth {
    /// Sample header.
    pub header: Header,
    /// Number of valid process entries.
    pub process_len: u32,
    /// Number of valid channel entries.
    pub channel_len: u32,
    /// 1 while the supervisor holds the e-stop.
    pub estop: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
    /// Processes.
    pub processes: [ProcessHealth; MAX_PROCESSES],
    /// Channels.
    pub channels: [ChannelHealth; MAX_CHANNELS],
}
crate::describe_struct!(SupervisorHealth { header, process_len, channel_len, estop, _pad, processes [process_len], channels [channel_len] });
crate::impl_sample!(SupervisorHealth, "cairn/SupervisorHealth/v1");

impl Validate for SupervisorHealth {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("SupervisorHealth");
        let np = c.len("process_len", self.process_len, MAX_PROCESSES)?;
        let nc = c.len("channel_len", self.channel_len, MAX_CHANNELS)?;
        for (i, p) in self.processes[..np].iter().enumerate() {
            c.text("processes.name", &p.name)?;
            c.code("processes.state", Some(i), p.state, ProcessState::COUNT)?;
        }
        for ch in &self.channels[..nc] {
            c.text("channels.name", &ch.name)?;
            c.range("channels.rate_hz", ch.rate_hz, 0.0, 1.0e6)?;
        }
        Ok(())
    }
}

impl SupervisorHealth {
    /// The entry of process `name`, if present.
    pub fn process(&self, name: &str) -> Option<&ProcessHealth> {
        let n = (self.process_len as usize).min(MAX_PROCESSES);
        self.processes[..n].iter().find(|p| crate::text::as_str(&p.name) == Some(name))
    }

    /// The entry of channel `name`, if present.
    pub fn channel(&self, name: &str) -> Option<&ChannelHealth> {
        let n = (self.channel_len as usize).min(MAX_CHANNELS);
        self.channels[..n].iter().find(|c| crate::text::as_str(&c.name) == Some(name))
    }
}

/// Emergency stop: while `engaged` is 1 the motor-driver holds every motor in damping.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/EStop/v1")]
pub struct EStop {
    /// Sample header.
    pub header: Header,
    /// 1 to engage, 0 to release (re-arm).
    pub engaged: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
    /// Why, for the operator.
    pub reason: [u8; 64],
}
crate::describe_struct!(EStop { header, engaged, _pad, reason (text) });
crate::impl_sample!(EStop, "cairn/EStop/v1");

impl Validate for EStop {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("EStop");
        c.code("engaged", None, self.engaged, 2)?;
        c.text("reason", &self.reason)
    }
}

/// A request to the supervisor (`cairn` CLI or a test).
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/SupervisorRequest/v2")]
pub struct SupervisorRequest {
    /// Sample header.
    pub header: Header,
    /// Chosen by the requester; echoed in the reply.
    pub request_id: u64,
    /// [`SupervisorAction`] code.
    pub action: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
    /// The process acted on.
    pub process: [u8; PROCESS_NAME_CAPACITY],
    /// For a swap: the process that replaces `process`.
    pub replacement: [u8; PROCESS_NAME_CAPACITY],
    /// For a swap to a binary (`replacement` empty): the absolute path of the executable that
    /// replaces `process`'s, run with its arguments, environment and channels.
    pub executable: [u8; EXECUTABLE_PATH_CAPACITY],
}
crate::describe_struct!(SupervisorRequest { header, request_id, action, _pad, process (text), replacement (text), executable (text) });
crate::impl_sample!(SupervisorRequest, "cairn/SupervisorRequest/v2");

impl Validate for SupervisorRequest {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("SupervisorRequest");
        c.code("action", None, self.action, SupervisorAction::COUNT)?;
        c.text("process", &self.process)?;
        c.text("replacement", &self.replacement)?;
        c.text("executable", &self.executable)
    }
}

/// The supervisor's answer to a [`SupervisorRequest`].
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/SupervisorReply/v1")]
pub struct SupervisorReply {
    /// Sample header.
    pub header: Header,
    /// The request answered.
    pub request_id: u64,
    /// 1 when the request was carried out.
    pub ok: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
    /// What happened, or why not.
    pub message: [u8; 128],
}
crate::describe_struct!(SupervisorReply { header, request_id, ok, _pad, message (text) });
crate::impl_sample!(SupervisorReply, "cairn/SupervisorReply/v1");

impl Validate for SupervisorReply {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("SupervisorReply");
        c.code("ok", None, self.ok, 2)?;
        c.text("message", &self.message)
    }
}

/// Counts of one recorded channel.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/RecorderChannelStats/v1")]
pub struct RecorderChannelStats {
    /// Channel name.
    pub name: [u8; CHANNEL_NAME_CAPACITY],
    /// Samples received from shared memory.
    pub received: u64,
    /// Samples written to the MCAP file.
    pub written: u64,
    /// Samples lost before the recorder saw them (sequence jumps) or that failed to write.
    pub dropped: u64,
}
crate::describe_struct!(RecorderChannelStats { name (text), received, written, dropped });

/// The recorder's counts, published every second.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/RecorderStats/v1")]
pub struct RecorderStats {
    /// Sample header.
    pub header: Header,
    /// Bytes written to the file so far.
    pub bytes_written: u64,
    /// Time of the last flush to disk, `CLOCK_MONOTONIC` ns.
    pub last_flush_ns: u64,
    /// Number of valid channel entries.
    pub channel_len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Channels.
    pub channels: [RecorderChannelStats; MAX_CHANNELS],
}
crate::describe_struct!(RecorderStats { header, bytes_written, last_flush_ns, channel_len, _pad, channels [channel_len] });
crate::impl_sample!(RecorderStats, "cairn/RecorderStats/v1");

impl Validate for RecorderStats {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("RecorderStats");
        let n = c.len("channel_len", self.channel_len, MAX_CHANNELS)?;
        for ch in &self.channels[..n] {
            c.text("channels.name", &ch.name)?;
        }
        Ok(())
    }
}

impl RecorderStats {
    /// The entry of channel `name`, if present.
    pub fn channel(&self, name: &str) -> Option<&RecorderChannelStats> {
        let n = (self.channel_len as usize).min(MAX_CHANNELS);
        self.channels[..n].iter().find(|c| crate::text::as_str(&c.name) == Some(name))
    }
}

/// A synthetic sample for runtime tests and IPC benchmarks: a counter and a few values.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/Pulse/v1")]
pub struct Pulse {
    /// Sample header.
    pub header: Header,
    /// Samples published by this writer, including this one.
    pub counter: u64,
    /// Arbitrary values (finite).
    pub values: [f64; 8],
}
crate::describe_struct!(Pulse { header, counter, values });
crate::impl_sample!(Pulse, "cairn/Pulse/v1");

impl Validate for Pulse {
    fn validate(&self) -> Result<(), SampleValidateError> {
        Check::new("Pulse").all_finite("values", &self.values)
    }
}
