//! The supervisor's pure core: the process table (states, back-off, restart decisions), the
//! channel watches (deadlines, gaps, rates, writers) and the health sample built from them.
//!
//! Nothing here touches a process, a clock or shared memory: time comes in as `now_ns`, and
//! decisions go out as return values for the shell in `lib.rs` to carry out. That is what lets
//! the unit tests below drive every timing rule exactly.

use std::path::Path;

use shared_types::{text, ChannelSpec, Header, ProcessState, SupervisorHealth, MAX_PROCESSES, PROCESS_NAME_CAPACITY};

use crate::launch::{Launch, ProcessSpec, RestartMode};

/// Writers remembered per channel (for telling a replacement's samples from its predecessor's).
const WRITERS_REMEMBERED: usize = 4;

/// How a child ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitKind {
    /// Exited with this code.
    Code(i32),
    /// Killed by this signal.
    Signal(i32),
}

impl ExitKind {
    /// The code stored in health: the exit code, or minus the signal.
    pub fn as_health(self) -> i32 {
        match self {
            ExitKind::Code(c) => c,
            ExitKind::Signal(s) => -s,
        }
    }

    fn is_failure(self) -> bool {
        self != ExitKind::Code(0)
    }
}

/// A swap to a binary could not add the member that runs it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AddMemberError {
    /// The process replaced has no role, so nothing tells the controller which is active.
    #[error("`{process}` has no role: only a role's member can be swapped to a binary")]
    NoRole {
        /// The process.
        process: String,
    },
    /// The table holds as many processes as a health sample can.
    #[error("the deployment already has {capacity} processes, as many as health can report")]
    Full {
        /// [`MAX_PROCESSES`].
        capacity: usize,
    },
    /// The role's name leaves no room for the member's.
    #[error("the member's name `{name}` is longer than a process name may be")]
    NameTooLong {
        /// The name.
        name: String,
    },
}

/// What the shell must do after a process exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitDecision {
    /// It was being stopped on purpose; nothing to do.
    Stopped,
    /// Restart it at this time.
    RestartAt(u64),
    /// Do not restart it (policy or restart limit).
    GiveUp,
}

/// One process of the deployment.
#[derive(Debug, Clone)]
pub struct ProcessSlot {
    /// The launch entry.
    pub spec: ProcessSpec,
    /// Lifecycle state.
    pub state: ProcessState,
    /// Current pid.
    pub pid: Option<u32>,
    /// When the current instance was spawned, ns.
    pub started_ns: u64,
    /// Restarts so far.
    pub restarts: u32,
    /// Next back-off, ns.
    pub backoff_ns: u64,
    /// When a backing-off process is due to start, ns.
    pub next_start_ns: u64,
    /// Last exit status for health.
    pub last_exit: i32,
    /// Active member of its role.
    pub active: bool,
    /// Being stopped on purpose: SIGKILL is due at this time.
    pub kill_at_ns: Option<u64>,
    /// Deadline misses on its channels.
    pub deadline_misses: u64,
    /// Last deadline miss, ns.
    pub last_deadline_miss_ns: u64,
}

/// One watched channel.
#[derive(Debug, Clone)]
pub struct ChannelWatch {
    /// Registry entry.
    pub spec: &'static ChannelSpec,
    /// Deadline, ns.
    pub deadline_ns: u64,
    /// A miss engages the e-stop.
    pub critical: bool,
    /// Indices of the processes that publish it.
    pub owners: Vec<usize>,
    /// Arrival time of the last sample (supervisor clock), ns; 0 before the first.
    pub last_sample_ns: u64,
    /// Samples seen.
    pub samples: u64,
    /// Samples lost (sequence jumps of one writer).
    pub gaps: u64,
    /// Deadline misses.
    pub misses: u64,
    /// Past the deadline now.
    pub late: bool,
    /// Detection time of the last miss, ns.
    pub last_miss_ns: u64,
    /// Recently seen writers and the last sequence number of each.
    pub writers: Vec<(u64, u64)>,
    window_samples: u64,
    window_start_ns: u64,
    rate_hz: f64,
}

