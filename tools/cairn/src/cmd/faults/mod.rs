//! `cairn faults`: the fault-injection suite (issue 17). Each run is the demo's stack under the
//! supervisor in real time (`deploy/launch/demo.toml`, the perception on), the robot standing
//! up and walking straight ahead with X-Gait streaming; at a random walk time (from the run's
//! seed) one fault is injected ([`Fault`]); the operator re-arms the robot once the faulted
//! process runs again, as a person at the robot would; and the fault's criteria are checked
//! against the simulator's ground truth, the driver's joint states, the supervisor's health,
//! the processes' logs and the recording ([`verdict`]). The summary table gives runs and
//! passes per fault; `faults.json` in the runs folder holds every check's figures; the folders
//! of failed runs are kept (logs in `logs/`, the recording, the configs), the others removed
//! unless `--keep`. With `--standing` the robot stands through the fault instead of walking:
//! the fault's handling alone, without the walk's own real-time failures on a machine that
//! does not hold the 1 kHz loop's timing (the baseline row counts those).
//!
//! For the run the controller's command deadline in the supervisor is the driver's command
//! timeout (20 periods in the demo's driver config, where the robot's own is 2: this machine's
//! scheduling does not hold 2 ms, `deploy/systemd/README.md`), so a 50 ms stall is a missed
//! deadline as it would be on the robot.

mod catalog;
mod inject;
mod operator;
mod verdict;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use cairn_runtime::process::Shutdown;
use cairn_runtime::{Deployment, Runtime};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

pub use catalog::Fault;
use operator::{config_of, toml_value, Setup};
use verdict::{Check, Leftovers};

use super::demo::setup::{self as demo_setup, PlannerTiming, RunPlan};

/// `--robot-scheduling`: process, SCHED_FIFO priority, CPU (`deploy/systemd/cairn-*.service`).
const ROBOT_SCHEDULING: [(&str, u8, i64); 3] = [("controller", 70, 1), ("motor-driver", 80, 1), ("sim", 60, 0)];

/// About when the robot has stood up, s of simulated time: the walk starts `--stand-s` later,
/// and the simulator's bus faults, which it starts by itself, start that much before their
/// walk time.
const STOOD_UP_S: f64 = 2.5;

/// The shortest `--observe-s`: the supervisor's restart of a killed process and its first
/// samples take about 1.5 s here.
const MIN_OBSERVE_S: f64 = 3.0;

/// Arguments of `cairn faults`.
#[derive(clap::Args, Debug)]
pub struct FaultsArgs {
    /// Faults to inject, comma-separated or repeated (default: every one).
    #[arg(long = "fault", value_enum, value_delimiter = ',')]
    pub faults: Vec<Fault>,
    /// Runs per fault, each with its own seed (simulator noise, bus faults, injection time).
    #[arg(long, default_value_t = 1)]
    pub runs: u32,
    /// Seed of the first run; run k of a fault uses seed + k.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Course walked.
    #[arg(long, default_value = "flat-trot")]
    pub course: String,
    /// Earliest walk time of the fault, s.
    #[arg(long, default_value_t = 1.5)]
    pub inject_from_s: f64,
    /// Latest walk time of the fault, s.
    #[arg(long, default_value_t = 4.0)]
    pub inject_to_s: f64,
    /// How long the robot stands balanced before it walks (or, with `--standing`, before the
    /// fault's walk time starts to count), s.
    #[arg(long, default_value_t = 2.0)]
    pub stand_s: f64,
    /// How long a fault that does not damp is watched after it (and the bus faults last, to
    /// 1 s before that), s; the faults that damp are watched until the robot stands again.
    #[arg(long, default_value_t = 6.0)]
    pub observe_s: f64,
    /// Launch file the runs' deployments are built from.
    #[arg(long, default_value = "deploy/launch/demo.toml")]
    pub launch: PathBuf,
    /// Where run folders and `faults.json` are written.
    #[arg(long, default_value = "runs/faults")]
    pub runs_dir: PathBuf,
    /// Run the controller, driver and simulator with the robot computer's scheduling, as
    /// `deploy/systemd/` sets it: SCHED_FIFO 70, 80 and 60, the first two on CPU 1, the
    /// simulator on CPU 0, memory locked (needs the privilege; refused steps are logged).
    #[arg(long)]
    pub robot_scheduling: bool,
    /// The robot stands through the fault (and the time before it) instead of walking.
    #[arg(long)]
    pub standing: bool,
    /// Keep the folders of passed runs too.
    #[arg(long)]
    pub keep: bool,
    /// Print every run as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the summary table as Markdown to this file.
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
    /// One run (the first fault, `--seed`) into this folder, its result as JSON on stdout: how
    /// the suite runs each run in a process of its own.
    #[arg(long, hide = true, value_name = "DIR")]
    pub run_folder: Option<PathBuf>,
}

