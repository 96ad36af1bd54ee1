//! What one controller tick does with the samples it is handed: the functional core shared by
//! the process ([`crate::run`], which reads them from the channels) and replay
//! ([`crate::replay`], which reads them from a recording), so that both run the very same
//! steps and a recording's inputs reproduce its commands bit for bit.
//!
//! [`TickCore`] owns what carries from one tick to the next outside the [`Controller`]: the
//! newest IMU sample, planar regions and supervisor health, the pending start-up stand-up and
//! the plans' clock. A tick ([`TickCore::tick`]) requests the stand-up on the first tick (after
//! one tick that reads the posture to blend from), takes at most one operator-mode request,
//! hands over new regions, keeps new health, hands over a new plan unless the health lists its
//! planner as inactive, ticks the controller, and writes into the status the header of every
//! sample it applied (`ControllerStatus::input_*`). Nothing here reads a clock or a channel.
//!
//! A tick takes one mode request, not all that are queued: each status then names the one it
//! applied, and the rest follow a tick (1 ms) later each.

use shared_types::{ControllerStatus, FootstepPlan, Header, Imu, JointState, OperatorMode, OperatorModeKind, PlanarRegions, SupervisorHealth};

use crate::config::{ClockSource, ControllerConfig, StartMode};
use crate::controller::{Controller, ControllerInput, ControllerOutput, PlanSetError};
use crate::modes::Mode;
use crate::plan_source::plan_allowed;

/// The samples a tick may take besides its joint state and IMU: each `None` when none arrived
/// since the last tick.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickInputs<'a> {
    /// The next operator-mode request.
    pub mode: Option<&'a OperatorMode>,
    /// The newest planar regions.
    pub regions: Option<&'a PlanarRegions>,
    /// The newest supervisor health.
    pub health: Option<&'a SupervisorHealth>,
    /// The newest footstep plan.
    pub plan: Option<&'a FootstepPlan>,
}

/// What became of a plan handed to a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanOutcome {
    /// No new plan.
    None,
    /// The plan is the active plan now.
    Executed,
    /// Written by a planner the supervisor lists as inactive (during a hot-swap).
    Ignored {
        /// The plan's writer.
        writer_id: u64,
    },
    /// The controller refused it; the previous plan stays.
    Refused(PlanSetError),
}

/// What a tick did with its inputs, for the shell's log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickEvents {
    /// The mode request taken (`None` for none or an unknown code) and the mode after it.
    pub mode: Option<(OperatorModeKind, Mode)>,
    /// The plan handed over, if any.
    pub plan: PlanOutcome,
}

/// The headers of the samples applied so far: the `input_*` fields of the status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AppliedInputs {
    /// The joint state of the tick.
    pub joint_state: Header,
    /// The IMU sample of the tick (the newest so far).
    pub imu: Header,
    /// The last mode request taken.
    pub mode: Header,
    /// The newest plan taken.
    pub plan: Header,
    /// The newest regions taken.
    pub regions: Header,
    /// The newest health taken.
    pub health: Header,
}

impl AppliedInputs {
    /// The applied inputs a status names.
    pub fn of_status(s: &ControllerStatus) -> Self {
        Self { joint_state: s.input_joint_state, imu: s.input_imu, mode: s.input_mode, plan: s.input_plan, regions: s.input_regions, health: s.input_health }
    }

    fn write(&self, s: &mut ControllerStatus) {
        s.input_joint_state = self.joint_state;
        s.input_imu = self.imu;
        s.input_mode = self.mode;
        s.input_plan = self.plan;
        s.input_regions = self.regions;
        s.input_health = self.health;
    }
}

/// What a controller's ticks carry besides the [`Controller`] itself, all allocated at
/// construction (about 0.8 MB of regions).
pub struct TickCore {
    regions: Box<PlanarRegions>,
    have_regions: bool,
    health: Box<SupervisorHealth>,
    have_health: bool,
    imu: Option<Imu>,
    /// A stand-up is still to be requested, on the first tick.
    pending_start: bool,
    clock: ClockSource,
    period_ns: u64,
    first_stamp_ns: Option<u64>,
    /// The plans' clock at the last tick.
    now_ns: u64,
    ticks: u64,
    applied: AppliedInputs,
}

impl std::fmt::Debug for TickCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TickCore").field("ticks", &self.ticks).field("applied", &self.applied).finish_non_exhaustive()
    }
}

