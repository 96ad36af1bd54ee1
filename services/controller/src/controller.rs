//! One controller tick (paper Figure 10): the whole pipeline from a joint-state and IMU sample
//! to the joint command, wired from the algorithm modules, with no I/O and no clock.
//!
//! [`Controller::tick`] runs, in order: the joint state mapped from bus to model order, then by
//! mode
//! - **damp**: every joint in damping;
//! - **stand-up / sit-down**: the minimum-jerk posture blend of [`crate::modes`] with gains
//!   ramping from damping;
//! - **stand / walk** (balance, stand being walk with no steps), stage by stage: the kinematics
//!   at the last estimate, giving the virtual foot forces `f = -(J J^T)^-1 J tau` from the
//!   current-sensed torques and the foot velocities ([`crate::kinematics`]); the gait
//!   schedule's clock rules ([`crate::gait_schedule`]); contact detection; the state estimator;
//!   lift-offs and touchdowns; the CoM and DCM, and the DCM plan from the steps ahead
//!   ([`crate::dcm_planner`]); momentum control; step adjustment and swing speed-up; the swing
//!   references; the whole-body QP; leaky integration and the joint impedance command; the
//!   status. Entering balance blends from the stand-up posture command into the whole-body
//!   command over `modes.gain_ramp_s`, so the hand-over does not jump. The stages between the
//!   algorithm modules are the functions of [`crate::balance`].
//!
//! Time: `now_ns` is the clock the footstep plans count from (`FootstepPlan::start_ns`); the
//! integrators advance by the configured period each tick (one tick per joint-state sample).
//! Errors never panic: they become the status fields (`qp_status`, counters) and, where the
//! whole-body command cannot be computed, the posture command holds the nominal stance.
//!
//! Buffers are sized in [`Controller::new`]; a tick allocates nothing itself (clarabel, when the
//! QP falls back to it, allocates, see [`crate::inverse_dynamics_qp`]).

use cairn_robots::config::Robot;
use cairn_robots::model::quaternion_xyzw;
use cairn_robots::{Data, DynamicsInputError, Model};
use nalgebra::{UnitQuaternion, Vector3};
use shared_types::{joint_status, ControllerStatus, FootstepPlan, Imu, JointCommand as JointCommandSample, JointMode, JointState, OperatorModeKind, PlanarRegions, SampleValidateError, MAX_JOINTS};

use crate::balance::{adjust_step, blend_command, detect_contacts, fill_balance_status, fill_estimate, footholds, hand_over_fraction, qp_feet, stance_legs, track_swings, DcmState};
use crate::config::ControllerConfig;
use crate::contact::{ContactSequenceError, LEGS};
use crate::contact_detection::ContactDetector;
use crate::dcm_planner::DcmPlanner;
use crate::estimator::{Estimator, EstimatorInput, EstimatorState, RollingFoot};
use crate::gait_schedule::{plan_steps, GaitSchedule, LiftOffHold};
use crate::ground_plane::GroundPlane;
use crate::heading::{Heading, HeadingReference};
use crate::inverse_dynamics_qp::{BodyOrientationTarget, FootInput, InverseDynamicsQp, InverseDynamicsQpCreateError, InverseDynamicsQpInput, InverseDynamicsQpOutput, QpStatus};
use crate::joint_impedance::{joint_impedance_command, JointCommand};
use crate::kinematics::RobotKinematics;
use crate::leaky_integration::LeakyIntegrator;
use crate::leg_reach::{LegReach, LegReachCreateError};
use crate::modes::{Measured, Mode, ModeMachine, ModeRequest};
use crate::momentum::{momentum_rate, MomentumInput, MomentumOutput};
use crate::step_adjustment::region_query;