/// One run of one fault.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FaultRun {
    /// The fault.
    pub fault: Fault,
    /// Seed.
    pub seed: u64,
    /// Walk time of the fault, s.
    pub inject_after_s: f64,
    /// Every check held.
    pub passed: bool,
    /// The walk failed before the fault came, the robot never stood up, or a failure followed
    /// a stall of the simulator: the run says nothing of the fault.
    #[serde(default)]
    pub void: bool,
    /// The checks (or the one saying why the run could not be made).
    pub checks: Vec<Check>,
    /// Wall time, s.
    pub wall_s: f64,
    /// The run folder (removed when it passed, unless `--keep`).
    pub folder: PathBuf,
}

/// The faults' runs failed: a failure of the suite (exit 1), not of the arguments.
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {runs} fault runs failed (details in {}; void runs, whose walk failed before the fault or whose simulator stalled, are not counted)", json.display())]
pub struct FaultsFailedError {
    /// Failed runs.
    pub failed: usize,
    /// All runs.
    pub runs: usize,
    /// `faults.json`.
    pub json: PathBuf,
}

/// Runs `cairn faults`.
pub fn run(args: FaultsArgs) -> anyhow::Result<()> {
    if !(args.inject_from_s > 0.0 && args.inject_to_s >= args.inject_from_s) {
        anyhow::bail!("--inject-from-s and --inject-to-s must satisfy 0 < from <= to, got {} and {}", args.inject_from_s, args.inject_to_s);
    }
    if !(args.stand_s >= 0.5 && args.stand_s.is_finite()) {
        anyhow::bail!("--stand-s must be at least 0.5 s, got {}", args.stand_s);
    }
    if !(args.observe_s >= MIN_OBSERVE_S && args.observe_s.is_finite()) {
        anyhow::bail!("--observe-s must be at least {MIN_OBSERVE_S} s (a restart and its first samples), got {}", args.observe_s);
    }
    let faults: Vec<Fault> = if args.faults.is_empty() { Fault::ALL.to_vec() } else { args.faults.clone() };
    if let Some(folder) = &args.run_folder {
        let r = run_here(&args, faults[0], args.seed, folder);
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    std::fs::create_dir_all(&args.runs_dir).with_context(|| format!("creating {}", args.runs_dir.display()))?;
    let total = faults.len() * args.runs as usize;
    let mut runs = Vec::with_capacity(total);
    for &fault in &faults {
        for k in 0..args.runs {
            let seed = args.seed + u64::from(k);
            let r = run_one(&args, fault, seed)?;
            let result = if r.passed { "pass" } else if r.void { "void" } else { "FAIL" };
            eprintln!("cairn faults: [{}/{total}] {fault} seed {seed} at {:.2} s: {result} ({:.0} s){}", runs.len() + 1, r.inject_after_s, r.wall_s, first_failure(&r).map(|c| format!(": {}: {}", c.name, c.detail)).unwrap_or_default());
            runs.push(r);
        }
    }
    let json = args.runs_dir.join("faults.json");
    std::fs::write(&json, serde_json::to_string_pretty(&runs)?).with_context(|| format!("writing {}", json.display()))?;
    let table = summary(&faults, &runs);
    if args.json {
        println!("{}", serde_json::to_string(&runs)?);
    } else {
        print!("{table}");
    }
    if let Some(md) = &args.markdown {
        std::fs::write(md, &table).with_context(|| format!("writing {}", md.display()))?;
    }
    let failed = runs.iter().filter(|r| !r.passed && !r.void).count();
    if failed > 0 {
        return Err(FaultsFailedError { failed, runs: runs.len(), json }.into());
    }
    Ok(())
}

fn first_failure(r: &FaultRun) -> Option<&Check> {
    r.checks.iter().find(|c| !c.passed)
}

/// The walk time of the fault for `seed`: uniform in the arguments' range, a stream of its own
/// per fault so that adding a fault moves no other's times.
fn inject_time(args: &FaultsArgs, fault: Fault, seed: u64) -> f64 {
    let stream = Fault::ALL.iter().position(|f| *f == fault).unwrap_or(0) as u64;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ stream);
    if args.inject_to_s > args.inject_from_s {
        rng.random_range(args.inject_from_s..args.inject_to_s)
    } else {
        args.inject_from_s
    }
}

