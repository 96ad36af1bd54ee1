//! The process shell: opens the channels, runs the clock and moves samples between them and
//! [`Sim::step`]: `CAN_TX` in; `CAN_RX`, `SIM_IMU`, `GROUND_TRUTH` and `POINT_CLOUD` out.
//!
//! Clocks ([`ClockMode`]):
//! - `lockstep`: each `CAN_TX` batch is one control period's commands, and the sim steps as soon
//!   as it arrives; when none comes within `lockstep_timeout_ms`, it steps without (the motors
//!   count a missed command). Deterministic: simulated time never depends on the wall clock.
//! - `realtime`: a periodic timer at the control rate; each tick takes every batch that arrived
//!   since the last one (in order, so a motor's newest command wins) and steps. A late command
//!   is late, as on hardware. A late tick (the simulator descheduled) first steps the periods
//!   it missed without new commands, up to `max_catch_up_periods`, publishing their ground
//!   truth and sweeps but no replies: simulated time keeps up with the wall clock that stamps
//!   every sample, as a real robot's physics would.
//!
//! Headers are stamped, in lockstep, with simulated time: the monotonic time the loop started
//! plus the simulated time, the clock of a lockstep deployment (the motor-driver passes it on
//! in its joint states, the controller's plans and estimates count in it, and the perception
//! matches each sweep to the estimate by it); in real time, with the monotonic clock at
//! publication. Payloads come from the core.
//!
//! [`run_process`] is the whole `cairn-sim` process behind its command line: config, course and
//! robot loaded, the deployment joined, [`run`] until a signal; its error says which exit class
//! it is (the workspace README's rule).

use std::path::PathBuf;
use std::time::Duration;

use cairn_robots::config::{load_robot, RobotLoadError};
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{monotonic_ns, PeriodicTimer, PublishError, Publisher, PublisherOpenError, Runtime, RuntimeInitError, Subscriber, SubscriberOpenError, Wake};
use shared_types::channels::{CAN_RX, CAN_TX, GROUND_TRUTH, POINT_CLOUD, SIM_IMU};
use shared_types::{CanFrame, CanFrameBatch, GroundTruth, Imu, PointCloud, MAX_CAN_FRAMES};

use crate::bus_faults::BusFaultStats;
use crate::config::{ClockConfig, ClockMode, SimConfig};
use crate::course::{Course, CourseLoadError};
use crate::motor::BusStats;
use crate::sim::{Sim, SimBuildError, SimOutput};

/// Why the simulator's loop stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum SimRunError {
    /// A reply or sensor channel could not be opened.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// The command channel could not be opened.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// Control periods simulated.
    pub steps: u64,
    /// Lockstep periods stepped after the timeout, without a command batch.
    pub timeouts: u64,
    /// Sweeps published.
    pub clouds: u64,
    /// Bus counters of the motors.
    pub bus: BusStats,
    /// What the bus fault injection did.
    pub faults: BusFaultStats,
    /// True when the fall detector fired.
    pub fallen: bool,
    /// Periods whose samples could not all be published (each logged, at powers of two).
    pub publish_failures: u64,
    /// Realtime: periods stepped late, to catch up with the wall clock.
    pub caught_up: u64,
    /// Realtime: periods of stalls longer than `max_catch_up_periods` that were not stepped
    /// (simulated time fell behind the wall clock by as much).
    pub lost_periods: u64,
    /// Realtime: the most periods one tick was late.
    pub longest_stall_periods: u64,
}

struct Ports {
    tx: Subscriber<CanFrameBatch>,
    rx: Publisher<CanFrameBatch>,
    imu: Publisher<Imu>,
    truth: Publisher<GroundTruth>,
    cloud: Publisher<PointCloud>,
}

impl Ports {
    fn open(runtime: &Runtime, mode: ClockMode) -> Result<Self, SimRunError> {
        // Lockstep sleeps until a batch is published; realtime reads its queue each tick.
        let wake = if mode == ClockMode::Lockstep { Wake::OnPublish } else { Wake::Poll };
        Ok(Self {
            tx: runtime.subscriber_with(&CAN_TX, CAN_TX.spec.buffer, wake)?,
            rx: runtime.publisher(&CAN_RX)?,
            imu: runtime.publisher(&SIM_IMU)?,
            truth: runtime.publisher(&GROUND_TRUTH)?,
            cloud: runtime.publisher(&POINT_CLOUD)?,
        })
    }