/// A change the shell should know about (log, publish health at once, escalate).
#[derive(Debug, Clone, PartialEq)]
pub enum WatchEvent {
    /// The channel passed its deadline.
    Missed {
        /// Channel index.
        channel: usize,
        /// When the sample was due, ns.
        due_ns: u64,
        /// It is critical.
        critical: bool,
    },
    /// Samples arrive again after a miss.
    Recovered {
        /// Channel index.
        channel: usize,
    },
}

/// The process table and channel watches.
#[derive(Debug, Clone)]
pub struct Table {
    /// Processes in launch order.
    pub processes: Vec<ProcessSlot>,
    /// Watched channels.
    pub channels: Vec<ChannelWatch>,
}

impl Table {
    /// A table for `launch`, every process stopped.
    pub fn new(launch: &Launch) -> Self {
        let mut table = Self { processes: Vec::with_capacity(launch.processes.len()), channels: Vec::new() };
        for (i, spec) in launch.processes.iter().enumerate() {
            let role_taken = spec.entry.role.as_ref().is_some_and(|r| {
                launch.processes[..i].iter().any(|p| p.entry.autostart && p.entry.role.as_ref() == Some(r))
            });
            table.add(spec.clone(), spec.entry.autostart && !role_taken);
        }
        table
    }

    /// Appends `spec`, stopped, and its channels' watches; returns its index.
    fn add(&mut self, spec: ProcessSpec, active: bool) -> usize {
        let i = self.processes.len();
        for w in &spec.publishes {
            match self.channels.iter_mut().find(|c| c.spec.name == w.channel.name) {
                Some(c) => {
                    c.owners.push(i);
                    // The tightest deadline any owner gives; 0 is none.
                    c.deadline_ns = match (c.deadline_ns, w.deadline_ns) {
                        (0, d) | (d, 0) => d,
                        (a, b) => a.min(b),
                    };
                    c.critical |= w.critical;
                }
                None => self.channels.push(ChannelWatch {
                    spec: w.channel,
                    deadline_ns: w.deadline_ns,
                    critical: w.critical,
                    owners: vec![i],
                    last_sample_ns: 0,
                    samples: 0,
                    gaps: 0,
                    misses: 0,
                    late: false,
                    last_miss_ns: 0,
                    writers: Vec::with_capacity(WRITERS_REMEMBERED),
                    window_samples: 0,
                    window_start_ns: 0,
                    rate_hz: 0.0,
                }),
            }
        }
        self.processes.push(ProcessSlot {
            backoff_ns: secs(spec.entry.restart_policy().initial_backoff_s),
            spec,
            state: ProcessState::Stopped,
            pid: None,
            started_ns: 0,
            restarts: 0,
            next_start_ns: 0,
            last_exit: 0,
            active,
            kill_at_ns: None,
            deadline_misses: 0,
            last_deadline_miss_ns: 0,
        });
        i
    }

    /// The member of `like`'s role that runs `executable` with `like`'s arguments, environment
    /// and channels (the end of a swap to a binary): one added before, stopped, or a new one,
    /// `ROLE-binK`, added stopped and inactive.
    pub fn member_running(&mut self, like: usize, executable: &Path) -> Result<usize, AddMemberError> {
        let spec = &self.processes[like].spec;
        let role = spec.entry.role.clone().ok_or_else(|| AddMemberError::NoRole { process: spec.entry.name.clone() })?;
        let same = |p: &ProcessSlot| p.spec.entry.role.as_deref() == Some(role.as_str()) && p.spec.executable.as_deref() == Some(executable) && p.spec.entry.args == spec.entry.args && p.spec.entry.env == spec.entry.env;
        if let Some(j) = self.processes.iter().position(|p| same(p) && p.pid.is_none()) {
            return Ok(j);
        }
        if self.processes.len() >= MAX_PROCESSES {
            return Err(AddMemberError::Full { capacity: MAX_PROCESSES });
        }
        let name = (1..).map(|k| format!("{role}-bin{k}")).find(|n| self.process_index(n).is_none()).expect("a free name");
        if name.len() >= PROCESS_NAME_CAPACITY {
            return Err(AddMemberError::NameTooLong { name });
        }
        let mut added = spec.clone();
        added.entry.name = name;
        added.entry.command = executable.display().to_string();
        added.entry.autostart = false;
        added.executable = Some(executable.to_path_buf());
        Ok(self.add(added, false))
    }