/// One run in a process of its own (`--run-folder`), its stderr (the supervisor's log) in the
/// run's `logs/supervisor.log`; an error is one of the suite itself (the runs folder), a run
/// that could not be made is a failed run.
fn run_one(args: &FaultsArgs, fault: Fault, seed: u64) -> anyhow::Result<FaultRun> {
    let wall = Instant::now();
    let unix_s = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let folder = std::path::absolute(args.runs_dir.join(format!("{}-{fault}-s{seed}", demo_setup::utc_stamp(unix_s))))?;
    let logs = folder.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let log = std::fs::File::create(logs.join("supervisor.log")).with_context(|| format!("creating {}", logs.join("supervisor.log").display()))?;
    let exe = std::env::current_exe().context("finding the cairn executable")?;
    let out = Command::new(&exe)
        .args(["faults", "--fault", fault.name(), "--seed", &seed.to_string(), "--course", &args.course])
        .args(["--inject-from-s", &args.inject_from_s.to_string(), "--inject-to-s", &args.inject_to_s.to_string()])
        .args(["--stand-s", &args.stand_s.to_string(), "--observe-s", &args.observe_s.to_string()])
        .args(args.robot_scheduling.then_some("--robot-scheduling"))
        .args(args.standing.then_some("--standing"))
        .arg("--launch")
        .arg(&args.launch)
        .arg("--run-folder")
        .arg(&folder)
        .stdin(Stdio::null())
        .stderr(log)
        .output()
        .with_context(|| format!("running {}", exe.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut r = match text.lines().rev().find(|l| l.starts_with('{')).map(serde_json::from_str::<FaultRun>) {
        Some(Ok(r)) => r,
        Some(Err(e)) => failed_run(fault, seed, &folder, format!("unreadable result: {e}")),
        None => failed_run(fault, seed, &folder, format!("the run printed no result (exit {:?}; its log: {})", out.status, logs.join("supervisor.log").display())),
    };
    r.wall_s = wall.elapsed().as_secs_f64();
    if r.passed && !args.keep {
        std::fs::remove_dir_all(&folder).with_context(|| format!("removing the passed run's {}", folder.display()))?;
    }
    Ok(r)
}

fn failed_run(fault: Fault, seed: u64, folder: &Path, why: String) -> FaultRun {
    FaultRun { fault, seed, inject_after_s: 0.0, passed: false, void: false, checks: vec![Check { name: "run".into(), passed: false, detail: why }], wall_s: 0.0, folder: folder.to_path_buf() }
}

/// The run of `--run-folder`, in this process.
fn run_here(args: &FaultsArgs, fault: Fault, seed: u64, folder: &Path) -> FaultRun {
    let inject_after_s = inject_time(args, fault, seed);
    let (checks, never_stood) = match PlannerTiming::of_launch(&args.launch).and_then(|timing| attempt(args, &timing, fault, seed, inject_after_s, folder)) {
        Ok(c) => (c, false),
        Err(e) => (vec![Check { name: "run".into(), passed: false, detail: format!("{e:#}") }], e.chain().any(|c| c.is::<operator::NeverStood>())),
    };
    let passed = checks.iter().all(|c| c.passed);
    let void = never_stood || checks.iter().any(|c| verdict::VOID_CHECKS.contains(&c.name.as_str()));
    FaultRun { fault, seed, inject_after_s, passed, void, checks, wall_s: 0.0, folder: folder.to_path_buf() }
}

/// Sets the run up, runs it and judges it.
fn attempt(args: &FaultsArgs, timing: &PlannerTiming, fault: Fault, seed: u64, inject_after_s: f64, folder: &Path) -> anyhow::Result<Vec<Check>> {
    let mut plan = RunPlan::new(&args.course, seed, None, true, None, None, Some(false), timing)?;
    plan.perception = true;
    let inject_sim_s = fault.bus_rates().map(|_| STOOD_UP_S + args.stand_s + inject_after_s);
    if let (Some((drop, corrupt)), Some(start)) = (fault.bus_rates(), inject_sim_s) {
        // Clean again before the run ends, so that every corrupted frame reaches a receiver
        // that is still running and counting.
        let stop = start + args.observe_s - 1.0;
        let edits = [("bus_faults.drop_rate", drop.into()), ("bus_faults.corrupt_rate", corrupt.into()), ("bus_faults.start_s", start.into()), ("bus_faults.stop_s", stop.into())];
        plan.extra_edits.extend(edits.into_iter().map(|e| ("sim", e)));
    }
    if args.robot_scheduling {
        for (process, priority, cpu) in ROBOT_SCHEDULING {
            let cpus = toml::Value::Array(vec![toml::Value::Integer(cpu)]);
            plan.extra_edits.extend([(process, ("realtime.fifo_priority", i64::from(priority).into())), (process, ("realtime.cpu_affinity", cpus)), (process, ("realtime.lock_memory", true.into()))]);
        }
    }
    // Short: iceoryx2's event sockets live under a path named after it, and a Unix socket's
    // path has at most 107 bytes.
    let deployment = format!("fault-{}", std::process::id());
    let search: Vec<PathBuf> = std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf)).into_iter().collect();
    let mut run = demo_setup::prepare(&plan, &args.launch, folder, &deployment, &search)?;
    let logs = folder.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    run.launch.log_dir = Some(logs.clone());
    let timeout = toml_value(&config_of(folder, "driver"), "command_timeout_periods")?.as_integer().context("command_timeout_periods is not an integer")? as u32;
    let robot = toml_value(&config_of(folder, "controller"), "robot_config")?;
    let robot = PathBuf::from(robot.as_str().context("robot_config is not a path")?);
    let command_deadline_ns = tighten_command_deadline(&mut run.launch, timeout);
    let setup = Setup {
        fault,
        deployment: deployment.clone(),
        inject_after_s,
        inject_sim_s,
        observe_s: args.observe_s,
        stand_s: args.stand_s,
        walk: !args.standing,
        speed_m_s: plan.speed_m_s,
        gait: plan.gait as u8,
        torque_limits_nm: operator::torque_limits(&robot)?,
        command_timeout_periods: timeout,
        command_deadline_s: command_deadline_ns as f64 * 1e-9,
        perception: plan.perception,
    };
    let shutdown = Shutdown::install()?;
    let runtime = Runtime::new(Deployment::new(&deployment)?, "supervisor")?;
    let launch = run.launch;
    let stop = shutdown.clone();
    let supervisor = std::thread::spawn(move || cairn_supervisor::run(&launch, &runtime, &stop, &mut |_| {}));
    let operated = operator::operate(&setup, &shutdown, &|| supervisor.is_finished());
    shutdown.request();
    supervisor.join().map_err(|_| anyhow::anyhow!("the supervisor thread panicked"))?.context("the supervisor")?;
    // Every process of the run has stopped: nothing of its shared memory may stay behind.
    Deployment::new(&deployment)?.remove_all_files().context("removing the run's shared memory")?;
    let operated = operated?;
    operator::write_trace_csv(&folder.join("trace.csv"), &operated.trace)?;
    let left = leftovers(fault, folder, &logs, &operated)?;
    Ok(verdict::judge(fault, &operated.trace, &left))
}

