//! Real-time setup where the machine permits it: locked memory, `SCHED_FIFO`, CPU affinity.
//!
//! Each step that the system refuses (no privilege, no such CPU) becomes a warning in the
//! returned report rather than a failure: a laptop run and a CI run must still work, and the
//! report says plainly that the loop is not real-time there.

use serde::Deserialize;

/// Real-time settings of one process (the `[realtime]` table of its config).
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeConfig {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`, so page faults cannot stall the loop.
    pub lock_memory: bool,
    /// `SCHED_FIFO` priority 1..=99; none keeps the default scheduler.
    pub fifo_priority: Option<u8>,
    /// CPUs to pin the process to; empty leaves the affinity alone.
    pub cpu_affinity: Vec<usize>,
}

/// What the setup achieved.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RealtimeReport {
    /// Steps applied.
    pub applied: Vec<String>,
    /// Steps refused, with the reason.
    pub warnings: Vec<String>,
}

impl RealtimeReport {
    /// Logs each step applied (info) and refused (warning).
    pub fn log(&self) {
        for a in &self.applied {
            tracing::info!("real-time: {a}");
        }
        for w in &self.warnings {
            tracing::warn!("real-time: {w}");
        }
    }
}

/// Applies `config` to the calling process and reports what held.
pub fn apply(config: &RealtimeConfig) -> RealtimeReport {
    let mut report = RealtimeReport::default();
    let errno = || std::io::Error::last_os_error();
    if config.lock_memory {
        // SAFETY: plain system call without pointers.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            report.applied.push("memory locked (mlockall)".into());
        } else {
            report.warnings.push(format!("mlockall refused ({}): page faults may stall the loop", errno()));
        }
    }
    if let Some(prio) = config.fifo_priority {
        if !(1..=99).contains(&prio) {
            report.warnings.push(format!("fifo_priority {prio} is outside 1..=99: scheduler left alone"));
        } else {
            let param = libc::sched_param { sched_priority: i32::from(prio) };
            // SAFETY: `param` is a valid pointer for the call.
            // Reset on fork: children a real-time process starts (the supervisor's) choose their
            // own scheduling instead of inheriting this one.
            if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, &param) } == 0 {
                report.applied.push(format!("SCHED_FIFO priority {prio}"));
            } else {
                report.warnings.push(format!("SCHED_FIFO refused ({}): running with the default scheduler", errno()));
            }
        }
    }
    if !config.cpu_affinity.is_empty() {
        // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
        let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
        for &cpu in &config.cpu_affinity {
            // SAFETY: CPU_SET bounds-checks against the set size.
            unsafe { libc::CPU_SET(cpu, &mut set) };
        }
        // SAFETY: `set` is valid for its size.
        if unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) } == 0 {
            report.applied.push(format!("pinned to CPUs {:?}", config.cpu_affinity));
        } else {
            report.warnings.push(format!("CPU affinity {:?} refused ({})", config.cpu_affinity, errno()));
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_request_is_a_warning_not_a_failure() {
        let r = apply(&RealtimeConfig { lock_memory: false, fifo_priority: Some(0), cpu_affinity: vec![] });
        assert!(r.applied.is_empty());
        assert_eq!(r.warnings.len(), 1);
        assert!(r.warnings[0].contains("outside 1..=99"));
        let r = apply(&RealtimeConfig { cpu_affinity: vec![1000], ..Default::default() });
        assert!(r.warnings[0].contains("refused"), "{:?}", r);
    }
}