    /// Index of the process called `name`.
    pub fn process_index(&self, name: &str) -> Option<usize> {
        self.processes.iter().position(|p| p.spec.entry.name == name)
    }

    /// The two ends of a hot-swap: `from` names a process or a role (its active member), `to`
    /// a process or, within the role of `from`, a member by its name less the role's prefix
    /// (`planner` to `astar`: `planner-astar`). `None` for an end that matches nothing.
    pub fn swap_ends(&self, from: &str, to: &str) -> (Option<usize>, Option<usize>) {
        let role_of = |i: usize| self.processes[i].spec.entry.role.as_deref();
        let old = self.process_index(from).or_else(|| (0..self.processes.len()).find(|&i| role_of(i) == Some(from) && self.processes[i].active));
        let new = self.process_index(to).or_else(|| {
            let role = old.and_then(role_of)?;
            self.process_index(&format!("{role}-{to}")).filter(|&j| role_of(j) == Some(role))
        });
        (old, new)
    }

    /// Records that process `i` was spawned as `pid` at `now_ns`.
    pub fn on_spawned(&mut self, i: usize, pid: u32, now_ns: u64, is_restart: bool) {
        let p = &mut self.processes[i];
        p.pid = Some(pid);
        p.started_ns = now_ns;
        p.kill_at_ns = None;
        if is_restart {
            p.restarts += 1;
        }
        p.state = if p.spec.publishes.iter().any(|w| w.at_start) { ProcessState::Starting } else { ProcessState::Running };
    }

    /// Records that process `i`, which another manager (systemd) starts, is watched from
    /// `now_ns`: it runs once each of its channels carries a sample stamped at or after then
    /// (with no pid known, the stamp is what tells its samples from a predecessor's history).
    pub fn on_adopted(&mut self, i: usize, now_ns: u64) {
        let p = &mut self.processes[i];
        p.started_ns = now_ns;
        p.state = if p.spec.publishes.iter().any(|w| w.at_start) { ProcessState::Starting } else { ProcessState::Running };
    }

    /// Records that process `i` exited at `now_ns` and decides what follows.
    pub fn on_exit(&mut self, i: usize, exit: ExitKind, now_ns: u64) -> ExitDecision {
        let p = &mut self.processes[i];
        p.pid = None;
        p.last_exit = exit.as_health();
        if p.kill_at_ns.take().is_some() {
            p.state = ProcessState::Stopped;
            return ExitDecision::Stopped;
        }
        let policy = p.spec.entry.restart_policy();
        let wants_restart = match policy.policy {
            RestartMode::Always => true,
            RestartMode::OnFailure => exit.is_failure(),
            RestartMode::Never => false,
        };
        if !wants_restart || (policy.max_restarts > 0 && p.restarts >= policy.max_restarts) {
            p.state = ProcessState::Failed;
            return ExitDecision::GiveUp;
        }
        if now_ns.saturating_sub(p.started_ns) >= secs(policy.stable_after_s) {
            p.backoff_ns = secs(policy.initial_backoff_s);
        }
        p.state = ProcessState::BackingOff;
        p.next_start_ns = now_ns + p.backoff_ns;
        p.backoff_ns = (p.backoff_ns * 2).min(secs(policy.max_backoff_s));
        ExitDecision::RestartAt(p.next_start_ns)
    }

