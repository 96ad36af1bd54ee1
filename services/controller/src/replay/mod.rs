//! Replay: the recorded inputs of a run fed through this build's controller, tick by tick, and
//! its joint commands compared with the recorded ones (`cairn replay RUN.mcap`), for regression
//! checks.
//!
//! Every `controller/status` sample names the samples its tick applied (the `input_*` headers:
//! joint state, IMU, mode request, plan, regions, health) and the command it published
//! (`command`). Replay walks the statuses of each controller instance (one writer id; a restart
//! is a new one, replayed by a fresh controller that starts from the posture it found) in
//! sequence order, hands the same samples to the same [`TickCore`] the process runs, and
//! compares each command it produces with the recorded one bit for bit ([`compare`]). A sample
//! is handed over on the tick whose status first names it, as the process took it then.
//!
//! The controller is built from the config given (its `clock` must be the recorded run's for
//! the commands to agree). Replay refuses, naming what is missing: a truncated file, a missing
//! channel, a channel of another layout (an older build's recording), a status sequence that
//! does not start at the instance's first tick or has a gap, and a status naming a sample that
//! is not in the recording, except for an instance's last status: a recorder stopped while the
//! controller ran may hold the last status but not its command, and that tick is counted as
//! cut ([`ReplayReport::ticks_cut_at_end`]).

pub mod compare;
mod recorded;
mod report;

use std::path::{Path, PathBuf};

use cairn_recorder::{Recording, RecordingEnd, RecordingReadError};
use cairn_robots::config::{load_robot, Robot, RobotLoadError};
use cairn_runtime::config::ConfigLoadError;
use shared_types::channels::{CONTROLLER_STATUS, FOOTSTEP_PLAN, IMU, JOINT_COMMAND, JOINT_STATE, OPERATOR_MODE, PLANAR_REGIONS, SUPERVISOR_HEALTH};
use shared_types::{ControllerStatus, FootstepPlan, Header, Imu, JointCommand, JointState, OperatorMode, PlanarRegions, SupervisorHealth};

use crate::config::ControllerConfig;
use crate::controller::{Controller, ControllerCreateError, ControllerOutput};
use crate::tick_core::{AppliedInputs, TickCore, TickInputs};
use recorded::Samples;
pub use report::{FieldMaximum, InputsFed, ReplayReport, SegmentReport, TickDifference};

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file stops inside its data section: the last ticks' inputs may be lost.
    #[error("the recording is truncated ({reason}): replay needs every tick's inputs")]
    Truncated {
        /// What the reader reported.
        reason: String,
    },
    /// A channel replay needs is not in the recording.
    #[error("the recording has no `{topic}` channel")]
    MissingChannel {
        /// The channel.
        topic: &'static str,
    },
    /// A channel holds another type (or version) than this build's.
    #[error("`{topic}` is recorded as `{found}`, this build replays `{expected}` (a recording of another build?)")]
    WrongType {
        /// The channel.
        topic: &'static str,
        /// The recorded type name.
        found: String,
        /// This build's type name.
        expected: &'static str,
    },
    /// A sample's size is not its type's.
    #[error("`{topic}` message {index} is {len} bytes, its type is {expected}")]
    BadSample {
        /// The channel.
        topic: &'static str,
        /// The message's index in the channel.
        index: usize,
        /// Its size.
        len: usize,
        /// The type's size.
        expected: usize,
    },
    /// No controller status at all.
    #[error("the recording has no `controller/status` samples: no controller tick to replay")]
    NoTicks,
    /// The statuses of an instance do not start at its first tick.
    #[error("the statuses of controller writer {writer_id:#x} start at tick {first_seq}: its first ticks are not recorded")]
    FirstTicksMissing {
        /// The controller instance.
        writer_id: u64,
        /// The first recorded status sequence number.
        first_seq: u64,
    },
    /// Ticks are missing between two recorded statuses.
    #[error("controller writer {writer_id:#x}: the statuses of ticks {}..{} are not recorded (the ticks after cannot be replayed)", after + 1, next)]
    StatusGap {
        /// The controller instance.
        writer_id: u64,
        /// The last tick before the gap.
        after: u64,
        /// The first tick after it.
        next: u64,
    },
    /// A status names a sample the recording does not hold.
    #[error("tick {tick} of controller writer {writer_id:#x} applied a `{topic}` sample (writer {:#x}, seq {}, stamp {} ns) that is not in the recording", header.writer_id, header.seq, header.stamp_ns)]
    MissingSample {
        /// The channel of the sample.
        topic: &'static str,
        /// The sample's header as the status names it.
        header: Header,
        /// The controller instance.
        writer_id: u64,
        /// The tick (status sequence number).
        tick: u64,
    },
    /// A status names no IMU sample: no tick can have run.
    #[error("tick {tick} of controller writer {writer_id:#x} names no IMU sample")]
    NoImu {
        /// The controller instance.
        writer_id: u64,
        /// The tick.
        tick: u64,
    },
    /// The controller could not be built from the config.
    #[error(transparent)]
    Create(#[from] ControllerCreateError),
}