impl TickCore {
    /// The state before the first tick of a controller run with `config`.
    pub fn new(config: &ControllerConfig) -> Self {
        Self {
            regions: bytemuck::zeroed_box(),
            have_regions: false,
            health: bytemuck::zeroed_box(),
            have_health: false,
            imu: None,
            pending_start: config.start_mode == StartMode::StandUp,
            clock: config.clock,
            period_ns: config.period_ns(),
            first_stamp_ns: None,
            now_ns: 0,
            ticks: 0,
            applied: AppliedInputs::default(),
        }
    }

    /// Keeps `imu` if a new sample arrived; returns whether a tick can run, that is whether
    /// any IMU sample has arrived (without one the controller cannot see, and nothing else of
    /// the tick happens: no clock step, no request taken).
    pub fn take_imu(&mut self, imu: Option<&Imu>) -> bool {
        if let Some(i) = imu {
            self.imu = Some(*i);
        }
        self.imu.is_some()
    }

    /// The plans' clock at the last tick, ns: what that tick's outputs are stamped with.
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Ticks done (with an IMU sample).
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The headers of the samples applied so far.
    pub fn applied(&self) -> &AppliedInputs {
        &self.applied
    }

    /// One tick on `joint_state` with `inputs`, into `out` (the status's `input_*` headers
    /// included). Returns `None`, touching nothing, while no IMU sample has been taken.
    pub fn tick(&mut self, controller: &mut Controller, joint_state: &JointState, inputs: TickInputs<'_>, out: &mut ControllerOutput) -> Option<TickEvents> {
        let imu = self.imu?;
        let now_ns = self.plan_clock_ns(joint_state.header.stamp_ns);
        self.now_ns = now_ns;
        let input = ControllerInput { now_ns, joint_state, imu: &imu };
        self.applied.joint_state = joint_state.header;
        self.applied.imu = imu.header;
        let events = self.apply(controller, &input, inputs, out);
        controller.tick(&input, out);
        self.applied.write(&mut out.status);
        Some(events)
    }

    /// The plans' clock at a joint-state sample stamped `stamp_ns`; counts the tick.
    fn plan_clock_ns(&mut self, stamp_ns: u64) -> u64 {
        let origin = *self.first_stamp_ns.get_or_insert(stamp_ns);
        let now_ns = match self.clock {
            ClockSource::Stamp => stamp_ns,
            ClockSource::Ticks => origin + self.ticks * self.period_ns,
        };
        self.ticks += 1;
        now_ns
    }