    /// Processes due to (re)start at `now_ns`.
    pub fn due_restarts(&self, now_ns: u64) -> impl Iterator<Item = usize> + '_ {
        self.processes.iter().enumerate().filter(move |(_, p)| p.state == ProcessState::BackingOff && p.next_start_ns <= now_ns).map(|(i, _)| i)
    }

    /// Marks process `i` as being stopped on purpose; returns its pid if it runs. SIGKILL is due
    /// at `now_ns` + its stop timeout.
    pub fn begin_stop(&mut self, i: usize, now_ns: u64) -> Option<u32> {
        let p = &mut self.processes[i];
        match p.pid {
            Some(pid) => {
                p.kill_at_ns = Some(now_ns + secs(p.spec.entry.stop_timeout_s()));
                Some(pid)
            }
            None => {
                p.state = ProcessState::Stopped;
                None
            }
        }
    }

    /// Processes being stopped whose SIGKILL is due.
    pub fn due_kills(&self, now_ns: u64) -> impl Iterator<Item = u32> + '_ {
        self.processes.iter().filter(move |p| p.kill_at_ns.is_some_and(|t| t <= now_ns)).filter_map(|p| p.pid)
    }

    /// Records a sample on channel `c` that arrived at `now_ns`.
    pub fn on_sample(&mut self, c: usize, h: &Header, now_ns: u64) -> Option<WatchEvent> {
        let ch = &mut self.channels[c];
        ch.samples += 1;
        ch.window_samples += 1;
        ch.last_sample_ns = now_ns;
        match ch.writers.iter_mut().find(|(w, _)| *w == h.writer_id) {
            Some((_, last_seq)) => {
                if h.seq > *last_seq + 1 {
                    ch.gaps += h.seq - *last_seq - 1;
                }
                *last_seq = h.seq;
            }
            None => {
                if ch.writers.len() == WRITERS_REMEMBERED {
                    ch.writers.remove(0);
                }
                ch.writers.push((h.writer_id, h.seq));
            }
        }
        // A sample written by the owner's instance (its pid is in the writer id) shows that
        // owner publishes. Stamps cannot tell: in a lockstep deployment they are simulated
        // time, behind the wall clock the start is taken on.
        for k in 0..self.channels[c].owners.len() {
            let o = self.channels[c].owners[k];
            let p = &mut self.processes[o];
            if p.state == ProcessState::Starting && (p.pid == Some(cairn_runtime::writer_pid(h.writer_id)) || h.stamp_ns >= p.started_ns) {
                let all_seen = p.spec.publishes.iter().filter(|w| w.at_start).all(|w| {
                    self.channels.iter().find(|c| c.spec.name == w.channel.name).is_some_and(|c| c.last_sample_ns >= p.started_ns)
                });
                if all_seen {
                    p.state = ProcessState::Running;
                }
            }
        }
        let ch = &mut self.channels[c];
        if ch.late {
            ch.late = false;
            return Some(WatchEvent::Recovered { channel: c });
        }
        None
    }

    /// Whether channel `c` is held to its deadline now: it has one, it has carried samples, and
    /// one of its publishers is meant to be running (not stopped on purpose, not given up on).
    fn armed(&self, c: usize) -> bool {
        let ch = &self.channels[c];
        ch.deadline_ns > 0
            && ch.last_sample_ns > 0
            && ch.owners.iter().any(|&o| {
                let p = &self.processes[o];
                p.kill_at_ns.is_none() && matches!(p.state, ProcessState::Running | ProcessState::BackingOff | ProcessState::Starting)
            })
    }

    /// The earliest time a watched channel can miss its deadline, if any is armed and on time.
    pub fn next_deadline_ns(&self) -> Option<u64> {
        (0..self.channels.len())
            .filter(|&c| self.armed(c) && !self.channels[c].late)
            .map(|c| self.channels[c].last_sample_ns + self.channels[c].deadline_ns)
            .min()
    }

    /// Checks every deadline at `now_ns`; a channel misses once per late episode.
    pub fn check_deadlines(&mut self, now_ns: u64, events: &mut Vec<WatchEvent>) {
        for c in 0..self.channels.len() {
            if !self.armed(c) || self.channels[c].late {
                continue;
            }
            let ch = &mut self.channels[c];
            let due_ns = ch.last_sample_ns + ch.deadline_ns;
            if now_ns > due_ns {
                ch.late = true;
                ch.misses += 1;
                ch.last_miss_ns = now_ns;
                for k in 0..self.channels[c].owners.len() {
                    let p = &mut self.processes[self.channels[c].owners[k]];
                    p.deadline_misses += 1;
                    p.last_deadline_miss_ns = now_ns;
                }
                events.push(WatchEvent::Missed { channel: c, due_ns, critical: self.channels[c].critical });
            }
        }
    }

    /// Updates each channel's rate at `now_ns` (call at each periodic health). A rate is measured
    /// over at least one second and three nominal periods, so a 1 Hz channel does not read as
    /// 0 or 10 Hz at a 10 Hz health rate.
    pub fn roll_rates(&mut self, now_ns: u64) {
        for ch in &mut self.channels {
            let min_window_ns = if ch.spec.rate_hz > 0.0 { 1_000_000_000u64.max((3e9 / ch.spec.rate_hz) as u64) } else { 1_000_000_000 };
            let dt = now_ns.saturating_sub(ch.window_start_ns);
            if ch.window_start_ns == 0 {
                ch.window_start_ns = now_ns;
                ch.window_samples = 0;
            } else if dt >= min_window_ns {
                ch.rate_hz = ch.window_samples as f64 * 1e9 / dt as f64;
                ch.window_samples = 0;
                ch.window_start_ns = now_ns;
            }
        }
    }

    /// Whether every channel of process `i` has carried a sample, stamped at or after `since_ns`,
    /// from a writer not in `old_writers` (a hot-swap replacement publishing on its own).
    pub fn publishes_as_new_writer(&self, i: usize, since_ns: u64, old_writers: &[(usize, u64)]) -> bool {
        self.processes[i].spec.publishes.iter().all(|w| {
            let Some(c) = self.channels.iter().position(|c| c.spec.name == w.channel.name) else { return false };
            let ch = &self.channels[c];
            ch.last_sample_ns >= since_ns && ch.writers.iter().any(|(id, _)| !old_writers.contains(&(c, *id)))
        })
    }

    /// Writers currently known on the channels of process `i`.
    pub fn writers_of(&self, i: usize) -> Vec<(usize, u64)> {
        let mut out = Vec::new();
        for w in &self.processes[i].spec.publishes {
            if let Some(c) = self.channels.iter().position(|c| c.spec.name == w.channel.name) {
                out.extend(self.channels[c].writers.iter().map(|(id, _)| (c, *id)));
            }
        }
        out
    }

    /// Writes the health of every process and channel into `h` (header left to the publisher).
    pub fn fill_health(&self, estop: bool, h: &mut SupervisorHealth) {
        h.process_len = self.processes.len().min(h.processes.len()) as u32;
        h.channel_len = self.channels.len().min(h.channels.len()) as u32;
        h.estop = u8::from(estop);
        for (dst, p) in h.processes.iter_mut().zip(&self.processes) {
            text::set(&mut dst.name, &p.spec.entry.name);
            dst.state = p.state.code();
            dst.active = u8::from(p.active);
            dst.pid = p.pid.unwrap_or(0);
            dst.restarts = p.restarts;
            dst.last_exit = p.last_exit;
            dst.deadline_misses = p.deadline_misses;
            dst.last_deadline_miss_ns = p.last_deadline_miss_ns;
        }
        for (dst, c) in h.channels.iter_mut().zip(&self.channels) {
            text::set(&mut dst.name, c.spec.name);
            dst.rate_hz = c.rate_hz;
            dst.deadline_ns = c.deadline_ns;
            dst.samples = c.samples;
            dst.gaps = c.gaps;
            dst.deadline_misses = c.misses;
            dst.last_sample_ns = c.last_sample_ns;
            dst.last_deadline_miss_ns = c.last_miss_ns;
            dst.late = u8::from(c.late);
            dst.critical = u8::from(c.critical);
        }
    }
}