/// The supervisor holds the controller's commands to the driver's command timeout; returns that
/// deadline, ns.
fn tighten_command_deadline(launch: &mut cairn_supervisor::launch::Launch, timeout_periods: u32) -> u64 {
    let command = &shared_types::channels::JOINT_COMMAND.spec;
    let deadline_ns = u64::from(timeout_periods) * (1e9 / command.rate_hz) as u64;
    for w in launch.processes.iter_mut().filter(|p| p.entry.name == "controller").flat_map(|p| p.publishes.iter_mut()) {
        if w.channel.name == command.name {
            w.deadline_ns = deadline_ns;
        }
    }
    deadline_ns
}

/// Reads what the run left: the logs' refusals and bus counters, the killed recording.
fn leftovers(fault: Fault, folder: &Path, logs: &Path, operated: &operator::Operated) -> anyhow::Result<Leftovers> {
    let mut left = Leftovers { injected: operated.injected.clone(), ..Leftovers::default() };
    for entry in std::fs::read_dir(logs).with_context(|| format!("reading {}", logs.display()))? {
        let path = entry?.path();
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        for (channel, n) in text.lines().filter_map(refusal) {
            match left.refusals.iter_mut().find(|r| r.0 == channel) {
                Some(r) => r.1 = r.1.max(n),
                None => left.refusals.push((channel, n)),
            }
        }
        if path.file_name().is_some_and(|n| n == "sim.log") {
            left.sim_bus = text.lines().rev().find(|l| l.contains("stopped") && l.contains("bus")).map(counters).unwrap_or_default();
        }
        if path.file_name().is_some_and(|n| n == "motor-driver.log") {
            left.driver = text.lines().rev().find(|l| l.contains("replies_malformed")).map(counters).unwrap_or_default();
            left.driver_lost_motor = text.contains("motor lost");
        }
    }
    if fault == Fault::KillRecorder {
        left.killed_recording = Some(killed_recording(&folder.join("run.1.mcap"), operated.trace.inject_mono_ns));
    }
    Ok(left)
}

