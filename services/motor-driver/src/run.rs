//! The process shell around [`Driver`]: opens the channels and the bus, enters motor mode
//! (refusing to start when a motor does not answer), runs the periodic cycle, and exits motor
//! mode on shutdown (SIGTERM, SIGINT).
//!
//! One cycle: read the newest command, e-stop and re-arm request; step the core with the replies
//! of the last exchange; publish joint state and pass the IMU through; then exchange (send every
//! motor its frame, collect replies until the reply deadline). Nothing here allocates in the
//! loop except the log line of a safety transition or a bus error.
//!
//! The IMU pass-through republishes the simulator's `SIM_IMU` on `IMU` with the `sim` backend;
//! on the robot the IMU has its own driver (not part of this process yet).

use std::path::Path;
use std::time::Duration;

use cairn_bus_protocol::mit::MitSpecial;
use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{
    monotonic_ns, PeriodicTimer, PublishError, Publisher, PublisherOpenError, Received, Runtime, RuntimeInitError, Subscriber, SubscriberOpenError, Wake,
};
use shared_types::channels::{ESTOP, IMU, JOINT_COMMAND, JOINT_STATE, SIM_IMU, SUPERVISOR_REQUEST};
use shared_types::{CanFrame, EStop, Imu, JointCommand, JointState, SupervisorAction, SupervisorRequest};
use tracing::{error, info, warn};

use crate::bus::{Bus, BusExchangeError, Frames};
use crate::config::{Backend, DriverConfigLoadError, DriverSetup, Pacing};
use crate::core::{DampReason, Driver, DriverCounters, DriverCreateError, DriverInput, DriverOutput, Safety};
use crate::sim_bus::{SimBus, SimBusOpenError};
use crate::socketcan_bus::{SocketCanBus, SocketCanOpenError};