/// Why a controller could not be built for a robot.
#[derive(Debug, thiserror::Error)]
pub enum ControllerCreateError {
    /// The robot does not have four feet.
    #[error("the controller needs 4 feet (by quadrant), the robot config has {0}")]
    Feet(usize),
    /// More joints than a joint sample carries.
    #[error("the robot has {0} joints, more than the {MAX_JOINTS} a joint sample carries")]
    TooManyJoints(usize),
    /// A bus joint is not a joint of the model.
    #[error("bus joint `{0}` (robot config bus_joint_order) is not a joint of the URDF")]
    UnknownJoint(String),
    /// The bus order does not cover every model joint.
    #[error("bus_joint_order names {bus} joints, the URDF has {model}")]
    JointCount {
        /// Joints on the bus.
        bus: usize,
        /// Joints in the model.
        model: usize,
    },
    /// The centre of mass of the nominal stance (the height the balance modes hold) could not
    /// be computed.
    #[error("cannot compute the centre of mass of the robot config's nominal stance: {0}")]
    StanceCenterOfMass(DynamicsInputError),
    /// The QP refused its config or the model.
    #[error(transparent)]
    Qp(#[from] InverseDynamicsQpCreateError),
    /// A foot's leg has no hip and knee to measure its reach by.
    #[error(transparent)]
    LegReach(#[from] LegReachCreateError),
}

/// Why [`Controller::set_plan`] refused a footstep plan (the active plan stays).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlanSetError {
    /// The sample failed its own validation (the field, step index and problem).
    #[error("footstep plan refused: {0}")]
    Invalid(#[from] SampleValidateError),
    /// The steps do not form a walk (the contact sequence's check, naming the step).
    #[error("footstep plan refused: {0}")]
    Sequence(#[from] ContactSequenceError),
}

/// Why [`Controller::place_on_map`] refused a position fix (the estimate is unchanged).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlaceOnMapError {
    /// A value is not finite or lies outside the world's range.
    #[error("position fix refused: base {base_xy_m:?} m, feet height {feet_height_m} m must be finite and within +-{} m", shared_types::MAX_WORLD_COORD_M)]
    OutOfRange {
        /// The base position given.
        base_xy_m: [f64; 2],
        /// The feet height given.
        feet_height_m: f64,
    },
    /// The robot is walking (a leg swings or a plan runs): moving the estimate under a plan
    /// would move the plan's footholds relative to the feet.
    #[error("position fix refused: the robot is walking; fix its position while it stands")]
    Walking,
}

/// One tick's measurements.
#[derive(Debug, Clone, Copy)]
pub struct ControllerInput<'a> {
    /// Time of the measurements on the plans' clock, ns.
    pub now_ns: u64,
    /// Joint state, bus order.
    pub joint_state: &'a JointState,
    /// IMU sample.
    pub imu: &'a Imu,
}

/// Counters over the controller's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ControllerCounters {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose QP gave no usable solution (the last torques were held).
    pub qp_failures: u64,
    /// Ticks whose inputs were refused (wrong joint count, non-finite values, bad IMU).
    pub input_errors: u64,
    /// Ticks whose contact sequence could not be rebuilt (the last DCM plan was kept).
    pub plan_errors: u64,
    /// Leaky-integration steps (and resets on entering balance) refused; the desired joint
    /// state was held.
    pub integration_errors: u64,
    /// Ticks with a nonzero step adjustment.
    pub step_adjustments: u64,
    /// Touchdowns detected.
    pub touchdowns: u64,
    /// Touchdowns declared because the foot was later than `balance.max_late_touchdown_s`.
    pub forced_touchdowns: u64,
    /// Stand-ups that ended tilted beyond `modes.max_balance_tilt_rad` and damped instead of
    /// balancing, and recoveries that found the robot at rest tilted beyond it and damped
    /// instead of rising.
    pub balance_refused: u64,
}

/// What a tick produces.
#[derive(Debug, Clone, Copy)]
pub struct ControllerOutput {
    /// The joint command, bus order (header left to the publisher).
    pub command: JointCommandSample,
    /// The status (header and tick timing left to the shell).
    pub status: ControllerStatus,
    /// The state estimate (header left to the publisher); outside stand and walk, zero
    /// positions and contacts with the IMU's orientation.
    pub estimate: shared_types::EstimatorState,
}

impl Default for ControllerOutput {
    fn default() -> Self {
        Self { command: bytemuck::Zeroable::zeroed(), status: bytemuck::Zeroable::zeroed(), estimate: bytemuck::Zeroable::zeroed() }
    }
}

/// The controller: the model, every algorithm's state and every buffer.
pub struct Controller {
    config: ControllerConfig,
    model: Model,
    feet: [usize; LEGS],
    /// Model joint index of each bus joint.
    bus_to_model: Vec<usize>,
    n: usize,
    mass_kg: f64,
    /// The plans' clock at the last tick, ns (`None` before the first).
    last_tick_ns: Option<u64>,
    /// Nominal stance and sitting posture, model order (padded to MAX_JOINTS).
    stance: [f64; MAX_JOINTS],
    sitting: [f64; MAX_JOINTS],
    /// Desired CoM height above the stance feet, m (the nominal stance's).
    com_height_m: f64,
    /// The legs' reach, which sinks the body below that height when steps need it.
    leg_reach: LegReach,
    modes: ModeMachine<MAX_JOINTS>,
    posture_target: [f64; MAX_JOINTS],
    estimator: Estimator,
    detector: ContactDetector,
    qp: InverseDynamicsQp,
    qp_out: InverseDynamicsQpOutput,
    leaky: LeakyIntegrator,
    dcm_planner: DcmPlanner,
    schedule: GaitSchedule,
    ground: GroundPlane,
    balance_start_s: f64,
    /// The body yaw when balance started, until the first estimate starts the yaw reference.
    start_yaw_rad: f64,
    heading: Heading,
    kinematics: RobotKinematics,
    /// The kinematics buffers of the tick, lent to the kinematics and the estimator in turn.
    data: Data,
    /// The measured joint state, model order.
    q_joints: Vec<f64>,
    qd_joints: Vec<f64>,
    tau_joints: Vec<f64>,
    /// The QP's joint accelerations and torques, model order.
    qdd_joints: Vec<f64>,
    tau_ff: Vec<f64>,
    joint_commands: Vec<JointCommand>,
    counters: ControllerCounters,
    /// Consecutive ticks whose command put every joint in impedance.
    impedance_ticks: u32,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller").field("mode", &self.modes.mode()).field("counters", &self.counters).finish_non_exhaustive()
    }
}