fn secs(s: f64) -> u64 {
    (s * 1e9) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::launch::LaunchFile;
    use std::path::Path;

    const MS: u64 = 1_000_000;

    fn table(extra: &str) -> Table {
        table_of(&format!(
            "deployment = \"t\"\n[[process]]\nname = \"fast\"\ncommand = \"/bin/true\"\n{extra}\n[[process.publishes]]\nchannel = \"test/pulse_fast\"\n[[process]]\nname = \"quiet\"\ncommand = \"/bin/true\"\n"
        ))
    }

    fn table_of(text: &str) -> Table {
        let file: LaunchFile = cairn_runtime::config::parse(text, Path::new("t.toml")).unwrap();
        Table::new(&Launch::resolve(file, Path::new("t.toml"), &[]).unwrap())
    }

    fn header(seq: u64, stamp_ns: u64) -> Header {
        Header { stamp_ns, seq, writer_id: 7 }
    }

    #[test]
    fn a_swap_is_named_by_processes_or_by_role_and_member() {
        let role = |name: &str, autostart: bool| format!("[[process]]\nname = \"{name}\"\ncommand = \"/bin/true\"\nrole = \"planner\"\nautostart = {autostart}\n");
        let t = table(&format!("\n{}{}", role("planner-astar", true), role("planner-xgait", false)));
        let (astar, xgait) = (t.process_index("planner-astar"), t.process_index("planner-xgait"));
        assert!(astar.is_some() && xgait.is_some());
        assert_eq!(t.swap_ends("planner", "xgait"), (astar, xgait), "the role's active member to a member");
        assert_eq!(t.swap_ends("planner-astar", "planner-xgait"), (astar, xgait), "by process names");
        assert_eq!(t.swap_ends("planner", "fast"), (astar, t.process_index("fast")), "a process of another role is found; the caller refuses it");
        assert_eq!(t.swap_ends("planner", "dstar"), (astar, None));
        assert_eq!(t.swap_ends("mapper", "xgait"), (None, None));
    }

    #[test]
    fn a_swap_to_a_binary_adds_a_member_like_the_active_one_once_and_reuses_it() {
        let planner = "[[process]]\nname = \"planner-astar\"\ncommand = \"/bin/true\"\nargs = [\"--config\", \"p.toml\"]\nrole = \"planner\"\n[[process.publishes]]\nchannel = \"test/pulse_slow\"\nat_start = false\n";
        let mut t = table(&format!("\n{planner}"));
        let astar = t.process_index("planner-astar").unwrap();
        let watched = |t: &Table| t.channels.iter().find(|c| c.spec.name == "test/pulse_slow").unwrap().owners.clone();
        let j = t.member_running(astar, Path::new("/bin/sh")).unwrap();
        let added = &t.processes[j];
        assert_eq!(added.spec.entry.name, "planner-bin1");
        assert_eq!((added.spec.executable.as_deref(), added.spec.entry.args.as_slice()), (Some(Path::new("/bin/sh")), ["--config".to_string(), "p.toml".to_string()].as_slice()));
        assert_eq!((added.state, added.active, added.spec.entry.role.as_deref()), (ProcessState::Stopped, false, Some("planner")));
        assert_eq!(watched(&t), [astar, j], "the added member's plans are watched as its model's");
        assert_eq!(t.member_running(astar, Path::new("/bin/sh")), Ok(j), "the same binary again: the same member");
        t.on_spawned(j, 99, 0, false);
        assert_eq!(t.member_running(astar, Path::new("/bin/sh")).map(|k| t.processes[k].spec.entry.name.clone()), Ok("planner-bin2".into()), "the member runs: another");
        assert_eq!(t.member_running(t.process_index("fast").unwrap(), Path::new("/bin/sh")), Err(AddMemberError::NoRole { process: "fast".into() }));
        while t.processes.len() < MAX_PROCESSES {
            let k = t.member_running(astar, Path::new("/bin/sh")).unwrap();
            t.on_spawned(k, 100 + k as u32, 0, false);
        }
        assert_eq!(t.member_running(astar, Path::new("/bin/sh")), Err(AddMemberError::Full { capacity: MAX_PROCESSES }));
    }

    #[test]
    fn a_channel_not_waited_for_at_start_still_tells_that_a_swap_is_ready() {
        let planner = |name: &str, autostart: bool| format!("[[process]]\nname = \"{name}\"\ncommand = \"/bin/true\"\nrole = \"planner\"\nautostart = {autostart}\n[[process.publishes]]\nchannel = \"test/pulse_slow\"\nat_start = false\n");
        let mut t = table_of(&format!("deployment = \"t\"\n{}{}", planner("planner-a", true), planner("planner-b", false)));
        let (a, b) = (t.process_index("planner-a").unwrap(), t.process_index("planner-b").unwrap());
        let c = t.channels.iter().position(|c| c.spec.name == "test/pulse_slow").unwrap();
        let sample = |pid: u32, seq: u64, stamp_ns: u64| Header { stamp_ns, seq, writer_id: cairn_runtime::writer_id_for(pid, 1) };
        t.on_spawned(a, 20, 1000, false);
        assert_eq!(t.processes[a].state, ProcessState::Running, "not waited for at start");
        t.on_sample(c, &sample(20, 1, 1500), 1500);
        let old_writers = t.writers_of(a);
        t.on_spawned(b, 21, 2000, false);
        assert!(!t.publishes_as_new_writer(b, 2000, &old_writers), "b has not published");
        t.on_sample(c, &sample(20, 2, 2100), 2100);
        assert!(!t.publishes_as_new_writer(b, 2000, &old_writers), "a sample of the old planner");
        t.on_sample(c, &sample(21, 1, 2200), 2200);
        assert!(t.publishes_as_new_writer(b, 2000, &old_writers), "b's first sample");
    }

    #[test]
    fn a_process_runs_once_its_channels_carry_samples() {
        let mut t = table("");
        t.on_spawned(0, 10, 1000, false);
        t.on_spawned(1, 11, 1000, false);
        assert_eq!(t.processes[0].state, ProcessState::Starting);
        assert_eq!(t.processes[1].state, ProcessState::Running, "a process with no channels runs at once");
        t.on_sample(0, &header(1, 999), 1500);
        assert_eq!(t.processes[0].state, ProcessState::Starting, "a sample stamped before the start is not from this instance");
        t.on_sample(0, &header(2, 1600), 1700);
        assert_eq!(t.processes[0].state, ProcessState::Running);
    }

    #[test]
    fn an_adopted_process_runs_once_it_publishes_and_is_held_to_its_deadline() {
        let file: LaunchFile = cairn_runtime::config::parse(
            "deployment = \"t\"\nspawn = false\n[[process]]\nname = \"fast\"\n[[process.publishes]]\nchannel = \"test/pulse_fast\"\ncritical = true\n",
            Path::new("t.toml"),
        )
        .unwrap();
        let mut t = Table::new(&Launch::resolve(file, Path::new("t.toml"), &[]).unwrap());
        t.on_adopted(0, 1000);
        assert_eq!((t.processes[0].state, t.processes[0].pid), (ProcessState::Starting, None));
        t.on_sample(0, &header(1, 999), 1500);
        assert_eq!(t.processes[0].state, ProcessState::Starting, "history from before the supervisor started is not the running instance");
        t.on_sample(0, &header(2, 1600), 1700);
        assert_eq!(t.processes[0].state, ProcessState::Running);
        let mut ev = Vec::new();
        t.check_deadlines(1700 + 2 * MS + 1, &mut ev);
        assert_eq!(ev, vec![WatchEvent::Missed { channel: 0, due_ns: 1700 + 2 * MS, critical: true }], "a watched process that stops publishing escalates");
    }

    #[test]
    fn a_deadline_miss_is_reported_once_and_recovers_on_the_next_sample() {
        let mut t = table("");
        t.on_spawned(0, 10, 0, false);
        t.on_sample(0, &header(1, 1), 10 * MS);
        assert_eq!(t.next_deadline_ns(), Some(12 * MS));
        let mut ev = Vec::new();
        t.check_deadlines(12 * MS, &mut ev);
        assert!(ev.is_empty(), "exactly at the deadline is on time");
        t.check_deadlines(12 * MS + 1, &mut ev);
        assert_eq!(ev, vec![WatchEvent::Missed { channel: 0, due_ns: 12 * MS, critical: false }]);
        t.check_deadlines(20 * MS, &mut ev);
        assert_eq!(ev.len(), 1, "one report per late episode");
        assert_eq!(t.next_deadline_ns(), None);
        assert_eq!(t.on_sample(0, &header(2, 2), 21 * MS), Some(WatchEvent::Recovered { channel: 0 }));
        assert_eq!((t.channels[0].misses, t.processes[0].deadline_misses), (1, 1));
    }

    #[test]
    fn sequence_jumps_count_as_gaps_and_a_new_writer_does_not() {
        let mut t = table("");
        t.on_sample(0, &header(1, 1), 1);
        t.on_sample(0, &header(5, 2), 2);
        assert_eq!(t.channels[0].gaps, 3);
        t.on_sample(0, &Header { stamp_ns: 3, seq: 1, writer_id: 8 }, 3);
        assert_eq!(t.channels[0].gaps, 3);
    }

    #[test]
    fn back_off_doubles_up_to_its_cap_and_resets_after_a_stable_run() {
        let mut t = table("restart = { initial_backoff_s = 0.05, max_backoff_s = 0.15, stable_after_s = 1.0 }");
        t.on_spawned(0, 10, 0, false);
        assert_eq!(t.on_exit(0, ExitKind::Signal(9), 10 * MS), ExitDecision::RestartAt(60 * MS));
        assert_eq!(t.due_restarts(59 * MS).count(), 0);
        assert_eq!(t.due_restarts(60 * MS).collect::<Vec<_>>(), vec![0]);
        t.on_spawned(0, 11, 60 * MS, true);
        assert_eq!(t.on_exit(0, ExitKind::Code(1), 70 * MS), ExitDecision::RestartAt(170 * MS));
        t.on_spawned(0, 12, 170 * MS, true);
        assert_eq!(t.on_exit(0, ExitKind::Code(1), 180 * MS), ExitDecision::RestartAt(330 * MS), "capped at 0.15 s");
        t.on_spawned(0, 13, 330 * MS, true);
        assert_eq!(t.on_exit(0, ExitKind::Code(1), 2000 * MS), ExitDecision::RestartAt(2050 * MS), "reset after a stable run");
        assert_eq!(t.processes[0].restarts, 3);
        assert_eq!(t.processes[0].last_exit, 1);
    }

    #[test]
    fn restart_limits_and_policies_are_obeyed() {
        let mut t = table("restart = { policy = \"on-failure\", max_restarts = 1 }");
        t.on_spawned(0, 10, 0, false);
        assert_eq!(t.on_exit(0, ExitKind::Code(0), 1), ExitDecision::GiveUp, "a clean exit is not a failure");
        t.on_spawned(0, 11, 2, false);
        assert!(matches!(t.on_exit(0, ExitKind::Code(3), 3), ExitDecision::RestartAt(_)));
        t.on_spawned(0, 12, 4, true);
        assert_eq!(t.on_exit(0, ExitKind::Signal(11), 5), ExitDecision::GiveUp, "restart limit reached");
        assert_eq!(t.processes[0].state, ProcessState::Failed);
    }

    #[test]
    fn a_process_stopped_on_purpose_is_not_restarted_nor_held_to_deadlines() {
        let mut t = table("");
        t.on_spawned(0, 10, 0, false);
        t.on_sample(0, &header(1, 1), MS);
        assert_eq!(t.begin_stop(0, 2 * MS), Some(10));
        assert_eq!(t.due_kills(2 * MS + 1_999_999_999).count(), 0);
        assert_eq!(t.due_kills(2 * MS + 2_000_000_000).collect::<Vec<_>>(), vec![10]);
        let mut ev = Vec::new();
        t.check_deadlines(100 * MS, &mut ev);
        assert!(ev.is_empty());
        assert_eq!(t.on_exit(0, ExitKind::Signal(15), 3 * MS), ExitDecision::Stopped);
        assert_eq!(t.processes[0].state, ProcessState::Stopped);
    }

    #[test]
    fn health_reflects_the_table() {
        let mut t = table("");
        t.on_spawned(0, 10, 0, false);
        t.roll_rates(1);
        for i in 0..100u64 {
            t.on_sample(0, &header(i + 1, i + 2), 1 + (i + 1) * MS);
        }
        t.roll_rates(1 + 100 * MS);
        assert_eq!(t.channels[0].rate_hz, 0.0, "a window shorter than a second gives no rate yet");
        for i in 100..1000u64 {
            t.on_sample(0, &header(i + 1, i + 2), 1 + (i + 1) * MS);
        }
        t.roll_rates(1 + 1000 * MS);
        let mut h: SupervisorHealth = bytemuck::Zeroable::zeroed();
        t.fill_health(true, &mut h);
        assert_eq!((h.process_len, h.channel_len, h.estop), (2, 1, 1));
        assert_eq!(h.process("fast").unwrap().pid, 10);
        let ch = h.channel("test/pulse_fast").unwrap();
        assert!((ch.rate_hz - 1000.0).abs() < 1e-6, "{}", ch.rate_hz);
        assert_eq!(ch.samples, 1000);
        assert!(shared_types::Validate::validate(&h).is_ok());
    }
}