/// Why `replay_file` failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayFileError {
    /// The controller config is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The robot of the config does not load.
    #[error(transparent)]
    Robot(#[from] RobotLoadError),
    /// The recording is unreadable.
    #[error(transparent)]
    Read(#[from] RecordingReadError),
    /// The recording cannot be replayed.
    #[error("{path}: {source}")]
    Replay {
        /// The recording.
        path: PathBuf,
        /// Why.
        source: ReplayError,
    },
}

impl cairn_runtime::process::ClassifyExit for ReplayFileError {
    fn exit_class(&self) -> cairn_runtime::process::ExitClass {
        // A file named on the command line is wrong or unusable.
        cairn_runtime::process::ExitClass::Config
    }
}

/// Replays the recording at `recording` through a controller built from the config at
/// `config`.
pub fn replay_file(recording: &Path, config: &Path) -> Result<ReplayReport, ReplayFileError> {
    let config = ControllerConfig::load(config)?;
    let robot = load_robot(&config.robot_config, None)?;
    let rec = cairn_recorder::read_recording_with(recording, cairn_recorder::ReadOptions { decode: false })?;
    replay(&rec, &robot, &config).map_err(|source| ReplayFileError::Replay { path: recording.to_path_buf(), source })
}

/// The channels replay reads, indexed by header.
struct Index<'r> {
    joint_states: Samples<'r>,
    imus: Samples<'r>,
    modes: Samples<'r>,
    plans: Samples<'r>,
    regions: Samples<'r>,
    health: Samples<'r>,
    commands: Samples<'r>,
}

impl<'r> Index<'r> {
    fn new(rec: &'r Recording) -> Result<Self, ReplayError> {
        // Modes, plans, regions and health may never have been published: their channels are
        // needed only when a status names one of their samples.
        Ok(Self {
            joint_states: Samples::of::<JointState>(rec, JOINT_STATE.spec.name, true)?,
            imus: Samples::of::<Imu>(rec, IMU.spec.name, true)?,
            modes: Samples::of::<OperatorMode>(rec, OPERATOR_MODE.spec.name, false)?,
            plans: Samples::of::<FootstepPlan>(rec, FOOTSTEP_PLAN.spec.name, false)?,
            regions: Samples::of::<PlanarRegions>(rec, PLANAR_REGIONS.spec.name, false)?,
            health: Samples::of::<SupervisorHealth>(rec, SUPERVISOR_HEALTH.spec.name, false)?,
            commands: Samples::of::<JointCommand>(rec, JOINT_COMMAND.spec.name, true)?,
        })
    }
}

/// Replays `rec` through controllers built for `robot` with `config`, one per controller
/// instance recorded.
pub fn replay(rec: &Recording, robot: &Robot, config: &ControllerConfig) -> Result<ReplayReport, ReplayError> {
    if let RecordingEnd::Truncated { reason } = &rec.end {
        return Err(ReplayError::Truncated { reason: reason.clone() });
    }
    let statuses = Samples::of::<ControllerStatus>(rec, CONTROLLER_STATUS.spec.name, true)?;
    let segments = instances(statuses.all::<ControllerStatus>().collect())?;
    let index = Index::new(rec)?;
    let joint_names = robot.config.bus_joint_order.clone();
    let mut report = ReplayReport::new(joint_names);
    for segment in &segments {
        replay_instance(&index, robot, config, segment, &mut report)?;
    }
    Ok(report)
}

