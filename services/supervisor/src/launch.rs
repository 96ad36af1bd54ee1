//! Launch files (`deploy/launch/*.toml`): which processes a deployment runs, how they restart,
//! which channels each must publish and by when, and what is critical.
//!
//! Loading resolves every command to an executable and every channel name against the registry,
//! so a typo fails at start with the key that holds it, not at the first restart.
//!
//! `spawn = false` makes the supervisor a watcher only: another manager (systemd, with the units
//! of `deploy/systemd/`) starts and restarts the processes, and the launch file lists just what
//! to watch. The keys that only say how to start a process are then refused, naming them, so a
//! launch file never promises a restart policy nobody carries out.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use cairn_runtime::config::{self, ConfigLoadError, ConfigValueError, ValidateConfig};
use serde::Deserialize;
use shared_types::ChannelSpec;

/// A launch file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    /// Deployment name (iceoryx2 prefix); `CAIRN_DEPLOYMENT` overrides it.
    pub deployment: String,
    /// Rate of the periodic health sample, Hz (misses and state changes publish at once too).
    #[serde(default = "default_health_rate_hz")]
    pub health_rate_hz: f64,
    /// Period of child reaping, restart scheduling and dead-node scans, s. 5 ms keeps the
    /// time from a death to its notice far below the 100 ms the brief allows.
    #[serde(default = "default_housekeeping_period_s")]
    pub housekeeping_period_s: f64,
    /// How long a hot-swap waits for the replacement to publish every channel before it is
    /// abandoned, s.
    #[serde(default = "default_swap_timeout_s")]
    pub swap_timeout_s: f64,
    /// Period of the scan for dead nodes the supervisor did not start (their stale shared
    /// memory is removed), s.
    #[serde(default = "default_dead_node_scan_period_s")]
    pub dead_node_scan_period_s: f64,
    /// Period at which the e-stop state is repeated, s (a restarted motor-driver learns it
    /// within one period).
    #[serde(default = "default_estop_period_s")]
    pub estop_period_s: f64,
    /// Start each autostart process only once the one before it runs (publishes every channel
    /// it must), or `start_timeout_s` has passed: a motor-driver then finds the simulator's
    /// motors answering. False starts them all at once.
    #[serde(default = "default_true")]
    pub ordered_start: bool,
    /// Longest wait for a process to run before the next is started anyway, s.
    #[serde(default = "default_start_timeout_s")]
    pub start_timeout_s: f64,
    /// Whether the supervisor starts, restarts and stops the processes (true, the default), or
    /// only watches them (false: systemd owns them, `deploy/systemd/`). Watching is the same
    /// either way: each process's channels are held to their deadlines and a critical miss
    /// engages the e-stop; without spawning, nothing is started, restarted, stopped or swapped,
    /// those requests are refused, and a process is known only by the channels it publishes.
    #[serde(default = "default_true")]
    pub spawn: bool,
    /// Real-time setup of the supervisor itself (`[realtime]`: `lock_memory`, `fifo_priority`,
    /// `cpu_affinity`); a deadline is only noticed as promptly as the supervisor is scheduled.
    #[serde(default)]
    pub realtime: cairn_runtime::rt::RealtimeConfig,
    /// Where each spawned process's stdout and stderr go: `<log_dir>/<name>.log`, appended to
    /// (a restart's output follows the output of the instance before it). Relative to the
    /// supervisor's working directory, as the processes' arguments are. Unset (the default):
    /// the children share the supervisor's own stdout and stderr.
    #[serde(default)]
    pub log_dir: Option<PathBuf>,
    /// The processes, started in this order and stopped in reverse.
    #[serde(default, rename = "process")]
    pub processes: Vec<ProcessEntry>,
}

fn default_health_rate_hz() -> f64 {
    10.0
}
fn default_swap_timeout_s() -> f64 {
    10.0
}
fn default_dead_node_scan_period_s() -> f64 {
    1.0
}
fn default_estop_period_s() -> f64 {
    0.1
}
fn default_start_timeout_s() -> f64 {
    10.0
}
fn default_housekeeping_period_s() -> f64 {
    0.005
}

