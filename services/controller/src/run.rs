//! The controller process's shell: opens the channels, applies the real-time setup and runs
//! [`Controller::tick`] once per joint-state sample, which paces it (the motor-driver's 1 kHz on
//! the robot, the simulator's lockstep in tests).
//!
//! Each tick reads the newest IMU sample, every operator-mode request and the newest footstep
//! plan, ticks, and publishes the joint command, the status and the estimate. The plans' clock
//! is the joint-state sample's stamp (`CLOCK_MONOTONIC`, as `FootstepPlan::start_ns`), or with
//! `clock = "ticks"` one period per sample from the first stamp (lockstep simulation). A refused
//! plan is logged and counted, never executed. The newest planar regions are kept (copied once
//! into a buffer allocated at start) and handed over with each plan, so that adjusted steps stay
//! on the regions they were planned on. Without an IMU sample no command is published:
//! the driver's command timeout then damps, as it must with a controller that cannot see.

use std::path::Path;
use std::time::Duration;

use cairn_robots::config::{load_robot, RobotLoadError};
use cairn_runtime::clock::monotonic_ns;
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::stats::{TickStats, TickSummary};
use cairn_runtime::{PublisherOpenError, Runtime, RuntimeInitError, SubscriberOpenError, Wake};
use shared_types::channels::{CONTROLLER_STATUS, ESTIMATOR_STATE, FOOTSTEP_PLAN, IMU, JOINT_COMMAND, JOINT_STATE, OPERATOR_MODE, PLANAR_REGIONS};
use shared_types::{OperatorModeKind, PlanarRegions};
use tracing::{info, warn};

use crate::config::{ClockSource, ControllerConfig, StartMode};
use crate::controller::{Controller, ControllerCreateError, ControllerInput, ControllerOutput};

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
    /// Samples that could not be published.
    pub publish_errors: u64,
}

/// Loads `config_path`, joins the deployment of `CAIRN_DEPLOYMENT` and runs until SIGTERM.
pub fn run_process(config_path: &Path) -> Result<RunSummary, ControllerRunError> {
    let config = ControllerConfig::load(config_path)?;
    let robot = load_robot(&config.robot_config, None)?;
    let shutdown = Shutdown::install().map_err(ControllerRunError::Signals)?;
    let runtime = Runtime::from_env("controller")?;
    let rt = cairn_runtime::rt::apply(&config.realtime);
    for a in &rt.applied {
        info!("real-time: {a}");
    }
    for w in &rt.warnings {
        warn!("real-time: {w}");
    }
    let controller = Controller::new(&robot, config)?;
    run(&runtime, controller, &shutdown)
}

/// Runs `controller` on the channels of `runtime` until `shutdown`.
pub fn run(runtime: &Runtime, mut controller: Controller, shutdown: &Shutdown) -> Result<RunSummary, ControllerRunError> {
    let states = runtime.subscriber_with(&JOINT_STATE, JOINT_STATE.spec.buffer, Wake::OnPublish)?;
    let imus = runtime.subscriber_with(&IMU, IMU.spec.buffer, Wake::Poll)?;
    let modes = runtime.subscriber_with(&OPERATOR_MODE, OPERATOR_MODE.spec.buffer, Wake::Poll)?;
    let plans = runtime.subscriber_with(&FOOTSTEP_PLAN, FOOTSTEP_PLAN.spec.buffer, Wake::Poll)?;
    let region_samples = runtime.subscriber_with(&PLANAR_REGIONS, PLANAR_REGIONS.spec.buffer, Wake::Poll)?;
    // About 0.8 MB: allocated here, never in the loop.
    let mut regions: Box<PlanarRegions> = bytemuck::zeroed_box();
    let mut have_regions = false;
    let mut command_pub = runtime.publisher(&JOINT_COMMAND)?;
    let mut status_pub = runtime.publisher(&CONTROLLER_STATUS)?;
    let mut estimate_pub = runtime.publisher(&ESTIMATOR_STATE)?;
    let period_ns = (1e9 / controller.config().control_rate_hz) as u64;
    let mut stats = TickStats::new(period_ns, 4096);
    let mut out = ControllerOutput::default();
    let mut imu = None;
    let mut pending_start = controller.config().start_mode == StartMode::StandUp;
    let clock = controller.config().clock;
    let mut first_stamp_ns = None;
    let mut ticks = 0u64;
    let mut plans_refused = 0u64;
    let mut publish_errors = 0u64;
    let mut systemd = Systemd::from_env();
    systemd.ready();
    info!("controller ready: {} Hz, waiting for joint states", controller.config().control_rate_hz);
    while !shutdown.requested() {
        if !states.wait(Duration::from_millis(100)) {
            continue;
        }
        let Some(state) = states.latest() else { continue };
        let start_ns = monotonic_ns();
        if let Some(i) = imus.latest() {
            imu = Some(*i);
        }
        let Some(imu_now) = imu else { continue };
        let origin = *first_stamp_ns.get_or_insert(state.header.stamp_ns);
        let now_ns = match clock {
            ClockSource::Stamp => state.header.stamp_ns,
            ClockSource::Ticks => origin + ticks * period_ns,
        };
        ticks += 1;
        if pending_start {
            // The first tick reads the posture the stand-up blends from.
            pending_start = false;
            controller.tick(&ControllerInput { now_ns, joint_state: &state, imu: &imu_now }, &mut out);
            controller.request_mode(OperatorModeKind::StandUp, now_ns);
        }
        while let Some(m) = modes.receive() {
            if let Some(kind) = OperatorModeKind::from_code(m.mode) {
                let mode = controller.request_mode(kind, now_ns);
                info!("operator asked for {kind:?}: now {mode:?}");
            }
        }
        if let Some(r) = region_samples.latest() {
            // A byte copy: no 0.8 MB temporary on the stack.
            bytemuck::bytes_of_mut(&mut *regions).copy_from_slice(bytemuck::bytes_of(&*r));
            have_regions = true;
        }
        if let Some(plan) = plans.latest() {
            if let Err(e) = controller.set_plan(&plan, have_regions.then_some(&*regions), now_ns) {
                plans_refused += 1;
                warn!("{e}");
            }
        }
        controller.tick(&ControllerInput { now_ns, joint_state: &state, imu: &imu_now }, &mut out);
        drop(state);
        let end_ns = monotonic_ns();
        stats.record(start_ns, end_ns);
        out.status.tick_compute_ns = end_ns - start_ns;
        out.status.tick_period_ns = period_ns;
        out.status.overruns = stats.overruns();
        let results = [
            command_pub.publish(|c| *c = out.command).err(),
            status_pub.publish(|s| *s = out.status).err(),
            estimate_pub.publish(|e| *e = out.estimate).err(),
        ];
        for e in results.into_iter().flatten() {
            publish_errors += 1;
            if publish_errors.is_power_of_two() {
                warn!("publish failed ({publish_errors} so far): {e}");
            }
        }
        systemd.keep_alive(end_ns);
    }
    systemd.stopping();
    let summary = RunSummary { counters: controller.counters(), ticks: stats.summary(), plans_refused, publish_errors };
    info!("controller stopped: {summary:?}");
    Ok(summary)
}