fn mode_code(m: Mode) -> u8 {
    (match m {
        Mode::Damp => OperatorModeKind::Damp,
        Mode::StandUp => OperatorModeKind::StandUp,
        Mode::Stand => OperatorModeKind::Stand,
        Mode::Walk => OperatorModeKind::Walk,
        Mode::SitDown => OperatorModeKind::SitDown,
    }) as u8
}

/// The mode request of an operator mode code.
pub fn mode_request(kind: OperatorModeKind) -> ModeRequest {
    match kind {
        OperatorModeKind::Damp => ModeRequest::Damp,
        OperatorModeKind::StandUp => ModeRequest::StandUp,
        OperatorModeKind::Stand => ModeRequest::Stand,
        OperatorModeKind::Walk => ModeRequest::Walk,
        OperatorModeKind::SitDown => ModeRequest::SitDown,
    }
}

/// The base's tilt from upright by the IMU's orientation, rad.
fn tilt_rad(imu: &Imu) -> f64 {
    (quaternion_xyzw(imu.orientation_world_xyzw) * Vector3::z()).z.clamp(-1.0, 1.0).acos()
}

fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    q.euler_angles().2
}

impl Controller {
    /// A controller for `robot` with `config`, in damp mode.
    pub fn new(robot: &Robot, config: ControllerConfig) -> Result<Self, ControllerCreateError> {
        let model = robot.model.clone();
        if robot.foot_frames.len() != LEGS {
            return Err(ControllerCreateError::Feet(robot.foot_frames.len()));
        }
        let feet = [robot.foot_frames[0], robot.foot_frames[1], robot.foot_frames[2], robot.foot_frames[3]];
        let names = model.joint_names();
        let n = names.len();
        if n > MAX_JOINTS {
            return Err(ControllerCreateError::TooManyJoints(n));
        }
        let bus = &robot.config.bus_joint_order;
        if bus.len() != n {
            return Err(ControllerCreateError::JointCount { bus: bus.len(), model: n });
        }
        let mut bus_to_model = Vec::with_capacity(n);
        for j in bus {
            bus_to_model.push(names.iter().position(|m| m == j).ok_or_else(|| ControllerCreateError::UnknownJoint(j.clone()))?);
        }
        let mut stance = [0.0; MAX_JOINTS];
        let mut sitting = [0.0; MAX_JOINTS];
        for (k, name) in names.iter().enumerate() {
            stance[k] = robot.config.nominal_stance.joint_positions_rad.get(*name).copied().unwrap_or(0.0);
            sitting[k] = if name.ends_with("hip_pitch") {
                config.posture.sitting_hip_pitch_rad
            } else if name.ends_with("knee") {
                config.posture.sitting_knee_rad
            } else {
                stance[k]
            };
        }
        let qp = InverseDynamicsQp::new(&model, &feet, config.inverse_dynamics_qp.clone())?;
        let qp_out = qp.new_output();
        // The nominal CoM height over the feet: the height the balance modes hold.
        let mut kinematics = RobotKinematics::new(&model);
        let mut data = Data::new(&model);
        let zero = Vector3::zeros();
        kinematics.set(&zero, &UnitQuaternion::identity(), &zero, &zero, &stance[..n], &vec![0.0; n]);
        let com_height_m = kinematics.com_height_over_feet_m(&model, &mut data, &feet).map_err(ControllerCreateError::StanceCenterOfMass)?;
        let leg_reach = LegReach::of_stance(&model, &data, &feet)?;
        Ok(Self {
            last_tick_ns: None,
            mass_kg: model.total_mass(),
            estimator: Estimator::new(&model, feet, RollingFoot::of_robot(robot)),
            leaky: LeakyIntegrator::new(n),
            kinematics,
            data,
            q_joints: vec![0.0; n],
            qd_joints: vec![0.0; n],
            tau_joints: vec![0.0; n],
            qdd_joints: vec![0.0; n],
            tau_ff: vec![0.0; n],
            joint_commands: vec![JointCommand::default(); n],
            model,
            feet,
            bus_to_model,
            n,
            stance,
            sitting,
            com_height_m,
            leg_reach,
            modes: ModeMachine::new(),
            posture_target: stance,
            detector: ContactDetector::default(),
            qp,
            qp_out,
            dcm_planner: DcmPlanner::default(),
            schedule: GaitSchedule::default(),
            ground: GroundPlane::default(),
            balance_start_s: 0.0,
            start_yaw_rad: 0.0,
            heading: Heading::default(),
            counters: ControllerCounters::default(),
            impedance_ticks: 0,
            config,
        })
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.modes.mode()
    }

