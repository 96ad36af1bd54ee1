//! The controller process's shell: opens the channels, applies the real-time setup and runs
//! [`Controller::tick`] once per joint-state sample, which paces it (the motor-driver's 1 kHz on
//! the robot, the simulator's lockstep in tests).
//!
//! Each tick reads the newest IMU sample, the next operator-mode request, the newest planar
//! regions, supervisor health and footstep plan, hands them to [`TickCore::tick`] (the steps
//! shared with replay, [`crate::replay`]), and publishes the joint command, the status (naming
//! every sample applied and the command published) and the estimate. The plans' clock
//! is the joint-state sample's stamp (`CLOCK_MONOTONIC`, as `FootstepPlan::start_ns`), or with
//! `clock = "ticks"` one period per sample from the first stamp (lockstep simulation). A refused
//! plan is logged and counted, never executed; so is a plan of a planner the supervisor's health
//! lists as inactive ([`crate::plan_source`]: during a hot-swap only the active planner moves
//! the robot). The newest planar regions are kept (copied once into a buffer allocated at
//! start), handed over with each plan and, when a new sample arrives, given to the running
//! plan, so that adjusted steps stay on the regions they were planned on as now perceived.
//! Without an IMU sample no command is published:
//! the driver's command timeout then damps, as it must with a controller that cannot see.

use std::path::Path;
use std::time::Duration;

use cairn_robots::config::{load_robot, RobotLoadError};
use cairn_runtime::clock::monotonic_ns;
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::stats::{TickStats, TickSummary};
use cairn_runtime::{Publisher, PublisherOpenError, Received, Runtime, RuntimeInitError, Subscriber, SubscriberOpenError, Wake};
use shared_types::channels::{CONTROLLER_STATUS, ESTIMATOR_STATE, FOOTSTEP_PLAN, IMU, JOINT_COMMAND, JOINT_STATE, OPERATOR_MODE, PLANAR_REGIONS, SUPERVISOR_HEALTH};
use shared_types::{ControllerStatus, EstimatorState, FootstepPlan, Imu, JointCommand, JointState, OperatorMode, PlanarRegions, SupervisorHealth};
use tracing::{info, warn};

use crate::config::ControllerConfig;
use crate::controller::{Controller, ControllerCreateError, ControllerOutput};
use crate::tick_core::{PlanOutcome, TickCore, TickEvents, TickInputs};

/// Why the controller process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ControllerRunError {
    /// The config file is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The robot config or URDF is invalid.
    #[error(transparent)]
    Robot(#[from] RobotLoadError),
    /// The controller refused the robot or its QP config.
    #[error(transparent)]
    Create(#[from] ControllerCreateError),
    /// The deployment could not be joined.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// A command, status or estimate channel could not be opened for writing.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// A state, IMU, mode, plan or regions channel could not be opened for reading.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
}

impl ClassifyExit for ControllerRunError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Config(_) | Self::Robot(_) | Self::Create(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Publisher(_) | Self::Subscriber(_) | Self::Signals(_) => ExitClass::Runtime,
        }
    }
}

/// What a run did, for the log.
#[derive(Debug, Clone, Copy)]
pub struct RunSummary {
    /// The controller's counters.
    pub counters: crate::controller::ControllerCounters,
    /// Tick timing of the last window.
    pub ticks: TickSummary,
    /// Footstep plans refused.
    pub plans_refused: u64,
    /// Footstep plans ignored: written by a planner the supervisor's health listed as inactive
    /// (a hot-swap's replacement before it took over).
    pub plans_ignored: u64,
    /// Samples that could not be published.
    pub publish_errors: u64,
}

/// Loads `config_path`, joins the deployment of `CAIRN_DEPLOYMENT` and runs until SIGTERM.
pub fn run_process(config_path: &Path) -> Result<RunSummary, ControllerRunError> {
    let config = ControllerConfig::load(config_path)?;
    let robot = load_robot(&config.robot_config, None)?;
    let shutdown = Shutdown::install().map_err(ControllerRunError::Signals)?;
    let runtime = Runtime::from_env("controller")?;
    cairn_runtime::rt::apply(&config.realtime).log();
    let controller = Controller::new(&robot, config)?;
    run(&runtime, controller, &shutdown)
}

/// Runs `controller` on the channels of `runtime` until `shutdown`.
pub fn run(runtime: &Runtime, mut controller: Controller, shutdown: &Shutdown) -> Result<RunSummary, ControllerRunError> {
    let mut channels = Channels::open(runtime)?;
    let mut state = LoopState::new(controller.config());
    let mut systemd = Systemd::from_env();
    systemd.ready();
    info!("controller ready: {} Hz, waiting for joint states", controller.config().control_rate_hz);
    while !shutdown.requested() {
        if !channels.states.wait(Duration::from_millis(100)) {
            // Waiting for the driver is not a hang: a stalled loop stops pinging, a waiting one
            // does not (systemd would restart a healthy controller while the driver restarts).
            systemd.keep_alive(monotonic_ns());
            continue;
        }
        let Some(joint_state) = channels.states.latest() else { continue };
        let Some(end_ns) = state.tick(&mut controller, &channels, joint_state) else { continue };
        state.publish(&mut channels);
        systemd.keep_alive(end_ns);
    }
    systemd.stopping();
    let summary = RunSummary { counters: controller.counters(), ticks: state.stats.summary(), plans_refused: state.plans_refused, plans_ignored: state.plans_ignored, publish_errors: state.publish_errors };
    info!("controller stopped: {summary:?}");
    Ok(summary)
}