/// One process of a launch file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessEntry {
    /// Unique name (health, requests, logs).
    pub name: String,
    /// Executable: an absolute path, a path relative to the launch file, or a bare name looked
    /// up beside the supervisor's own executable and then on `PATH`. Required unless
    /// `spawn = false`, and refused then (the unit's `ExecStart=` says it).
    #[serde(default)]
    pub command: String,
    /// Arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// Extra environment variables.
    #[serde(default)]
    pub env: BTreeMap<String, String>,
    /// Start with the deployment (false: only on a start or swap request).
    #[serde(default = "default_true")]
    pub autostart: bool,
    /// Processes of one role are alternatives (planners); hot-swap moves "active" between them.
    #[serde(default)]
    pub role: Option<String>,
    /// The death of a critical process engages the e-stop.
    #[serde(default)]
    pub critical: bool,
    /// Restart policy; the defaults of [`RestartPolicy`] when left out (it must be left out
    /// with `spawn = false`: systemd restarts).
    #[serde(default)]
    pub restart: Option<RestartPolicy>,
    /// Time between SIGTERM and SIGKILL when stopping, s. Default 2 (left out with
    /// `spawn = false`: systemd stops).
    #[serde(default)]
    pub stop_timeout_s: Option<f64>,
    /// Channels this process must publish.
    #[serde(default)]
    pub publishes: Vec<PublishEntry>,
}

fn default_true() -> bool {
    true
}

impl ProcessEntry {
    /// The restart policy in force: as written, else the defaults.
    pub fn restart_policy(&self) -> RestartPolicy {
        self.restart.unwrap_or_default()
    }

    /// Time between SIGTERM and SIGKILL when stopping, s: as written, else 2.
    pub fn stop_timeout_s(&self) -> f64 {
        self.stop_timeout_s.unwrap_or(2.0)
    }

    /// With `spawn = false`: refuses, naming it, each key of entry `i` that only says how to
    /// start or restart a process (systemd's unit says that), and an entry with no channel to
    /// watch (the supervisor would know nothing of it).
    fn validate_watch_only(&self, i: usize) -> Result<(), ConfigValueError> {
        let key = |k: &str| format!("process[{i}].{k}");
        let why = format!("must be left out with spawn = false: systemd starts and restarts `{}` (its unit in deploy/systemd/)", self.name);
        let start_only = [
            ("command", !self.command.is_empty()),
            ("args", !self.args.is_empty()),
            ("env", !self.env.is_empty()),
            ("restart", self.restart.is_some()),
            ("stop_timeout_s", self.stop_timeout_s.is_some()),
            ("role", self.role.is_some()),
        ];
        if let Some((k, _)) = start_only.iter().find(|(_, given)| *given) {
            return Err(ConfigValueError::new(key(k), why));
        }
        if self.critical {
            return Err(ConfigValueError::new(key("critical"), "cannot be true with spawn = false: the supervisor does not see a process it did not start die; mark its channel critical (publishes[].critical)"));
        }
        if !self.autostart {
            return Err(ConfigValueError::new(key("autostart"), "cannot be false with spawn = false: nothing would start it for the supervisor to watch; leave the process out"));
        }
        if self.publishes.is_empty() {
            return Err(ConfigValueError::new(
                key("publishes"),
                format!("is empty: with spawn = false the supervisor knows `{}` only by the channels it publishes; list one or leave the process out (systemd's watchdog still watches it)", self.name),
            ));
        }
        Ok(())
    }
}

/// When to restart a process that died.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestartPolicy {
    /// `always`, `on-failure` (non-zero exit or signal) or `never`.
    #[serde(default)]
    pub policy: RestartMode,
    /// First back-off, s; doubled after each restart up to `max_backoff_s`.
    #[serde(default = "default_initial_backoff_s")]
    pub initial_backoff_s: f64,
    /// Longest back-off, s.
    #[serde(default = "default_max_backoff_s")]
    pub max_backoff_s: f64,
    /// A process that ran this long without dying starts again from the initial back-off, s.
    #[serde(default = "default_stable_after_s")]
    pub stable_after_s: f64,
    /// Restarts allowed before giving up (0: unlimited).
    #[serde(default)]
    pub max_restarts: u32,
}

fn default_initial_backoff_s() -> f64 {
    0.05
}
fn default_max_backoff_s() -> f64 {
    5.0
}
fn default_stable_after_s() -> f64 {
    10.0
}