    /// Counters since construction.
    pub fn counters(&self) -> ControllerCounters {
        self.counters
    }

    /// The config the controller runs with.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The latest state estimate (balance modes only).
    pub fn estimate(&self) -> Option<&EstimatorState> {
        self.estimator.state()
    }

    /// The whole-body QP (read-only: its configuration, counters and last formulated problem).
    pub fn qp(&self) -> &InverseDynamicsQp {
        &self.qp
    }

    /// The LIP time constant of the DCM plan, 1/s.
    pub fn omega(&self) -> f64 {
        self.config.dcm.omega()
    }

    fn measured_posture(&self) -> [f64; MAX_JOINTS] {
        let mut q = [0.0; MAX_JOINTS];
        q[..self.n].copy_from_slice(&self.q_joints);
        q
    }

    /// Handles an operator mode request at `now_ns` (with the joint positions of the last tick).
    pub fn request_mode(&mut self, kind: OperatorModeKind, now_ns: u64) -> Mode {
        let now_s = now_ns as f64 * 1e-9;
        let before = self.modes.mode();
        let q = self.measured_posture();
        let after = self.modes.request(mode_request(kind), now_s, &q, &self.stance, &self.sitting);
        if before == Mode::Walk && after == Mode::Stand {
            self.schedule.stop();
        }
        if before == Mode::Stand && after == Mode::Walk {
            self.schedule.start(now_s);
        }
        after
    }

    /// Places the robot on a map: the estimate moves (without motion) so that the base is over
    /// world `base_xy_m` and the stance feet's mean height is `feet_height_m`, as a localiser's
    /// fix would; then plans made on that map's terrain and the estimate share one frame. While
    /// standing the estimate moves at once; before balance (damp, stand-up) the next estimate
    /// starts there. Refused while walking.
    pub fn place_on_map(&mut self, base_xy_m: [f64; 2], feet_height_m: f64) -> Result<(), PlaceOnMapError> {
        let finite = |v: f64| v.is_finite() && v.abs() <= shared_types::MAX_WORLD_COORD_M;
        if !(base_xy_m.iter().all(|&v| finite(v)) && finite(feet_height_m)) {
            return Err(PlaceOnMapError::OutOfRange { base_xy_m, feet_height_m });
        }
        if self.modes.mode() == Mode::Walk || self.schedule.swinging().iter().any(|&s| s) {
            return Err(PlaceOnMapError::Walking);
        }
        let delta = self.estimator.place(base_xy_m, feet_height_m);
        self.heading.shift(&delta.xy());
        Ok(())
    }

    /// Makes `plan` the active plan (replacing the previous one at once: legs in swing keep
    /// their swing unless the new plan has a step of theirs in progress, which then takes
    /// over). Steps that lifted off before now are skipped. `regions`, the planar regions the
    /// plan was made on, keep adjusted steps on their regions (`step_adjustment.
    /// constrain_to_region`); without them, or for a step on no region, adjustment is free.
    pub fn set_plan(&mut self, plan: &FootstepPlan, regions: Option<&PlanarRegions>, now_ns: u64) -> Result<(), PlanSetError> {
        use shared_types::Validate;
        plan.validate()?;
        let (steps, n) = plan_steps(plan, regions, &region_query(&self.config.step_adjustment));
        let now_s = now_ns as f64 * 1e-9;
        self.dcm_planner.check_steps(now_s, &steps[..n])?;
        self.schedule.replace_plan(&steps[..n], plan.step_adjustment != 0, now_s, self.modes.mode() == Mode::Walk);
        Ok(())
    }

    /// Hands over a new planar-regions sample: the active plan's steps are resolved on it
    /// again (the regions they name, as now perceived, bound their adjustment).
    pub fn set_regions(&mut self, regions: &PlanarRegions) {
        self.schedule.resolve_regions(regions, &region_query(&self.config.step_adjustment));
    }