    /// Hands the controller what arrived since the last tick: the start-up stand-up, a mode
    /// request, the newest regions, health and plan.
    fn apply(&mut self, controller: &mut Controller, input: &ControllerInput, inputs: TickInputs<'_>, out: &mut ControllerOutput) -> TickEvents {
        let now_ns = input.now_ns;
        if self.pending_start {
            // The first tick reads the posture the stand-up blends from.
            self.pending_start = false;
            controller.tick(input, out);
            controller.request_mode(OperatorModeKind::StandUp, now_ns);
        }
        let mut events = TickEvents { mode: None, plan: PlanOutcome::None };
        if let Some(m) = inputs.mode {
            self.applied.mode = m.header;
            events.mode = OperatorModeKind::from_code(m.mode).map(|kind| (kind, controller.request_mode(kind, now_ns)));
        }
        if let Some(r) = inputs.regions {
            // A byte copy: no 0.8 MB temporary on the stack.
            bytemuck::bytes_of_mut(&mut *self.regions).copy_from_slice(bytemuck::bytes_of(r));
            self.have_regions = true;
            self.applied.regions = r.header;
            controller.set_regions(&self.regions);
        }
        if let Some(h) = inputs.health {
            bytemuck::bytes_of_mut(&mut *self.health).copy_from_slice(bytemuck::bytes_of(h));
            self.have_health = true;
            self.applied.health = h.header;
        }
        if let Some(plan) = inputs.plan {
            self.applied.plan = plan.header;
            events.plan = if !plan_allowed(self.have_health.then_some(&*self.health), plan.header.writer_id) {
                PlanOutcome::Ignored { writer_id: plan.header.writer_id }
            } else {
                match controller.set_plan(plan, self.have_regions.then_some(&*self.regions), now_ns) {
                    Ok(()) => PlanOutcome::Executed,
                    Err(e) => PlanOutcome::Refused(e),
                }
            };
        }
        events
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::MAX_JOINTS;

    fn controller(config: &ControllerConfig) -> Controller {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
        let robot = cairn_robots::config::load_robot(&path, None).expect("LLAMA loads");
        Controller::new(&robot, config.clone()).expect("controller builds")
    }

    fn header(stamp_ns: u64, seq: u64, writer_id: u64) -> Header {
        Header { stamp_ns, seq, writer_id }
    }

    fn joint_state(seq: u64) -> JointState {
        let mut js: JointState = bytemuck::Zeroable::zeroed();
        js.header = header(5_000_000 + seq * 1_000_000, seq, 1 << 32);
        js.len = 12;
        js.q_rad[..MAX_JOINTS].fill(0.1);
        js
    }

    fn imu() -> Imu {
        let mut i: Imu = bytemuck::Zeroable::zeroed();
        i.header = header(4_000_000, 1, 2 << 32);
        i.orientation_world_xyzw = [0.0, 0.0, 0.0, 1.0];
        i
    }

    #[test]
    fn nothing_happens_before_an_imu_sample_and_the_status_names_what_each_tick_applied() {
        let config = ControllerConfig::default();
        let mut c = controller(&config);
        let mut core = TickCore::new(&config);
        let mut out = ControllerOutput::default();
        assert!(!core.take_imu(None));
        assert_eq!(core.tick(&mut c, &joint_state(1), TickInputs::default(), &mut out), None);
        assert_eq!((core.ticks(), c.counters().ticks), (0, 0));
        let i = imu();
        assert!(core.take_imu(Some(&i)));
        let mode = OperatorMode { header: header(5_500_000, 1, 3 << 32), mode: OperatorModeKind::StandUp.code(), _pad: [0; 7] };
        let events = core.tick(&mut c, &joint_state(2), TickInputs { mode: Some(&mode), ..TickInputs::default() }, &mut out).expect("ticks");
        assert_eq!(events.mode, Some((OperatorModeKind::StandUp, Mode::StandUp)));
        assert_eq!((out.status.input_joint_state, out.status.input_imu, out.status.input_mode), (joint_state(2).header, i.header, mode.header));
        // The next tick takes nothing new: the status still names the samples in force.
        assert!(core.take_imu(None));
        let events = core.tick(&mut c, &joint_state(3), TickInputs::default(), &mut out).expect("ticks");
        assert_eq!(events, TickEvents { mode: None, plan: PlanOutcome::None });
        assert_eq!((out.status.input_joint_state.seq, out.status.input_imu, out.status.input_mode), (3, i.header, mode.header));
        assert_eq!(out.status.input_plan, Header::default());
        assert_eq!(AppliedInputs::of_status(&out.status), *core.applied());
        assert_eq!(core.ticks(), 2);
    }

    #[test]
    fn a_plan_of_a_planner_the_health_lists_inactive_is_ignored_and_a_bad_plan_refused_both_named() {
        let config = ControllerConfig::default();
        let mut c = controller(&config);
        let mut core = TickCore::new(&config);
        let mut out = ControllerOutput::default();
        core.take_imu(Some(&imu()));
        let standby = cairn_runtime::writer_id_for(200, 7);
        let mut health: Box<SupervisorHealth> = bytemuck::zeroed_box();
        health.header = header(1, 1, 9 << 32);
        health.processes[0].pid = 200;
        health.processes[0].active = 0;
        health.process_len = 1;
        let mut plan: Box<FootstepPlan> = bytemuck::zeroed_box();
        plan.header = header(2, 1, standby);
        let inputs = TickInputs { health: Some(&health), plan: Some(&plan), ..TickInputs::default() };
        let events = core.tick(&mut c, &joint_state(1), inputs, &mut out).expect("ticks");
        assert_eq!(events.plan, PlanOutcome::Ignored { writer_id: standby });
        assert_eq!((out.status.input_plan, out.status.input_health), (plan.header, health.header));
        // Another planner's plan with an unknown leg: handed over, refused.
        let mut bad: Box<FootstepPlan> = bytemuck::zeroed_box();
        bad.header = header(3, 1, cairn_runtime::writer_id_for(300, 7));
        bad.len = 1;
        bad.steps[0].quadrant = 9;
        let events = core.tick(&mut c, &joint_state(2), TickInputs { plan: Some(&bad), ..TickInputs::default() }, &mut out).expect("ticks");
        assert!(matches!(events.plan, PlanOutcome::Refused(PlanSetError::Invalid(_))), "{:?}", events.plan);
        assert_eq!((out.status.input_plan, out.status.input_health), (bad.header, health.header));
    }
}