impl Default for RestartPolicy {
    fn default() -> Self {
        Self {
            policy: RestartMode::default(),
            initial_backoff_s: default_initial_backoff_s(),
            max_backoff_s: default_max_backoff_s(),
            stable_after_s: default_stable_after_s(),
            max_restarts: 0,
        }
    }
}

/// Restart modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartMode {
    /// Restart whatever the exit.
    #[default]
    Always,
    /// Restart after a non-zero exit or a signal.
    OnFailure,
    /// Never restart.
    Never,
}

/// A channel a process must publish.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PublishEntry {
    /// Channel name from the registry.
    pub channel: String,
    /// Deadline between samples, ms; defaults to the registry's. An event-driven channel (no
    /// rate in the registry) left without one is watched for its samples only.
    pub deadline_ms: Option<f64>,
    /// A miss engages the e-stop.
    #[serde(default)]
    pub critical: bool,
    /// Waited for at start: the process is `Starting` (and an ordered start holds the next
    /// process) until the channel carries its sample. Default true; false for a channel the
    /// process publishes only once it has work (a planner's plans), which still tells that a
    /// hot-swap's replacement is ready.
    #[serde(default = "default_true")]
    pub at_start: bool,
}

impl ValidateConfig for LaunchFile {
    fn validate(&self) -> Result<(), ConfigValueError> {
        cairn_runtime::Deployment::new(&self.deployment).map_err(|e| ConfigValueError::new("deployment", e.reason))?;
        positive("health_rate_hz", self.health_rate_hz)?;
        positive("housekeeping_period_s", self.housekeeping_period_s)?;
        positive("swap_timeout_s", self.swap_timeout_s)?;
        positive("dead_node_scan_period_s", self.dead_node_scan_period_s)?;
        positive("estop_period_s", self.estop_period_s)?;
        positive("start_timeout_s", self.start_timeout_s)?;
        if self.processes.len() > shared_types::MAX_PROCESSES {
            return Err(ConfigValueError::new("process", format!("at most {} processes are supported", shared_types::MAX_PROCESSES)));
        }
        let mut names = HashSet::new();
        let mut watched = HashSet::new();
        for (i, p) in self.processes.iter().enumerate() {
            let key = |k: &str| format!("process[{i}].{k}");
            if p.name.is_empty() || p.name.len() >= shared_types::PROCESS_NAME_CAPACITY {
                return Err(ConfigValueError::new(key("name"), format!("must be 1 to {} bytes", shared_types::PROCESS_NAME_CAPACITY - 1)));
            }
            if !names.insert(p.name.as_str()) {
                return Err(ConfigValueError::new(key("name"), format!("`{}` is used by an earlier process", p.name)));
            }
            if !self.spawn {
                p.validate_watch_only(i)?;
            } else if p.command.is_empty() {
                return Err(ConfigValueError::new(key("command"), "is missing or empty: the supervisor starts this process"));
            }
            positive(&key("stop_timeout_s"), p.stop_timeout_s())?;
            let restart = p.restart_policy();
            positive(&key("restart.initial_backoff_s"), restart.initial_backoff_s)?;
            positive(&key("restart.stable_after_s"), restart.stable_after_s)?;
            if restart.max_backoff_s < restart.initial_backoff_s {
                return Err(ConfigValueError::new(key("restart.max_backoff_s"), "is below restart.initial_backoff_s"));
            }
            for (j, c) in p.publishes.iter().enumerate() {
                let ckey = format!("process[{i}].publishes[{j}]");
                let spec = shared_types::channels::find(&c.channel)
                    .ok_or_else(|| ConfigValueError::new(format!("{ckey}.channel"), format!("`{}` is not a registered channel", c.channel)))?;
                let deadline = c.deadline_ms.map(|ms| ms * 1e6).unwrap_or(spec.deadline_ns as f64);
                // An event-driven channel (the registry gives it no rate: plans, goals) may be
                // listed without a deadline, to be watched for its samples and writers only.
                let event_driven = spec.rate_hz == 0.0 && c.deadline_ms.is_none();
                if !(event_driven || (deadline.is_finite() && deadline > 0.0)) {
                    return Err(ConfigValueError::new(format!("{ckey}.deadline_ms"), format!("`{}` has no registry deadline: give a positive deadline_ms", c.channel)));
                }
                if p.publishes[..j].iter().any(|earlier| earlier.channel == c.channel) {
                    return Err(ConfigValueError::new(format!("{ckey}.channel"), format!("`{}` is listed twice for `{}`", c.channel, p.name)));
                }
                watched.insert(c.channel.as_str());
            }
        }
        if watched.len() > shared_types::MAX_CHANNELS {
            return Err(ConfigValueError::new("process", format!("at most {} watched channels are supported", shared_types::MAX_CHANNELS)));
        }
        Ok(())
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must be a positive number of seconds or Hz, got {v}")))
    }
}