/// The channels the loop reads and writes, all opened before the first tick.
struct Channels {
    /// Paces the loop: it wakes on every publish.
    states: Subscriber<JointState>,
    imus: Subscriber<Imu>,
    modes: Subscriber<OperatorMode>,
    plans: Subscriber<FootstepPlan>,
    region_samples: Subscriber<PlanarRegions>,
    health: Subscriber<SupervisorHealth>,
    command_pub: Publisher<JointCommand>,
    status_pub: Publisher<ControllerStatus>,
    estimate_pub: Publisher<EstimatorState>,
}

impl Channels {
    fn open(runtime: &Runtime) -> Result<Self, ControllerRunError> {
        Ok(Self {
            states: runtime.subscriber_with(&JOINT_STATE, JOINT_STATE.spec.buffer, Wake::OnPublish)?,
            imus: runtime.subscriber_with(&IMU, IMU.spec.buffer, Wake::Poll)?,
            modes: runtime.subscriber_with(&OPERATOR_MODE, OPERATOR_MODE.spec.buffer, Wake::Poll)?,
            plans: runtime.subscriber_with(&FOOTSTEP_PLAN, FOOTSTEP_PLAN.spec.buffer, Wake::Poll)?,
            region_samples: runtime.subscriber_with(&PLANAR_REGIONS, PLANAR_REGIONS.spec.buffer, Wake::Poll)?,
            health: runtime.subscriber_with(&SUPERVISOR_HEALTH, SUPERVISOR_HEALTH.spec.buffer, Wake::Poll)?,
            command_pub: runtime.publisher(&JOINT_COMMAND)?,
            status_pub: runtime.publisher(&CONTROLLER_STATUS)?,
            estimate_pub: runtime.publisher(&ESTIMATOR_STATE)?,
        })
    }
}

/// What the loop carries from one tick to the next, all allocated before the first.
struct LoopState {
    /// The inputs carried between ticks and the tick's steps (shared with replay).
    core: TickCore,
    plans_ignored: u64,
    period_ns: u64,
    stats: TickStats,
    out: ControllerOutput,
    plans_refused: u64,
    publish_errors: u64,
}

impl LoopState {
    fn new(config: &ControllerConfig) -> Self {
        let period_ns = config.period_ns();
        Self {
            core: TickCore::new(config),
            plans_ignored: 0,
            period_ns,
            stats: TickStats::new(period_ns, 4096),
            out: ControllerOutput::default(),
            plans_refused: 0,
            publish_errors: 0,
        }
    }

    /// One tick on `joint_state`: reads the other inputs, ticks the controller into `self.out`
    /// ([`TickCore::tick`]) and times it. Returns the tick's end time, or `None` (nothing to
    /// publish) while no IMU sample has arrived.
    fn tick(&mut self, controller: &mut Controller, channels: &Channels, joint_state: Received<JointState>) -> Option<u64> {
        let start_ns = monotonic_ns();
        if !self.core.take_imu(channels.imus.latest().as_deref()) {
            return None;
        }
        let mode = channels.modes.receive();
        let regions = channels.region_samples.latest();
        let health = channels.health.latest();
        let plan = channels.plans.latest();
        let inputs = TickInputs { mode: mode.as_deref(), regions: regions.as_deref(), health: health.as_deref(), plan: plan.as_deref() };
        let events = self.core.tick(controller, &joint_state, inputs, &mut self.out)?;
        drop((joint_state, mode, regions, health, plan));
        let end_ns = monotonic_ns();
        self.stats.record(start_ns, end_ns);
        self.out.status.tick_compute_ns = end_ns - start_ns;
        self.out.status.tick_period_ns = self.period_ns;
        self.out.status.overruns = self.stats.overruns();
        self.log(events);
        Some(end_ns)
    }

    /// Logs a mode change and counts the plans ignored and refused (logged at powers of two
    /// for ignored ones).
    fn log(&mut self, events: TickEvents) {
        if let Some((kind, mode)) = events.mode {
            info!("operator asked for {kind:?}: now {mode:?}");
        }
        match events.plan {
            PlanOutcome::None | PlanOutcome::Executed => {}
            PlanOutcome::Ignored { writer_id } => {
                self.plans_ignored += 1;
                if self.plans_ignored.is_power_of_two() {
                    info!("ignored a plan of planner pid {} (not the active one; {} so far)", cairn_runtime::writer_pid(writer_id), self.plans_ignored);
                }
            }
            PlanOutcome::Refused(e) => {
                self.plans_refused += 1;
                warn!("{e}");
            }
        }
    }

    /// Publishes the last tick's command, status (naming the command published) and estimate,
    /// stamped with the tick's time on the plans' clock (the planners count their plans from the
    /// estimate's stamp, and the perception places sweeps by it); failures are counted and
    /// logged at powers of two.
    fn publish(&mut self, channels: &mut Channels) {
        let (out, now) = (&self.out, self.core.now_ns());
        let command = channels.command_pub.publish_stamped(now, |c| *c = out.command);
        let command_header = command.as_ref().copied().unwrap_or_default();
        let results = [
            command.err(),
            channels
                .status_pub
                .publish_stamped(now, |s| {
                    *s = out.status;
                    s.command = command_header;
                })
                .err(),
            channels.estimate_pub.publish_stamped(now, |e| *e = out.estimate).err(),
        ];
        for e in results.into_iter().flatten() {
            self.publish_errors += 1;
            if self.publish_errors.is_power_of_two() {
                warn!("publish failed ({} so far): {e}", self.publish_errors);
            }
        }
    }
}