    /// Runs one tick.
    pub fn tick(&mut self, input: &ControllerInput, out: &mut ControllerOutput) {
        self.counters.ticks += 1;
        let now_s = input.now_ns as f64 * 1e-9;
        let dt_s = self.tick_interval_s(input.now_ns);
        let js = input.joint_state;
        if js.len as usize != self.n || !self.read_joints(js) {
            self.counters.input_errors += 1;
            self.damp_command(&mut out.command);
            no_estimate(input.imu, out);
            self.fill_status_basics(out);
            return;
        }
        // Every joint damping although this controller has been commanding impedance for longer
        // than the bus latency means the driver is not following it (a command timeout, an
        // e-stop, or not re-armed yet after a restart).
        let damped = js.status[..self.n].iter().all(|s| s & joint_status::DAMPING != 0);
        let q = self.measured_posture();
        if damped && self.impedance_ticks >= 2 {
            self.modes.motors_not_following(&self.config.modes, now_s, &q);
        } else if !damped {
            self.modes.motors_following();
        }
        let before = self.modes.mode();
        let measured = Measured { q: &q, max_joint_speed_rad_s: self.qd_joints.iter().take(self.n).fold(0.0, |m: f64, v| m.max(v.abs())), body_rate_rad_s: Vector3::from(input.imu.angular_velocity_imu_rad_s).norm(), tilt_rad: tilt_rad(input.imu) };
        let blend = self.modes.tick(&self.config.modes, now_s, &measured, &mut self.posture_target);
        let mut mode = self.modes.mode();
        if before == Mode::StandUp && mode == Mode::Damp {
            self.counters.balance_refused += 1;
        }
        if before == Mode::StandUp && mode == Mode::Stand {
            mode = self.enter_balance_if_upright(now_s, input.imu);
        }
        if !matches!(mode, Mode::Stand | Mode::Walk) {
            no_estimate(input.imu, out);
        }
        match mode {
            Mode::Damp => self.damp_command(&mut out.command),
            Mode::StandUp | Mode::SitDown => self.posture_command(blend.gain_fraction, &mut out.command),
            Mode::Stand | Mode::Walk => {
                if !self.balance_tick(now_s, dt_s, input.imu, out) {
                    self.counters.input_errors += 1;
                    // No estimate or no torques: hold the stance with the posture gains.
                    self.posture_target = self.stance;
                    self.posture_command(1.0, &mut out.command);
                }
            }
        }
        self.fill_status_basics(out);
        let commanding = out.command.mode[..self.n].iter().all(|&m| m == JointMode::Impedance as u8);
        self.impedance_ticks = if commanding { self.impedance_ticks.saturating_add(1) } else { 0 };
    }

    /// The time this tick integrates, s: since the last tick's stamp, between a tenth of a
    /// period (a stamp repeated or out of order) and `max_tick_interval_periods`; exactly one
    /// period when the stamps are one period apart, so that `clock = "ticks"` integrates the
    /// configured period bit for bit.
    fn tick_interval_s(&mut self, now_ns: u64) -> f64 {
        let period_s = self.config.period_s();
        let elapsed_ns = self.last_tick_ns.replace(now_ns).map(|last| now_ns.saturating_sub(last));
        match elapsed_ns {
            Some(ns) if ns != self.config.period_ns() => (ns as f64 * 1e-9).clamp(0.1 * period_s, self.config.max_tick_interval_periods * period_s),
            _ => period_s,
        }
    }

    /// Joint state in model order; false when a value is not finite.
    fn read_joints(&mut self, js: &JointState) -> bool {
        for (b, &m) in self.bus_to_model.iter().enumerate() {
            let (q, qd, tau) = (js.q_rad[b], js.qd_rad_s[b], js.tau_measured_nm[b]);
            if !(q.is_finite() && qd.is_finite() && tau.is_finite()) {
                return false;
            }
            self.q_joints[m] = q;
            self.qd_joints[m] = qd;
            self.tau_joints[m] = tau;
        }
        true
    }

    /// The end of a stand-up: balance, unless the base tilts more than
    /// `modes.max_balance_tilt_rad` from upright (a stand-up from a robot lying askew, which the
    /// joint-space blend does not level): balancing then would throw the robot over, so it
    /// damps instead and waits for the operator. Returns the mode.
    fn enter_balance_if_upright(&mut self, now_s: f64, imu: &Imu) -> Mode {
        if tilt_rad(imu) > self.config.modes.max_balance_tilt_rad {
            self.counters.balance_refused += 1;
            let q = self.measured_posture();
            return self.modes.request(ModeRequest::Damp, now_s, &q, &self.stance, &self.sitting);
        }
        self.enter_balance(now_s, imu);
        Mode::Stand
    }

    fn enter_balance(&mut self, now_s: f64, imu: &Imu) {
        self.estimator.reset();
        self.detector = ContactDetector::default();
        self.qp.reset();
        if self.leaky.reset(&self.q_joints).is_err() {
            self.counters.integration_errors += 1;
        }
        self.schedule.reset();
        self.ground.reset();
        self.leg_reach.reset();
        self.balance_start_s = now_s;
        self.start_yaw_rad = yaw_of(&quaternion_xyzw(imu.orientation_world_xyzw));
        self.heading = Heading::default();
    }

    fn damp_command(&self, c: &mut JointCommandSample) {
        *c = bytemuck::Zeroable::zeroed();
        c.len = self.n as u32;
        for (b, &m) in self.bus_to_model.iter().enumerate() {
            c.q_des_rad[b] = self.q_joints[m];
            c.kd_nms_per_rad[b] = self.config.posture.damping_kd_nm_s_per_rad;
            c.mode[b] = JointMode::Damping as u8;
        }
    }