/// Loading a launch file failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchLoadError {
    /// Reading, parsing or validating the TOML failed.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// A command does not name an executable.
    #[error("launch file {path}: `process[{index}].command`: `{command}` of process `{process}` is not an executable file (looked in: {looked_in})")]
    MissingBinary {
        /// The launch file.
        path: PathBuf,
        /// Index of the process entry.
        index: usize,
        /// Process name.
        process: String,
        /// The command as written.
        command: String,
        /// Where it was looked for.
        looked_in: String,
    },
}

/// A process ready to launch: its entry with the command resolved.
#[derive(Debug, Clone)]
pub struct ProcessSpec {
    /// The entry as written.
    pub entry: ProcessEntry,
    /// The executable; none when the supervisor does not spawn (`spawn = false`).
    pub executable: Option<PathBuf>,
    /// Channels it must publish, with their registry entries and effective deadlines.
    pub publishes: Vec<WatchSpec>,
}

/// A channel to watch for a process.
#[derive(Debug, Clone, Copy)]
pub struct WatchSpec {
    /// Registry entry.
    pub channel: &'static ChannelSpec,
    /// Effective deadline, ns; 0 for none (an event-driven channel).
    pub deadline_ns: u64,
    /// A miss escalates to e-stop.
    pub critical: bool,
    /// Waited for at start (`publishes[].at_start`).
    pub at_start: bool,
}

/// A loaded, resolved launch file.
#[derive(Debug, Clone)]
pub struct Launch {
    /// Where it came from.
    pub path: PathBuf,
    /// Deployment name.
    pub deployment: String,
    /// Health period, ns.
    pub health_period_ns: u64,
    /// Housekeeping period, ns.
    pub housekeeping_period_ns: u64,
    /// Hot-swap timeout, ns.
    pub swap_timeout_ns: u64,
    /// Dead-node scan period, ns.
    pub dead_node_scan_period_ns: u64,
    /// E-stop repeat period, ns.
    pub estop_period_ns: u64,
    /// Whether the supervisor starts and restarts the processes (see [`LaunchFile::spawn`]).
    pub spawn: bool,
    /// Real-time setup of the supervisor.
    pub realtime: cairn_runtime::rt::RealtimeConfig,
    /// Start autostart processes one after another (see [`LaunchFile::ordered_start`]).
    pub ordered_start: bool,
    /// Longest wait for a process to run before the next starts, ns.
    pub start_timeout_ns: u64,
    /// Where the children's output goes (see [`LaunchFile::log_dir`]).
    pub log_dir: Option<PathBuf>,
    /// Processes in launch order.
    pub processes: Vec<ProcessSpec>,
}

impl Launch {
    /// Loads the launch file at `path`, resolving bare command names in `search_dirs` (then
    /// `PATH`).
    pub fn load(path: &Path, search_dirs: &[PathBuf]) -> Result<Self, LaunchLoadError> {
        let file: LaunchFile = config::load(path)?;
        Self::resolve(file, path, search_dirs)
    }