    /// Publishes a period's replies, IMU sample, ground truth and sweep (if one is ready);
    /// returns whether a sweep was.
    fn publish(&mut self, out: &SimOutput, now: u64) -> Result<bool, PublishError> {
        self.rx.publish_stamped(now, |b| {
            let n = out.replies.len().min(MAX_CAN_FRAMES);
            b.len = n as u32;
            b.frames[..n].copy_from_slice(&out.replies[..n]);
        })?;
        self.imu.publish_stamped(now, |s| {
            let h = s.header;
            *s = out.imu;
            s.header = h;
        })?;
        self.publish_world(out, now)
    }

    /// Publishes a period's ground truth and sweep (if one is ready): all a catch-up period
    /// publishes, its replies answering no command.
    fn publish_world(&mut self, out: &SimOutput, now: u64) -> Result<bool, PublishError> {
        self.truth.publish_stamped(now, |s| {
            let h = s.header;
            *s = out.ground_truth;
            s.header = h;
        })?;
        if out.cloud_ready {
            self.cloud.publish_stamped(now, |s| {
                let n = out.cloud.len as usize;
                s.len = out.cloud.len;
                s.world_pose_sensor = out.cloud.world_pose_sensor;
                s.points_sensor[..n].copy_from_slice(&out.cloud.points_sensor[..n]);
            })?;
        }
        Ok(out.cloud_ready)
    }
}

/// Runs `sim` on the deployment's channels until `shutdown`, or `clock.max_steps` periods.
pub fn run(runtime: &Runtime, sim: &mut Sim, clock: &ClockConfig, shutdown: &Shutdown, systemd: &mut Systemd) -> Result<RunSummary, SimRunError> {
    let mut ports = Ports::open(runtime, clock.mode)?;
    let mut out = SimOutput::default();
    let mut frames: Vec<CanFrame> = Vec::with_capacity(4 * MAX_CAN_FRAMES);
    let mut summary = RunSummary { steps: 0, timeouts: 0, clouds: 0, bus: BusStats::default(), faults: BusFaultStats::default(), fallen: false, publish_failures: 0, caught_up: 0, lost_periods: 0, longest_stall_periods: 0 };
    let period_ns = sim.config().control_period_ns;
    let mut timer = PeriodicTimer::new(period_ns);
    let timeout = Duration::from_millis(clock.lockstep_timeout_ms);
    let mut waited_ns = 0u64;
    let origin_ns = monotonic_ns();
    systemd.ready();
    while !shutdown.requested() && (clock.max_steps == 0 || summary.steps < clock.max_steps) {
        frames.clear();
        match clock.mode {
            ClockMode::Lockstep => match ports.tx.receive() {
                Some(batch) => {
                    frames.extend_from_slice(&batch.frames[..batch.len as usize]);
                    waited_ns = 0;
                }
                None => {
                    let start = monotonic_ns();
                    let woke = ports.tx.wait(timeout.saturating_sub(Duration::from_nanos(waited_ns)));
                    waited_ns += monotonic_ns() - start;
                    if woke && waited_ns < timeout.as_nanos() as u64 {
                        continue;
                    }
                    waited_ns = 0;
                    summary.timeouts += 1;
                }
            },
            ClockMode::Realtime => {
                let missed = timer.wait().missed;
                catch_up(sim, &mut ports, &mut out, clock.max_catch_up_periods, missed, &mut summary);
                while let Some(batch) = ports.tx.receive() {
                    frames.extend_from_slice(&batch.frames[..batch.len as usize]);
                }
            }
        }
        sim.step(&frames, &mut out);
        summary.steps += 1;
        if clock.mode == ClockMode::Lockstep && clock.max_real_time_factor > 0.0 {
            hold_to_rate(origin_ns, out.ground_truth.sim_time_ns, clock.max_real_time_factor);
        }
        let stamp_ns = match clock.mode {
            ClockMode::Lockstep => origin_ns + out.ground_truth.sim_time_ns,
            ClockMode::Realtime => monotonic_ns(),
        };
        let published = ports.publish(&out, stamp_ns);
        summary.count_publish(published);
        systemd.keep_alive(monotonic_ns());
    }
    summary.bus = sim.bus_stats();
    summary.faults = sim.bus_fault_stats();
    summary.fallen = out.ground_truth.fallen != 0;
    Ok(summary)
}