    fn posture_command(&self, gain_fraction: f64, c: &mut JointCommandSample) {
        *c = bytemuck::Zeroable::zeroed();
        c.len = self.n as u32;
        let p = &self.config.posture;
        let kd = p.damping_kd_nm_s_per_rad + gain_fraction * (p.transition_kd_nm_s_per_rad - p.damping_kd_nm_s_per_rad);
        for (b, &m) in self.bus_to_model.iter().enumerate() {
            c.q_des_rad[b] = self.posture_target[m];
            c.kp_nm_per_rad[b] = gain_fraction * p.transition_kp_nm_per_rad;
            c.kd_nms_per_rad[b] = kd;
            c.mode[b] = JointMode::Impedance as u8;
        }
    }

    /// One balance tick at `now_s`, `dt` after the last, stage by stage; false when no command
    /// could be computed (no estimate or no centre of mass).
    fn balance_tick(&mut self, now_s: f64, dt: f64, imu: &Imu, out: &mut ControllerOutput) -> bool {
        let walking = self.modes.mode() == Mode::Walk;
        // Kinematics at the last estimate, with this tick's IMU orientation.
        let orientation = quaternion_xyzw(imu.orientation_world_xyzw);
        match self.estimator.state() {
            Some(s) => self.kinematics.set_from_estimate(&EstimatorState { base_orientation_world: orientation, ..*s }, &self.q_joints, &self.qd_joints),
            None => self.kinematics.set(&Vector3::zeros(), &orientation, &Vector3::zeros(), &Vector3::zeros(), &self.q_joints, &self.qd_joints),
        }
        let feet = self.kinematics.foot_forces_and_velocities(&self.model, &mut self.data, &self.feet, &self.tau_joints, &self.tau_ff, self.schedule.swinging());
        // Schedule and contact detection.
        if walking {
            let b = &self.config.balance;
            let hold = LiftOffHold { for_late_feet: b.hold_lift_off_for_late_feet, for_unloaded_feet_s: b.hold_lift_off_for_unloaded_feet_s, loading_after_landing_s: b.loading_after_landing_s };
            let c = &self.config.contact_detection;
            let loaded = feet.force_world_n.map(|f| f.z >= c.release_fraction * c.force_threshold_n);
            self.schedule.advance(now_s, dt, hold, &loaded);
        }
        let events = detect_contacts(&mut self.detector, &self.config, &self.schedule, now_s, walking, &feet);
        self.counters.forced_touchdowns += events.forced;
        let contacts = self.detector.contacts();
        // Estimation, then lift-offs and landings.
        let est_in = EstimatorInput {
            orientation_world_xyzw: imu.orientation_world_xyzw,
            angular_velocity_body_rad_s: Vector3::from(imu.angular_velocity_imu_rad_s),
            linear_acceleration_body_m_s2: Vector3::from(imu.linear_acceleration_imu_m_s2),
            q_joints: &self.q_joints,
            qd_joints: &self.qd_joints,
            contact: contacts,
            planned_height_m: self.schedule.legs().map(|l| l.stance_planned_height_m),
            foot_force_z_n: feet.force_world_n.map(|f| f.z),
        };
        let Ok(est) = self.estimator.update(&self.model, &mut self.data, &self.config.estimator, dt, &est_in) else { return false };
        self.kinematics.set_from_estimate(&est, &self.q_joints, &self.qd_joints);
        self.counters.touchdowns += self.schedule.land_and_lift(now_s, dt, walking, &events.touchdowns, &contacts, &est.foot_position_world_m);
        if !self.heading.started() {
            self.heading.reset(self.start_yaw_rad, &est.foot_position_world_m);
        }
        let heading = self.heading.update(self.schedule.legs(), now_s, dt);
        self.ground.update(&self.config.ground_plane, dt, &footholds(self.schedule.legs(), &est.foot_position_world_m));
        // CoM, DCM and the DCM plan from now.
        let Ok((com, vcom)) = self.kinematics.center_of_mass(&self.model, &mut self.data) else { return false };
        let omega = self.config.dcm.omega();
        let (reference, replan_error) = self.dcm_planner.plan(&self.config, &self.schedule, now_s, dt, heading.yaw_rad, &est.foot_position_world_m);
        self.counters.plan_errors += u64::from(replan_error.is_some());
        let dcm = DcmState { omega, dcm_world: com + vcom / omega, reference };
        let stance = stance_legs(&self.schedule, &contacts, &est.foot_position_world_m, now_s, walking);
        let target = self.ground.body_orientation(&self.config.ground_plane, heading.yaw_rad);
        let lowering_m = self.leg_reach.lowering_m(&self.config.leg_reach, dt, &self.data, &stance, &vcom, &target);
        let m = self.momentum(&com, &vcom, &dcm, self.ground.height_under_m(&com), self.ground.rise_rate_m_s(&vcom), lowering_m);
        // Step adjustment and speed-up, then the swing references.
        if self.config.balance.step_adjustment && self.schedule.allows_adjustment() {
            let mut adjusted_any = false;
            for sw in self.schedule.legs_mut().iter_mut().filter_map(|l| l.swing.as_mut()) {
                adjusted_any |= adjust_step(&self.config.step_adjustment, sw, &dcm, heading.yaw_rad, now_s, dt);
            }
            self.counters.step_adjustments += u64::from(adjusted_any);
        }
        track_swings(&self.config.swing, self.schedule.legs_mut(), now_s, dt);
        // Whole-body QP, leaky integration and the joint command.
        self.solve_qp(&qp_feet(self.schedule.legs(), &contacts, &est.foot_position_world_m), m.linear_momentum_rate_world_n, &heading, target);
        if self.leaky.step(&self.config.leaky_integration, dt, &self.q_joints, &self.qdd_joints).is_err() {
            self.counters.integration_errors += 1;
        }
        joint_impedance_command(&self.config.joint_impedance, self.leaky.q_desired(), self.leaky.qd_desired(), &self.tau_ff, &mut self.joint_commands);
        let s = hand_over_fraction(now_s, self.balance_start_s, self.config.modes.gain_ramp_s);
        blend_command(&self.joint_commands, &self.stance, &self.bus_to_model, &self.config.posture, s, &mut out.command);
        // Status and estimate.
        fill_balance_status(&mut out.status, &dcm, &com, &m.vrp_desired_world, &self.qp_out, qp_status_code(self.qp_out.status), self.schedule.legs());
        fill_estimate(&mut out.estimate, &est, &contacts);
        true
    }