    /// Resolves a parsed launch file.
    pub fn resolve(file: LaunchFile, path: &Path, search_dirs: &[PathBuf]) -> Result<Self, LaunchLoadError> {
        let base = path.parent().unwrap_or(Path::new("."));
        let mut processes = Vec::with_capacity(file.processes.len());
        for (index, entry) in file.processes.into_iter().enumerate() {
            let executable = if file.spawn {
                let (executable, looked) = resolve_command(&entry.command, base, search_dirs);
                Some(executable.ok_or_else(|| LaunchLoadError::MissingBinary {
                    path: path.to_path_buf(),
                    index,
                    process: entry.name.clone(),
                    command: entry.command.clone(),
                    looked_in: looked.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
                })?)
            } else {
                None
            };
            let publishes = entry
                .publishes
                .iter()
                .map(|c| {
                    // Validated above: the channel exists and has a deadline.
                    let channel = shared_types::channels::find(&c.channel).expect("validated channel");
                    let deadline_ns = c.deadline_ms.map(|ms| (ms * 1e6) as u64).unwrap_or(channel.deadline_ns);
                    WatchSpec { channel, deadline_ns, critical: c.critical, at_start: c.at_start }
                })
                .collect();
            processes.push(ProcessSpec { entry, executable, publishes });
        }
        Ok(Self {
            path: path.to_path_buf(),
            deployment: file.deployment,
            health_period_ns: (1e9 / file.health_rate_hz) as u64,
            housekeeping_period_ns: (file.housekeeping_period_s * 1e9) as u64,
            swap_timeout_ns: (file.swap_timeout_s * 1e9) as u64,
            dead_node_scan_period_ns: (file.dead_node_scan_period_s * 1e9) as u64,
            estop_period_ns: (file.estop_period_s * 1e9) as u64,
            spawn: file.spawn,
            realtime: file.realtime,
            ordered_start: file.ordered_start,
            start_timeout_ns: (file.start_timeout_s * 1e9) as u64,
            log_dir: file.log_dir,
            processes,
        })
    }
}

pub(crate) fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    p.metadata().map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0).unwrap_or(false)
}