/// Start-up was refused.
#[derive(Debug, thiserror::Error)]
pub enum DriverStartError {
    /// Motors did not answer "enter motor mode".
    #[error("refusing to start: {} motor(s) did not answer \"enter motor mode\" within {timeout_ms} ms: {}", joints.len(), joints.join(", "))]
    MotorsSilent {
        /// The silent motors, as `joint (bus B id I)`.
        joints: Vec<String>,
        /// How long start-up waited.
        timeout_ms: u64,
    },
    /// The bus failed during start-up.
    #[error("refusing to start: {0}")]
    Bus(#[from] BusExchangeError),
}

/// Running the driver process failed.
#[derive(Debug, thiserror::Error)]
pub enum DriverRunError {
    /// The configuration is wrong.
    #[error(transparent)]
    Config(#[from] DriverConfigLoadError),
    /// The runtime could not join the deployment.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// A joint-state or IMU channel could not be opened for writing.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// A command, e-stop, request or IMU channel could not be opened for reading.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// The simulator's bus could not be opened.
    #[error(transparent)]
    SimBus(#[from] SimBusOpenError),
    /// A CAN interface could not be opened.
    #[error(transparent)]
    SocketCan(#[from] SocketCanOpenError),
    /// The resolved parameters cannot drive the core.
    #[error("driver parameters: {0}")]
    Create(#[from] DriverCreateError),
    /// Start-up was refused.
    #[error(transparent)]
    Start(#[from] DriverStartError),
    /// The signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
}

impl ClassifyExit for DriverRunError {
    fn exit_class(&self) -> ExitClass {
        match self {
            // The resolved parameters come from the config files.
            Self::Config(_) | Self::Create(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            // Motors that do not answer are a failure of the run (power, wiring), like a CAN
            // interface that cannot be opened.
            Self::Publisher(_) | Self::Subscriber(_) | Self::SimBus(_) | Self::SocketCan(_) | Self::Start(_) | Self::Signals(_) => ExitClass::Runtime,
        }
    }
}

/// What a run did, for the final log line and the tests.
#[derive(Debug, Clone, Copy)]
pub struct RunSummary {
    /// The core's counts.
    pub counters: DriverCounters,
    /// Exchanges that failed.
    pub bus_errors: u64,
    /// Replies dropped as late.
    pub late_frames: u64,
    /// Ticks that started a period or more late.
    pub overruns: u64,
}

/// The process: loads `config_path`, joins the deployment of `CAIRN_DEPLOYMENT` and runs until
/// SIGTERM or SIGINT.
pub fn run_process(config_path: &Path) -> Result<RunSummary, DriverRunError> {
    let setup = DriverSetup::load(config_path)?;
    let shutdown = Shutdown::install().map_err(DriverRunError::Signals)?;
    let runtime = Runtime::from_env("motor-driver")?;
    cairn_runtime::rt::apply(&setup.config.realtime).log();
    match setup.config.backend {
        Backend::Sim => {
            let bus = SimBus::open(&runtime)?;
            run(&setup, &runtime, bus, true, &shutdown)
        }
        Backend::Socketcan => {
            let bus = SocketCanBus::open(&setup.config.interfaces)?;
            run(&setup, &runtime, bus, false, &shutdown)
        }
    }
}

fn reason_text(s: Safety) -> &'static str {
    match s {
        Safety::Waiting => "waiting for the first command (damping)",
        Safety::Armed => "armed",
        Safety::Damping(DampReason::CommandTimeout) => "damping: command timeout",
        Safety::Damping(DampReason::EStop) => "damping: e-stop",
        Safety::Damping(DampReason::MotorLost { .. }) => "damping: critical motor lost",
    }
}

/// Counts a failed publish; logs the first failures in full, then ever more rarely (powers of
/// two), never a flood and never a format on a cycle that does not log.
fn count_publish_error(errors: &mut u64, e: PublishError) {
    *errors += 1;
    if errors.is_power_of_two() {
        warn!("sample not published ({errors} so far): {e}");
    }
}

/// Runs the driver over `bus` until `shutdown` is requested; `imu_passthrough` republishes the
/// simulator's IMU on `IMU`.
pub fn run<B: Bus<Frame = CanFrame>>(
    setup: &DriverSetup,
    runtime: &Runtime,
    mut bus: B,
    imu_passthrough: bool,
    shutdown: &Shutdown,
) -> Result<RunSummary, DriverRunError> {
    let mut driver = Driver::new(setup.params.clone())?;
    let mut channels = DriverChannels::open(runtime, imu_passthrough, setup.config.pacing)?;
    let mut frames = Frames::default();
    let mut replies = Frames::default();
    let startup_ns = setup.config.startup_timeout_ms * 1_000_000;
    enter_motor_mode(setup, &driver, &mut bus, &mut frames, &mut replies, startup_ns)?;
    info!("{} motors in motor mode; cycle {} us, backend {:?}", driver.motors(), setup.period_ns / 1000, setup.config.backend);
    let (bus_errors, overruns) = serve(setup, &mut driver, &mut bus, &mut channels, &mut replies, shutdown);
    exit_motor_mode(&driver, &mut bus, &mut frames, &mut replies, startup_ns);
    let summary = RunSummary { counters: driver.counters(), bus_errors, late_frames: bus.late_frames(), overruns };
    info!("motors out of motor mode; {summary:?}");
    Ok(summary)
}

/// The channels the loop reads and writes.
struct DriverChannels {
    commands: Subscriber<JointCommand>,
    estops: Subscriber<EStop>,
    requests: Subscriber<SupervisorRequest>,
    /// The simulator's IMU, with `imu_passthrough`.
    imu_in: Option<Subscriber<Imu>>,
    /// The newest IMU sample passed through, repeated while a lockstep simulator waits for
    /// the controller's first command.
    last_imu: Option<Imu>,
    state_pub: Publisher<JointState>,
    imu_pub: Publisher<Imu>,
}

impl DriverChannels {
    fn open(runtime: &Runtime, imu_passthrough: bool, pacing: Pacing) -> Result<Self, DriverRunError> {
        // Lockstep sleeps until the command is published; the timer reads the queue each cycle.
        let wake = if pacing == Pacing::Lockstep { Wake::OnPublish } else { Wake::Poll };
        let commands = runtime.subscriber_with(&JOINT_COMMAND, JOINT_COMMAND.spec.buffer, wake)?;
        let estops = runtime.subscriber_with(&ESTOP, ESTOP.spec.buffer, Wake::Poll)?;
        let requests = runtime.subscriber_with(&SUPERVISOR_REQUEST, SUPERVISOR_REQUEST.spec.buffer, Wake::Poll)?;
        let imu_in = if imu_passthrough { Some(runtime.subscriber_with(&SIM_IMU, SIM_IMU.spec.buffer, Wake::Poll)?) } else { None };
        let state_pub = runtime.publisher(&JOINT_STATE)?;
        let imu_pub = runtime.publisher(&IMU)?;
        Ok(Self { commands, estops, requests, imu_in, last_imu: None, state_pub, imu_pub })
    }

    /// Whether a re-arm request arrived since the last call (drains the requests).
    fn rearm_requested(&self) -> bool {
        let mut rearm = false;
        while let Some(r) = self.requests.receive() {
            rearm |= SupervisorAction::from_code(r.action) == Some(SupervisorAction::Rearm);
        }
        rearm
    }

    /// Publishes the joint state of `out` and passes the newest IMU sample through, counting
    /// failures in `errors`.
    /// `stamp_ns` stamps the joint state (the monotonic clock if `None`); a passed-through IMU
    /// sample then keeps the simulator's stamp too.
    fn publish(&mut self, out: &DriverOutput, stamp_ns: Option<u64>, errors: &mut u64) {
        let fresh = self.imu_in.as_ref().and_then(|s| s.latest()).map(|i| *i);
        // A lockstep simulator that has not stepped yet sent its last sample before the
        // controller listened: repeat it, or the controller never sees an IMU and never commands.
        let imu = fresh.or(if stamp_ns.is_some() { self.last_imu } else { None });
        // The IMU first: the controller ticks when the joint state arrives and reads the IMU
        // then, so the two of one period must both be there.
        if let Some(imu) = imu {
            self.last_imu = Some(imu);
            let imu_stamp_ns = if stamp_ns.is_some() { imu.header.stamp_ns } else { monotonic_ns() };
            if let Err(e) = self.imu_pub.publish_stamped(imu_stamp_ns, |m| *m = imu) {
                count_publish_error(errors, e);
            }
        }
        if let Err(e) = self.state_pub.publish_stamped(stamp_ns.unwrap_or_else(monotonic_ns), |s| *s = out.state) {
            count_publish_error(errors, e);
        }
    }
}

/// Puts every motor in motor mode, waiting up to `startup_ns`; `replies` keeps their answers for
/// the first cycle. Refuses to start, naming them, when motors stay silent (the others are taken
/// back out of motor mode first).
fn enter_motor_mode<B: Bus<Frame = CanFrame>>(
    setup: &DriverSetup,
    driver: &Driver,
    bus: &mut B,
    frames: &mut Frames,
    replies: &mut Frames,
    startup_ns: u64,
) -> Result<(), DriverStartError> {
    driver.special_frames(MitSpecial::EnterMotorMode, frames);
    bus.exchange(frames.as_slice(), driver.motors(), monotonic_ns() + startup_ns, replies)?;
    let silent = driver.silent_motors(replies.as_slice());
    if silent.is_empty() {
        return Ok(());
    }
    // Leave the motors that did answer as we found them.
    exit_motor_mode(driver, bus, frames, &mut Frames::default(), startup_ns);
    let joints = silent
        .iter()
        .map(|&i| {
            let a = &driver.params().actuators[i];
            format!("{} (bus {} id {})", a.joint, a.bus, a.can_id)
        })
        .collect();
    Err(DriverStartError::MotorsSilent { joints, timeout_ms: setup.config.startup_timeout_ms })
}

/// Takes every motor out of motor mode, waiting up to `startup_ns` for `replies`; a failure is
/// logged (there is nothing more to do about it).
fn exit_motor_mode<B: Bus<Frame = CanFrame>>(driver: &Driver, bus: &mut B, frames: &mut Frames, replies: &mut Frames, startup_ns: u64) {
    driver.special_frames(MitSpecial::ExitMotorMode, frames);
    if let Err(e) = bus.exchange(frames.as_slice(), driver.motors(), monotonic_ns() + startup_ns, replies) {
        error!("exit motor mode failed: {e}");
    }
}

/// The cycle until `shutdown` is requested, between systemd's ready and stopping notices;
/// returns the failed exchanges and the timer's overruns (none in lockstep).
fn serve<B: Bus<Frame = CanFrame>>(
    setup: &DriverSetup,
    driver: &mut Driver,
    bus: &mut B,
    channels: &mut DriverChannels,
    replies: &mut Frames,
    shutdown: &Shutdown,
) -> (u64, u64) {
    let n = driver.motors();
    let mut systemd = Systemd::from_env();
    systemd.ready();
    let mut pace = Pace::new(setup);
    let mut out = DriverOutput::default();
    let mut last_safety = driver.safety();
    let mut invalid_seen = 0;
    let mut bus_errors = 0u64;
    let mut publish_errors = 0u64;
    let reply_ns = setup.config.reply_timeout_us * 1000;
    let mut commanded = false;
    while !shutdown.requested() {
        let (woke_ns, command) = pace.next_cycle(&channels.commands);
        let invalid = channels.commands.stats().invalid;
        let estop = channels.estops.latest().map(|e| e.engaged != 0);
        let rearm = channels.rearm_requested();
        // In lockstep the simulator's stamp is the deployment's clock (simulated time).
        let stamp_ns = if pace.is_lockstep() { bus.reply_stamp_ns() } else { None };
        let input = DriverInput {
            now_ns: stamp_ns.unwrap_or(woke_ns),
            command: command.as_deref(),
            commands_refused_upstream: invalid.saturating_sub(invalid_seen),
            estop,
            rearm,
            replies: replies.as_slice(),
        };
        invalid_seen = invalid;
        let input_had_command = input.command.is_some();
        driver.step(&input, &mut out);
        drop(command);
        channels.publish(&out, stamp_ns, &mut publish_errors);
        if out.safety != last_safety {
            log_transition(driver, out.safety);
            last_safety = out.safety;
        }
        commanded |= input_had_command;
        // A lockstep simulator steps on each exchange: it waits for the controller's first
        // command, so that how long the controller takes to start never changes the run.
        if pace.is_lockstep() && !commanded {
            systemd.keep_alive(woke_ns);
            continue;
        }
        if let Err(e) = bus.exchange(out.frames.as_slice(), n, monotonic_ns() + reply_ns, replies) {
            bus_errors += 1;
            // Powers of two: the first errors in full, then ever more rarely, never a flood.
            if bus_errors.is_power_of_two() {
                error!("bus exchange failed ({bus_errors} so far): {e}");
            }
        }
        systemd.keep_alive(woke_ns);
    }
    systemd.stopping();
    (bus_errors, pace.overruns())
}

/// What starts a cycle (the config's `pacing`).
enum Pace {
    /// The periodic timer.
    Timer(PeriodicTimer),
    /// The controller's next command, or the wait running out.
    Lockstep { wait: Duration },
}

impl Pace {
    fn new(setup: &DriverSetup) -> Self {
        match setup.config.pacing {
            Pacing::Timer => Self::Timer(PeriodicTimer::new(setup.period_ns)),
            Pacing::Lockstep => Self::Lockstep { wait: Duration::from_millis(setup.config.lockstep_command_wait_ms) },
        }
    }

    fn is_lockstep(&self) -> bool {
        matches!(self, Self::Lockstep { .. })
    }

    /// Waits for the next cycle; returns when it started (`CLOCK_MONOTONIC`) and the newest
    /// command received since the last cycle.
    fn next_cycle(&mut self, commands: &Subscriber<JointCommand>) -> (u64, Option<Received<JointCommand>>) {
        match self {
            Self::Timer(timer) => {
                let tick = timer.wait();
                (tick.woke_ns, commands.latest())
            }
            Self::Lockstep { wait } => {
                let start = monotonic_ns();
                let deadline = start + wait.as_nanos() as u64;
                loop {
                    let command = commands.latest();
                    let now = monotonic_ns();
                    if command.is_some() || now >= deadline {
                        return (now, command);
                    }
                    commands.wait(Duration::from_nanos(deadline - now));
                }
            }
        }
    }

    fn overruns(&self) -> u64 {
        match self {
            Self::Timer(timer) => timer.overruns(),
            Self::Lockstep { .. } => 0,
        }
    }
}

/// Logs a change of the safety state to `safety`, naming a lost motor.
fn log_transition(driver: &Driver, safety: Safety) {
    match safety {
        Safety::Damping(DampReason::MotorLost { joint }) => {
            if let Some(a) = driver.params().actuators.get(joint) {
                warn!("{}: {} (bus {} id {}) stopped replying", reason_text(safety), a.joint, a.bus, a.can_id);
            }
        }
        s => info!("{}", reason_text(s)),
    }
}