    /// Momentum-rate control (eqs 9-14) of the CoM at `com_world` moving at `com_velocity_world`
    /// towards the DCM reference, at the nominal height less `lowering_m` (the legs' reach) over
    /// the support at `support_height_m` (the ground plane under the CoM), which rises at
    /// `support_rate_m_s` under the moving CoM.
    fn momentum(&self, com_world: &Vector3<f64>, com_velocity_world: &Vector3<f64>, dcm: &DcmState, support_height_m: f64, support_rate_m_s: f64, lowering_m: f64) -> MomentumOutput {
        let input = MomentumInput {
            mass_kg: self.mass_kg,
            omega: dcm.omega,
            gravity_m_s2: self.config.dcm.gravity_m_s2,
            com_world: *com_world,
            dcm_world: dcm.dcm_world,
            dcm_reference_world: dcm.reference.dcm_world,
            vrp_reference_world: dcm.reference.vrp_world,
            height_desired_m: self.com_height_m - lowering_m,
            height_m: com_world.z - support_height_m,
            height_rate_desired_m_s: support_rate_m_s,
            height_rate_m_s: com_velocity_world.z,
        };
        momentum_rate(&self.config.momentum, &input)
    }

    /// The whole-body QP at the kinematics' `q`, `v` with the foot tasks `feet`, the desired
    /// linear momentum rate and the body oriented `target_world` (the `heading` yaw tilted with
    /// the ground plane), turning at the heading's rate: its torques become the feed-forward and
    /// its joint accelerations leaky integration's input. When it fails, the last torques are
    /// held and the integration stops.
    fn solve_qp(&mut self, feet: &[FootInput; LEGS], linear_momentum_rate_world_n: Vector3<f64>, heading: &HeadingReference, target_world: UnitQuaternion<f64>) {
        let qp_in = InverseDynamicsQpInput {
            q: self.kinematics.q(),
            v: self.kinematics.v(),
            feet,
            linear_momentum_rate_world_n,
            body_orientation: BodyOrientationTarget {
                world_R_base: target_world,
                angular_velocity_world: Vector3::new(0.0, 0.0, heading.yaw_rate_rad_s),
                angular_acceleration_world: Vector3::zeros(),
            },
            privileged_joint_positions_rad: &self.stance[..self.n],
        };
        match self.qp.solve(&self.model, &qp_in, &mut self.qp_out) {
            Ok(()) => {
                self.tau_ff.copy_from_slice(self.qp_out.joint_torques_nm.as_slice());
                self.qdd_joints.copy_from_slice(&self.qp_out.qdd.as_slice()[6..]);
            }
            Err(_) => {
                self.counters.qp_failures += 1;
                self.qdd_joints.fill(0.0);
            }
        }
    }

    fn fill_status_basics(&self, out: &mut ControllerOutput) {
        let st = &mut out.status;
        st.mode = mode_code(self.modes.mode());
        st.step_adjustments = self.counters.step_adjustments;
        let contacts = self.detector.contacts();
        let balancing = matches!(self.modes.mode(), Mode::Stand | Mode::Walk);
        for (c, &in_contact) in st.contact.iter_mut().zip(&contacts) {
            *c = u8::from(balancing && in_contact);
        }
        if !balancing {
            st.qp_status = qp_status_code(QpStatus::Unsolved);
            st.qp_iterations = 0;
        }
    }
}