fn resolve_command(command: &str, base: &Path, search_dirs: &[PathBuf]) -> (Option<PathBuf>, Vec<PathBuf>) {
    let as_path = Path::new(command);
    let candidates: Vec<PathBuf> = if as_path.is_absolute() {
        vec![as_path.to_path_buf()]
    } else if command.contains('/') {
        vec![base.join(as_path)]
    } else {
        let path_dirs = std::env::var_os("PATH").map(|p| std::env::split_paths(&p).collect::<Vec<_>>()).unwrap_or_default();
        search_dirs.iter().chain(path_dirs.iter()).map(|d| d.join(command)).collect()
    };
    let found = candidates.iter().find(|c| is_executable(c)).cloned();
    let dirs = candidates.iter().map(|c| c.parent().map(Path::to_path_buf).unwrap_or_default()).collect();
    (found, dirs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_str(text: &str) -> Result<Launch, LaunchLoadError> {
        // One directory per call: tests run in parallel, and texts of one length are common.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("cairn-launch-{}-{call}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("l.toml");
        std::fs::write(&path, text).unwrap();
        let r = Launch::load(&path, &[]);
        let _ = std::fs::remove_dir_all(&dir);
        r
    }

    const OK: &str = "deployment = \"t\"\n[[process]]\nname = \"a\"\ncommand = \"/bin/sh\"\n[[process.publishes]]\nchannel = \"test/pulse_fast\"\n";

    #[test]
    fn a_valid_launch_file_resolves_commands_and_deadlines() {
        let l = load_str(OK).unwrap();
        assert_eq!(l.processes[0].executable, Some(PathBuf::from("/bin/sh")));
        assert_eq!(l.processes[0].publishes[0].deadline_ns, 2_000_000);
        assert_eq!(l.health_period_ns, 100_000_000);
    }

    #[test]
    fn an_event_driven_channel_may_go_without_a_deadline_and_a_periodic_one_may_not() {
        let plans = load_str(&OK.replace("test/pulse_fast\"", "planner/footstep_plan\"\nat_start = false")).unwrap();
        let w = plans.processes[0].publishes[0];
        assert_eq!((w.deadline_ns, w.at_start), (0, false), "watched for its samples only, not at start");
        assert!(load_str(OK).unwrap().processes[0].publishes[0].at_start, "waited for at start by default");
        let e = load_str(&OK.replace("test/pulse_fast", "sensors/point_cloud")).unwrap_err().to_string();
        assert!(e.contains("`process[0].publishes[0].deadline_ms`: `sensors/point_cloud` has no registry deadline"), "{e}");
    }

    #[test]
    fn an_unknown_key_is_refused_naming_it() {
        let e = load_str(&OK.replace("name = \"a\"", "name = \"a\"\nrestrat = 1")).unwrap_err().to_string();
        assert!(e.contains("key `process[0]") && e.contains("unknown field `restrat`"), "{e}");
    }

    #[test]
    fn a_missing_binary_is_refused_naming_the_process() {
        let e = load_str(&OK.replace("/bin/sh", "cairn-no-such-binary")).unwrap_err().to_string();
        assert!(e.contains("`process[0].command`: `cairn-no-such-binary` of process `a` is not an executable file"), "{e}");
    }

    #[test]
    fn an_unregistered_channel_and_a_duplicate_name_are_refused() {
        let e = load_str(&OK.replace("test/pulse_fast", "test/nope")).unwrap_err().to_string();
        assert!(e.contains("`process[0].publishes[0].channel`: `test/nope` is not a registered channel"), "{e}");
        let twice = format!("{OK}[[process]]\nname = \"a\"\ncommand = \"/bin/sh\"\n");
        assert!(load_str(&twice).unwrap_err().to_string().contains("`process[1].name`: `a` is used by an earlier process"));
    }

    const WATCH_ONLY: &str = "deployment = \"t\"\nspawn = false\n[[process]]\nname = \"a\"\n[[process.publishes]]\nchannel = \"test/pulse_fast\"\ncritical = true\n";

    #[test]
    fn a_watch_only_launch_file_names_no_commands_and_keeps_its_deadlines() {
        let l = load_str(WATCH_ONLY).unwrap();
        assert!(!l.spawn);
        assert_eq!(l.processes[0].executable, None);
        assert_eq!((l.processes[0].publishes[0].deadline_ns, l.processes[0].publishes[0].critical), (2_000_000, true));
    }

    #[test]
    fn with_spawn_false_a_key_that_only_starts_a_process_is_refused_naming_it() {
        let with = |line: &str| load_str(&WATCH_ONLY.replace("name = \"a\"", &format!("name = \"a\"\n{line}"))).unwrap_err().to_string();
        for (line, key) in [
            ("command = \"/bin/sh\"", "command"),
            ("args = [\"-c\"]", "args"),
            ("env = { A = \"1\" }", "env"),
            ("restart = { policy = \"never\" }", "restart"),
            ("stop_timeout_s = 1.0", "stop_timeout_s"),
            ("role = \"planner\"", "role"),
        ] {
            let e = with(line);
            assert!(e.contains(&format!("`process[0].{key}`: must be left out with spawn = false: systemd starts and restarts `a`")), "{line}: {e}");
        }
        assert!(with("autostart = false").contains("`process[0].autostart`: cannot be false with spawn = false"));
        assert!(with("critical = true").contains("`process[0].critical`: cannot be true with spawn = false"));
        let silent = load_str("deployment = \"t\"\nspawn = false\n[[process]]\nname = \"a\"\n").unwrap_err().to_string();
        assert!(silent.contains("`process[0].publishes`: is empty: with spawn = false the supervisor knows `a` only by the channels it publishes"), "{silent}");
    }

    #[test]
    fn the_systemd_deployments_launch_file_watches_without_spawning() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/launch/robot.toml");
        let l = Launch::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
        assert!(!l.spawn && l.processes.iter().all(|p| p.executable.is_none()));
        let critical: Vec<&str> = l.processes.iter().flat_map(|p| &p.publishes).filter(|w| w.critical).map(|w| w.channel.name).collect();
        assert_eq!(critical, ["controller/joint_command"]);
    }

    #[test]
    fn with_spawn_true_a_command_is_required() {
        let e = load_str(&OK.replace("command = \"/bin/sh\"\n", "")).unwrap_err().to_string();
        assert!(e.contains("`process[0].command`: is missing or empty"), "{e}");
    }

    #[test]
    fn a_wrong_type_is_refused_naming_the_key() {
        let e = load_str(&OK.replace("name = \"a\"", "name = \"a\"\nautostart = \"yes\"")).unwrap_err().to_string();
        assert!(e.contains("key `process[0].autostart`: invalid type: string \"yes\", expected a boolean"), "{e}");
    }
}