/// The statuses by controller instance, each in tick order, instances in the order they
/// started; checks that each starts at its first tick and has no gap.
fn instances(mut all: Vec<ControllerStatus>) -> Result<Vec<Vec<ControllerStatus>>, ReplayError> {
    if all.is_empty() {
        return Err(ReplayError::NoTicks);
    }
    // A restarted controller's first tick comes after its predecessor's start.
    all.sort_by_key(|s| (s.header.writer_id, s.header.seq));
    let mut out: Vec<Vec<ControllerStatus>> = Vec::new();
    for s in all {
        match out.last_mut() {
            Some(seg) if seg[0].header.writer_id == s.header.writer_id => seg.push(s),
            _ => out.push(vec![s]),
        }
    }
    for seg in &out {
        let writer_id = seg[0].header.writer_id;
        if seg[0].header.seq != 1 {
            return Err(ReplayError::FirstTicksMissing { writer_id, first_seq: seg[0].header.seq });
        }
        if let Some(w) = seg.windows(2).find(|w| w[1].header.seq != w[0].header.seq + 1) {
            return Err(ReplayError::StatusGap { writer_id, after: w[0].header.seq, next: w[1].header.seq });
        }
    }
    out.sort_by_key(|seg| seg[0].header.stamp_ns);
    Ok(out)
}

/// One controller instance being replayed: a fresh controller and the inputs taken so far.
struct Instance<'a> {
    index: &'a Index<'a>,
    controller: Controller,
    core: TickCore,
    out: ControllerOutput,
    writer_id: u64,
    before: AppliedInputs,
}

/// Replays the ticks of one controller instance with a fresh controller. A status at the end
/// whose samples the recording lacks (the recorder stopped between them) is counted as cut.
fn replay_instance(index: &Index, robot: &Robot, config: &ControllerConfig, statuses: &[ControllerStatus], report: &mut ReplayReport) -> Result<(), ReplayError> {
    let writer_id = statuses[0].header.writer_id;
    let mut instance = Instance { index, controller: Controller::new(robot, config.clone())?, core: TickCore::new(config), out: ControllerOutput::default(), writer_id, before: AppliedInputs::default() };
    report.start_segment(writer_id);
    for (k, st) in statuses.iter().enumerate() {
        match instance.tick(st, report) {
            Err(ReplayError::MissingSample { .. }) if k + 1 == statuses.len() => report.cut_at_end(),
            r => r?,
        }
    }
    Ok(())
}

impl Instance<'_> {
    /// Replays the tick of status `st` and compares its command.
    fn tick(&mut self, st: &ControllerStatus, report: &mut ReplayReport) -> Result<(), ReplayError> {
        let (index, writer_id, tick) = (self.index, self.writer_id, st.header.seq);
        let want = AppliedInputs::of_status(st);
        let before = &self.before;
        let joint_state = index.joint_states.get::<JointState>(&want.joint_state, writer_id, tick)?;
        let imu = index.imus.new_since::<Imu>(&want.imu, &before.imu, writer_id, tick)?;
        let mode = index.modes.new_since::<OperatorMode>(&want.mode, &before.mode, writer_id, tick)?;
        let regions = index.regions.new_since::<PlanarRegions>(&want.regions, &before.regions, writer_id, tick)?;
        let health = index.health.new_since::<SupervisorHealth>(&want.health, &before.health, writer_id, tick)?;
        let plan = index.plans.new_since::<FootstepPlan>(&want.plan, &before.plan, writer_id, tick)?;
        let recorded = if st.command == Header::default() { None } else { Some(index.commands.get::<JointCommand>(&st.command, writer_id, tick)?) };
        report.count_inputs(mode.is_some(), plan.is_some(), regions.is_some(), health.is_some());
        if !self.core.take_imu(imu.as_deref()) {
            return Err(ReplayError::NoImu { writer_id, tick });
        }
        let inputs = TickInputs { mode: mode.as_deref(), regions: regions.as_deref(), health: health.as_deref(), plan: plan.as_deref() };
        if self.core.tick(&mut self.controller, &joint_state, inputs, &mut self.out).is_none() {
            return Err(ReplayError::NoImu { writer_id, tick });
        }
        self.before = want;
        match recorded {
            Some(recorded) => report.add_tick(tick, joint_state.header.stamp_ns, &compare::compare_commands(&recorded, &self.out.command)),
            // The process could not publish this tick's command: nothing to compare.
            None => report.no_command(),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