/// No estimate: zero positions and no contact, with the IMU's orientation so that the sample
/// stays a valid pose.
fn no_estimate(imu: &Imu, out: &mut ControllerOutput) {
    out.estimate = bytemuck::Zeroable::zeroed();
    out.estimate.world_pose_base.orientation_xyzw = imu.orientation_world_xyzw;
}

/// The status field's code of a QP outcome: 0 unsolved, 1 solved, 2 almost solved, 3 primal
/// infeasible, 4 dual infeasible, 5 iteration limit, 6 numerical trouble.
pub fn qp_status_code(s: QpStatus) -> u32 {
    match s {
        QpStatus::Unsolved => 0,
        QpStatus::Solved => 1,
        QpStatus::AlmostSolved => 2,
        QpStatus::PrimalInfeasible => 3,
        QpStatus::DualInfeasible => 4,
        QpStatus::MaxIterations => 5,
        QpStatus::NumericalTrouble => 6,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{Footstep, Problem};

    fn controller() -> Controller {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
        let robot = cairn_robots::config::load_robot(&path, None).expect("LLAMA loads");
        Controller::new(&robot, ControllerConfig::default()).expect("controller builds")
    }

    /// A plan of leg 0 stepping at 0.1-0.4 s and again at `second_start_s`-1.0 s, the second
    /// step by leg `second_quadrant`.
    fn plan(second_quadrant: u8, second_start_s: f64) -> FootstepPlan {
        let mut p: FootstepPlan = bytemuck::Zeroable::zeroed();
        let step = |quadrant, start_time_s, end_time_s| Footstep { quadrant, start_time_s, end_time_s, surface_normal_world: [0.0, 0.0, 1.0], ..bytemuck::Zeroable::zeroed() };
        p.steps[0] = step(0, 0.1, 0.4);
        p.steps[1] = step(second_quadrant, second_start_s, 1.0);
        p.len = 2;
        p
    }

    #[test]
    fn a_refused_plan_names_the_check_that_failed_and_the_step() {
        let mut c = controller();
        assert_eq!(c.set_plan(&plan(0, 0.5), None, 0), Ok(()));
        let unknown_leg = c.set_plan(&plan(7, 0.5), None, 0);
        assert!(
            matches!(unknown_leg, Err(PlanSetError::Invalid(SampleValidateError { field: "steps.quadrant", index: Some(1), problem: Problem::UnknownCode { value: 7 }, .. }))),
            "{unknown_leg:?}"
        );
        let overlap = c.set_plan(&plan(0, 0.3), None, 0);
        assert!(matches!(overlap, Err(PlanSetError::Sequence(ContactSequenceError::Overlap { index: 1, leg: 0, .. }))), "{overlap:?}");
        assert_eq!(overlap.map_err(|e| e.to_string()), Err("footstep plan refused: step 1 lifts leg 0 off at 0.3 s, before its previous step lands at 0.4 s".to_string()));
    }

    #[test]
    fn a_position_fix_is_refused_when_not_finite_and_taken_before_balance() {
        let mut c = controller();
        assert!(matches!(c.place_on_map([f64::NAN, 0.0], 0.0), Err(PlaceOnMapError::OutOfRange { .. })));
        assert!(matches!(c.place_on_map([0.0, 0.0], 1e9), Err(PlaceOnMapError::OutOfRange { .. })));
        assert_eq!(c.place_on_map([1.0, 2.0], 0.0), Ok(()));
    }

    /// Stands `c` up with every IMU sample at `tilt_rad` about x; the mode after the stand-up.
    fn stand_up_tilted(c: &mut Controller, tilt_rad: f64) -> Mode {
        let mut js: JointState = bytemuck::Zeroable::zeroed();
        js.len = c.n as u32;
        for (b, &m) in c.bus_to_model.iter().enumerate() {
            js.q_rad[b] = c.stance[m];
        }
        let mut imu: Imu = bytemuck::Zeroable::zeroed();
        let (s, w) = (0.5 * tilt_rad).sin_cos();
        imu.orientation_world_xyzw = [s, 0.0, 0.0, w];
        let mut out = ControllerOutput::default();
        c.request_mode(OperatorModeKind::StandUp, 0);
        let ticks = (c.config.modes.transition_duration_s / c.config.period_s()) as u64 + 2;
        for k in 0..ticks {
            c.tick(&ControllerInput { now_ns: k * c.config.period_ns(), joint_state: &js, imu: &imu }, &mut out);
        }
        c.mode()
    }

    #[test]
    fn a_stand_up_that_ends_tilted_past_the_limit_damps_instead_of_balancing() {
        let mut c = controller();
        assert_eq!(stand_up_tilted(&mut c, 1.0), Mode::Damp);
        assert_eq!(c.counters().balance_refused, 1);
        let mut c = controller();
        assert_eq!(stand_up_tilted(&mut c, 0.3), Mode::Stand, "a stand on a slope's tilt balances");
        assert_eq!(c.counters().balance_refused, 0);
    }
}