/// Steps the `missed` periods of a late realtime tick (at most `max` of them) without new
/// commands, publishing their ground truth and sweeps.
fn catch_up(sim: &mut Sim, ports: &mut Ports, out: &mut SimOutput, max: u64, missed: u64, summary: &mut RunSummary) {
    let stepped = missed.min(max);
    for _ in 0..stepped {
        sim.step(&[], out);
        summary.steps += 1;
        let published = ports.publish_world(out, monotonic_ns());
        summary.count_publish(published);
    }
    summary.caught_up += stepped;
    summary.longest_stall_periods = summary.longest_stall_periods.max(missed);
    if missed > stepped {
        summary.lost_periods += missed - stepped;
        tracing::warn!("stalled {missed} periods, more than clock.max_catch_up_periods ({max}): simulated time fell {} ms behind the wall clock ({} periods in all)", missed - stepped, summary.lost_periods);
    }
}

impl RunSummary {
    /// Counts a period's publication: a sweep, or a failure (logged at powers of two: a sample
    /// refused by validation is a simulator fault worth seeing, not a reason to end the world
    /// the rest of the stack is running in).
    fn count_publish(&mut self, published: Result<bool, PublishError>) {
        match published {
            Ok(true) => self.clouds += 1,
            Ok(false) => {}
            Err(e) => {
                self.publish_failures += 1;
                if self.publish_failures.is_power_of_two() {
                    tracing::error!("period {}: {e} ({} such periods so far)", self.steps, self.publish_failures);
                }
            }
        }
    }
}

/// Sleeps while simulated time `sim_ns` runs more than `factor` times ahead of the wall clock
/// since `origin_ns` (in whole milliseconds: sleeping every period would cost more than it
/// holds).
fn hold_to_rate(origin_ns: u64, sim_ns: u64, factor: f64) {
    let due_ns = origin_ns + (sim_ns as f64 / factor) as u64;
    let now = monotonic_ns();
    if due_ns > now + 1_000_000 {
        std::thread::sleep(Duration::from_nanos(due_ns - now));
    }
}

/// What the `cairn-sim` process is started with (its command line).
#[derive(Debug, Clone, Default)]
pub struct SimProcessOptions {
    /// TOML config; the built-in defaults if `None`.
    pub config: Option<PathBuf>,
    /// A named course or a course file; a flat floor if `None`.
    pub course: Option<String>,
    /// Overrides the config's `seed`.
    pub seed: Option<u64>,
    /// Runs the course's randomised variant with this seed.
    pub variant: Option<u64>,
}

/// Why the simulator process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum SimProcessError {
    /// The config file is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The course is unknown, unreadable or invalid.
    #[error(transparent)]
    Course(#[from] CourseLoadError),
    /// The robot config or URDF is invalid.
    #[error(transparent)]
    Robot(#[from] RobotLoadError),
    /// The robot, course and config do not make a simulator.
    #[error(transparent)]
    Build(#[from] SimBuildError),
    /// The deployment could not be joined.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// The loop stopped with an error.
    #[error(transparent)]
    Run(#[from] SimRunError),
}

impl ClassifyExit for SimProcessError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Config(_) | Self::Course(_) | Self::Robot(_) | Self::Build(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Signals(_) | Self::Run(_) => ExitClass::Runtime,
        }
    }
}

/// The `cairn-sim` process: loads the config, course and robot named by `options`, joins the
/// deployment of `CAIRN_DEPLOYMENT` and simulates until SIGTERM or SIGINT (or the config's
/// `clock.max_steps`).
pub fn run_process(options: &SimProcessOptions) -> Result<(), SimProcessError> {
    let mut config = match &options.config {
        Some(path) => SimConfig::load(path)?,
        None => SimConfig::default(),
    };
    if let Some(seed) = options.seed {
        config.seed = seed;
    }
    let mut course = match &options.course {
        Some(name) => Course::find(name)?,
        None => Course::flat(0.8),
    };
    if let Some(v) = options.variant {
        course = course.randomized(v);
    }
    let robot = load_robot(&config.robot_config, None)?;
    let mut sim = Sim::new(&config, &robot, &course)?;
    let runtime = Runtime::from_env("cairn-sim")?;
    let shutdown = Shutdown::install().map_err(SimProcessError::Signals)?;
    cairn_runtime::rt::apply(&config.realtime).log();
    let mut systemd = Systemd::from_env();
    tracing::info!(course = %course.name, clock = ?config.clock.mode, seed = config.seed, "simulating");
    let s = run(&runtime, &mut sim, &config.clock, &shutdown, &mut systemd)?;
    systemd.stopping();
    tracing::info!(steps = s.steps, timeouts = s.timeouts, clouds = s.clouds, fallen = s.fallen, caught_up = s.caught_up, lost_periods = s.lost_periods, longest_stall_periods = s.longest_stall_periods, bus = ?s.bus, faults = ?s.faults, "stopped");
    Ok(())
}