/// The newest sample's lead over the kill in the killed recorder's file, s.
fn killed_recording(path: &Path, kill_ns: u64) -> Result<f64, String> {
    let rec = cairn_recorder::reader::read_recording_with(path, cairn_recorder::reader::ReadOptions { decode: false }).map_err(|e| format!("{e}"))?;
    let newest = rec.channels.values().flat_map(|c| c.messages.iter().map(|m| m.log_time_ns)).max().ok_or_else(|| format!("{} holds no message", path.display()))?;
    Ok((newest as f64 - kill_ns as f64) * 1e-9)
}

/// A runtime's refusal line (`refused an invalid sample channel=... refused=N`): the channel
/// and the count.
fn refusal(line: &str) -> Option<(String, u64)> {
    if !line.contains("refused an invalid sample") {
        return None;
    }
    let field = |key: &str| line.split_whitespace().find_map(|w| w.strip_prefix(key)).map(|v| v.trim_matches('"').to_string());
    Some((field("channel=")?, field("refused=")?.parse().ok()?))
}

/// Every `name: N` and `name=N` in a log line.
fn counters(line: &str) -> Vec<(String, u64)> {
    let words: Vec<&str> = line.split(|c: char| c.is_whitespace() || c == ',' || c == '{' || c == '}').filter(|w| !w.is_empty()).collect();
    let mut out = Vec::new();
    for (i, w) in words.iter().enumerate() {
        if let Some((k, v)) = w.split_once('=') {
            if let Ok(n) = v.parse() {
                out.push((k.to_string(), n));
            }
        } else if let (Some(k), Some(v)) = (w.strip_suffix(':'), words.get(i + 1)) {
            if let Ok(n) = v.parse() {
                out.push((k.to_string(), n));
            }
        }
    }
    out
}

/// The table: runs and passes per fault, and the first failure's figures.
fn summary(faults: &[Fault], runs: &[FaultRun]) -> String {
    let mut s = String::from("| fault | injected | runs | passed | void | first failure |\n| --- | --- | --- | --- | --- | --- |\n");
    for &f in faults {
        let of: Vec<&FaultRun> = runs.iter().filter(|r| r.fault == f).collect();
        let passed = of.iter().filter(|r| r.passed).count();
        let void = of.iter().filter(|r| r.void).count();
        let first = of.iter().filter(|r| !r.void).find_map(|r| first_failure(r).map(|c| format!("seed {}: {}: {}", r.seed, c.name, c.detail))).unwrap_or_default();
        s.push_str(&format!("| {f} | {} | {} | {passed} | {void} | {first} |\n", f.description(), of.len()));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_line_gives_its_channel_and_count() {
        let line = "2026-12-18T12:00:00Z  WARN refused an invalid sample channel=\"driver/joint_state\" refused=4 error=len 4294967295";
        assert_eq!(refusal(line), Some(("driver/joint_state".to_string(), 4)));
        assert_eq!(refusal("WARN refused an invalid sample channel=bus/can_tx refused=1"), Some(("bus/can_tx".to_string(), 1)));
        assert_eq!(refusal("INFO stopped"), None);
    }

    #[test]
    fn counters_are_read_from_debug_structs_and_fields() {
        let c = counters("INFO stopped steps=12 bus=BusStats { accepted: 3, malformed: 0 } fallen=false");
        assert_eq!(c, [("steps".to_string(), 12), ("accepted".to_string(), 3), ("malformed".to_string(), 0)]);
    }

    #[test]
    fn injection_times_are_in_range_repeatable_and_differ_between_seeds() {
        let args = FaultsArgs {
            faults: vec![],
            runs: 1,
            seed: 1,
            course: "flat-trot".into(),
            inject_from_s: 1.5,
            inject_to_s: 4.0,
            stand_s: 2.0,
            observe_s: 6.0,
            robot_scheduling: false,
            standing: false,
            launch: PathBuf::new(),
            runs_dir: PathBuf::new(),
            keep: false,
            json: false,
            markdown: None,
            run_folder: None,
        };
        let times: Vec<f64> = (1..20).map(|s| inject_time(&args, Fault::KillPlanner, s)).collect();
        assert!(times.iter().all(|t| (1.5..4.0).contains(t)), "{times:?}");
        assert_eq!(times[3], inject_time(&args, Fault::KillPlanner, 4));
        assert_ne!(times[0], times[1]);
        assert_ne!(inject_time(&args, Fault::KillPlanner, 1), inject_time(&args, Fault::KillDriver, 1));
    }
}
