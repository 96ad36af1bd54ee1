//! One controller tick (paper Figure 10): the whole pipeline from a joint-state and IMU sample
//! to the joint command, wired from the algorithm modules, with no I/O and no clock.
//!
//! [`Controller::tick`] runs, in order: the joint state mapped from bus to model order; the
//! virtual foot forces `f = -(J J^T)^-1 J tau` from the current-sensed torques; then by mode
//! - **damp**: every joint in damping;
//! - **stand-up / sit-down**: the minimum-jerk posture blend of [`crate::modes`] with gains
//!   ramping from damping;
//! - **stand / walk** (balance): contact detection, the state estimator, the contact sequence of
//!   the active plan (stand is walk with no steps), CoP waypoints, the DCM plan and its
//!   reference, momentum control, step adjustment and swing speed-up, swing references, the
//!   whole-body QP, leaky integration and the joint impedance command. Entering balance blends
//!   from the stand-up posture command into the whole-body command over
//!   `modes.gain_ramp_s`, so the hand-over does not jump.
//!
//! Time: `now_ns` is the clock the footstep plans count from (`FootstepPlan::start_ns`); the
//! integrators advance by the configured period each tick (one tick per joint-state sample).
//! Errors never panic: they become the status fields (`qp_status`, counters) and, where the
//! whole-body command cannot be computed, the posture command holds the nominal stance.
//!
//! Buffers are sized in [`Controller::new`]; a tick allocates nothing itself (clarabel, when the
//! QP falls back to it, allocates, see [`crate::inverse_dynamics_qp`]).

use cairn_robots::centroidal::center_of_mass;
use cairn_robots::config::Robot;
use cairn_robots::jacobian::{compute_joint_jacobians, frame_jacobian};
use cairn_robots::model::quaternion_xyzw;
use cairn_robots::{Data, Model, ReferenceFrame};
use nalgebra::{DMatrix, Matrix3, UnitQuaternion, Vector3};
use shared_types::{joint_status, ControllerStatus, FootstepPlan, Imu, JointCommand as JointCommandSample, JointMode, JointState, OperatorModeKind, PlanarRegions, MAX_JOINTS, MAX_STEPS, NO_REGION};

use crate::config::ControllerConfig;
use crate::contact::{contact_sequence, ContactPhase, Step, LEGS};
use crate::contact_detection::{ContactDetector, FootObservation, Touchdown};
use crate::cop::phase_cop;
use crate::dcm::{DcmPlan, DcmReference};
use crate::estimator::{Estimator, EstimatorInput, EstimatorState};
use crate::foothold_region::region_polygon_world;
use crate::inverse_dynamics_qp::{BodyOrientationTarget, FootInput, InverseDynamicsQp, InverseDynamicsQpCreateError, InverseDynamicsQpInput, InverseDynamicsQpOutput, QpStatus};
use crate::joint_impedance::{joint_impedance_command, JointCommand};
use crate::leaky_integration::LeakyIntegrator;
use crate::modes::{Mode, ModeMachine, ModeRequest};
use crate::momentum::{momentum_rate, MomentumInput};
use crate::polygon::ConvexPolygon;
use crate::step_adjustment::{step_offset, swing_speedup_s, StepAdjuster};
use crate::swing::{swing_step, FootState};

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
    /// The QP refused its config or the model.
    #[error(transparent)]
    Qp(#[from] InverseDynamicsQpCreateError),
}

/// A footstep plan the controller will not execute.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The sample failed its own validation.
    #[error("footstep plan refused: {0}")]
    Invalid(String),
    /// The steps do not form a walk (the contact sequence's check).
    #[error("footstep plan refused: {0}")]
    Sequence(#[from] crate::contact::ContactSequenceError),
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
    /// Ticks with a nonzero step adjustment.
    pub step_adjustments: u64,
    /// Touchdowns detected.
    pub touchdowns: u64,
    /// Touchdowns declared because the foot was later than `balance.max_late_touchdown_s`.
    pub forced_touchdowns: u64,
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

/// A step of the active plan, absolute time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlanStep {
    step: Step,
    normal: Vector3<f64>,
    /// The world-x-y polygon of the planar region the step was planned on, when the plan names
    /// one and it was among the regions given with the plan.
    region: Option<ConvexPolygon>,
}

/// A leg's swing in progress.
#[derive(Debug, Clone, Copy)]
struct Swing {
    planned: PlanStep,
    /// Touchdown time after speed-up, s.
    touchdown_s: f64,
    lift_off_world: Vector3<f64>,
    target_world: Vector3<f64>,
    desired: FootState,
    adjuster: StepAdjuster,
}

#[derive(Debug, Clone, Copy)]
struct Leg {
    /// Index in the plan of this leg's next step not yet lifted, if any.
    next: Option<usize>,
    swing: Option<Swing>,
    normal: Vector3<f64>,
    planned_foothold: Vector3<f64>,
    adjusted_foothold: Vector3<f64>,
    touchdown_error_s: f64,
    /// The planned height of the foothold this foot stands on, when it landed from a planned
    /// step (for the estimator's anchor).
    stance_planned_height_m: Option<f64>,
}

impl Default for Leg {
    fn default() -> Self {
        Self {
            next: None,
            swing: None,
            normal: Vector3::z(),
            planned_foothold: Vector3::zeros(),
            adjusted_foothold: Vector3::zeros(),
            touchdown_error_s: 0.0,
            stance_planned_height_m: None,
        }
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
    dt_s: f64,
    /// Nominal stance and sitting posture, model order (padded to MAX_JOINTS).
    stance: [f64; MAX_JOINTS],
    sitting: [f64; MAX_JOINTS],
    /// Desired CoM height above the stance feet, m (the nominal stance's).
    com_height_m: f64,
    modes: ModeMachine<MAX_JOINTS>,
    posture_target: [f64; MAX_JOINTS],
    estimator: Estimator,
    detector: ContactDetector,
    qp: InverseDynamicsQp,
    qp_out: InverseDynamicsQpOutput,
    leaky: LeakyIntegrator,
    dcm: DcmPlan,
    phases: Vec<ContactPhase>,
    waypoints: Vec<(f64, f64, Vector3<f64>)>,
    sequence: Vec<Step>,
    plan: Vec<PlanStep>,
    plan_allows_adjustment: bool,
    legs: [Leg; LEGS],
    balance_start_s: f64,
    heading_rad: f64,
    data: Data,
    q: Vec<f64>,
    v: Vec<f64>,
    q_joints: Vec<f64>,
    qd_joints: Vec<f64>,
    tau_joints: Vec<f64>,
    qdd_joints: Vec<f64>,
    tau_ff: Vec<f64>,
    jacobian: DMatrix<f64>,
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
        let mut data = Data::new(&model);
        // The nominal CoM height over the feet: the height the balance modes hold.
        let mut q = model.neutral();
        q[7..].copy_from_slice(&stance[..n]);
        let v = vec![0.0; model.nv];
        let com_height_m = {
            let _ = center_of_mass(&model, &mut data, &q, &v);
            cairn_robots::forward_kinematics::update_frame_placements(&model, &mut data);
            let foot_z = feet.iter().map(|&f| data.world_X_frame[f].translation.z).sum::<f64>() / LEGS as f64;
            data.com.z - foot_z
        };
        let phase_capacity = 2 * MAX_STEPS + 2;
        Ok(Self {
            dt_s: config.period_s(),
            mass_kg: model.total_mass(),
            estimator: Estimator::new(&model, feet),
            leaky: LeakyIntegrator::new(n),
            jacobian: DMatrix::zeros(6, model.nv),
            q,
            v,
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
            modes: ModeMachine::new(),
            posture_target: stance,
            detector: ContactDetector::default(),
            qp,
            qp_out,
            dcm: DcmPlan::with_capacity(phase_capacity),
            phases: Vec::with_capacity(phase_capacity),
            waypoints: Vec::with_capacity(phase_capacity),
            sequence: Vec::with_capacity(MAX_STEPS + LEGS),
            plan: Vec::with_capacity(MAX_STEPS),
            plan_allows_adjustment: false,
            legs: [Leg::default(); LEGS],
            balance_start_s: 0.0,
            heading_rad: 0.0,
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
            // Stop walking: swings in flight finish, no new step starts.
            self.plan.clear();
            for leg in &mut self.legs {
                leg.next = None;
            }
        }
        if before == Mode::Stand && after == Mode::Walk {
            self.pick_next_steps(now_s);
        }
        after
    }

    /// Makes `plan` the active plan (replacing the previous one at once: legs in swing keep
    /// their swing unless the new plan has a step of theirs in progress, which then takes
    /// over). Steps that lifted off before now are skipped. `regions`, the planar regions the
    /// plan was made on, keep adjusted steps on their regions (`step_adjustment.
    /// constrain_to_region`); without them, or for a step on no region, adjustment is free.
    pub fn set_plan(&mut self, plan: &FootstepPlan, regions: Option<&PlanarRegions>, now_ns: u64) -> Result<(), PlanError> {
        use shared_types::Validate;
        plan.validate().map_err(|e| PlanError::Invalid(e.to_string()))?;
        let start_s = plan.start_ns as f64 * 1e-9;
        let n = plan.len as usize;
        let mut steps = [PlanStep { step: Step { leg: 0, start_s: 0.0, end_s: 0.0, touchdown_world: Vector3::zeros() }, normal: Vector3::z(), region: None }; MAX_STEPS];
        for (k, s) in plan.steps[..n].iter().enumerate() {
            let normal = Vector3::from(s.surface_normal_world);
            let touchdown_world = Vector3::from(s.touchdown_world_m);
            steps[k] = PlanStep {
                step: Step { leg: usize::from(s.quadrant), start_s: start_s + s.start_time_s, end_s: start_s + s.end_time_s, touchdown_world },
                normal: if normal.norm() > 0.5 { normal.normalize() } else { Vector3::z() },
                region: regions.filter(|_| s.region_id != NO_REGION).and_then(|r| region_polygon_world(r, s.region_id, &touchdown_world)),
            };
        }
        // The contact sequence's own checks (leg range, timing, overlap), on the plan alone.
        self.sequence.clear();
        self.sequence.extend(steps[..n].iter().map(|p| p.step));
        contact_sequence(now_ns as f64 * 1e-9, &[Vector3::zeros(); LEGS], &self.sequence, &mut self.phases)?;
        self.plan.clear();
        self.plan.extend_from_slice(&steps[..n]);
        self.plan_allows_adjustment = plan.step_adjustment != 0;
        let now_s = now_ns as f64 * 1e-9;
        for (leg_index, leg) in self.legs.iter_mut().enumerate() {
            if let Some(sw) = &mut leg.swing {
                if let Some(p) = self.plan.iter().find(|p| p.step.leg == leg_index && p.step.start_s <= now_s && p.step.end_s > now_s) {
                    sw.planned = *p;
                    sw.touchdown_s = p.step.end_s;
                }
            }
        }
        if self.modes.mode() == Mode::Walk {
            self.pick_next_steps(now_s);
        }
        Ok(())
    }

    /// Each leg's next step: the first of its steps lifting off from now on (after the one in
    /// flight, for a swinging leg).
    fn pick_next_steps(&mut self, now_s: f64) {
        for (leg_index, leg) in self.legs.iter_mut().enumerate() {
            let in_flight = leg.swing.map(|s| s.planned.step);
            let after = in_flight.map_or(now_s, |s| s.end_s.max(now_s));
            leg.next = self.plan.iter().position(|p| p.step.leg == leg_index && p.step.start_s >= after - 1e-9 && Some(p.step) != in_flight);
        }
    }

    fn next_step_of(&self, leg: usize, after: usize) -> Option<usize> {
        (after + 1..self.plan.len()).find(|&k| self.plan[k].step.leg == leg)
    }

    /// Runs one tick.
    pub fn tick(&mut self, input: &ControllerInput, out: &mut ControllerOutput) {
        self.counters.ticks += 1;
        let now_s = input.now_ns as f64 * 1e-9;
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
        if damped && self.impedance_ticks >= 2 {
            let q = self.measured_posture();
            self.modes.motors_not_following(now_s, &q, &self.stance);
        }
        let before = self.modes.mode();
        let blend = self.modes.tick(&self.config.modes, now_s, &mut self.posture_target);
        let mode = self.modes.mode();
        if before == Mode::StandUp && mode == Mode::Stand {
            self.enter_balance(now_s, input.imu);
        }
        if !matches!(mode, Mode::Stand | Mode::Walk) {
            no_estimate(input.imu, out);
        }
        match mode {
            Mode::Damp => self.damp_command(&mut out.command),
            Mode::StandUp | Mode::SitDown => self.posture_command(blend.gain_fraction, &mut out.command),
            Mode::Stand | Mode::Walk => {
                if !self.balance_tick(now_s, input.imu, out) {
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

    fn enter_balance(&mut self, now_s: f64, imu: &Imu) {
        self.estimator.reset();
        self.detector = ContactDetector::default();
        self.qp.reset();
        let _ = self.leaky.reset(&self.q_joints);
        self.legs = [Leg::default(); LEGS];
        self.balance_start_s = now_s;
        self.heading_rad = yaw_of(&quaternion_xyzw(imu.orientation_world_xyzw));
        self.plan.clear();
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

    /// The virtual force of each foot from the sensed torques, world axes (section 5.3). Needs
    /// `self.q` and `self.v` set.
    /// Also returns each foot's velocity, world axes, from `self.v`.
    fn foot_forces_and_velocities(&mut self) -> ([Vector3<f64>; LEGS], [Vector3<f64>; LEGS]) {
        let mut forces = [Vector3::zeros(); LEGS];
        let mut velocities = [Vector3::zeros(); LEGS];
        if compute_joint_jacobians(&self.model, &mut self.data, &self.q).is_err() {
            return (forces, velocities);
        }
        for (leg, force) in forces.iter_mut().enumerate() {
            if frame_jacobian(&self.model, &self.data, self.feet[leg], ReferenceFrame::LocalWorldAligned, &mut self.jacobian).is_err() {
                continue;
            }
            // J_j^T f = -tau on the leg's joints (leg gravity neglected): f = -(A A^T)^-1 A tau.
            let mut aat = Matrix3::zeros();
            let mut at = Vector3::zeros();
            // A swinging leg's sensed torque is mostly the feed-forward that moves it through
            // the air (the sensed torque is the motor's, one bus cycle old): only the rest, the
            // impedance's answer to a deviation, is evidence of contact.
            let swinging = self.legs[leg].swing.is_some();
            for k in 0..self.n {
                let col = Vector3::new(self.jacobian[(0, 6 + k)], self.jacobian[(1, 6 + k)], self.jacobian[(2, 6 + k)]);
                aat += col * col.transpose();
                at += col * (self.tau_joints[k] - if swinging { self.tau_ff[k] } else { 0.0 });
            }
            if let Some(inv) = aat.try_inverse() {
                *force = -(inv * at);
            }
            let mut vel = Vector3::zeros();
            for (k, vk) in self.v.iter().enumerate() {
                vel += Vector3::new(self.jacobian[(0, k)], self.jacobian[(1, k)], self.jacobian[(2, k)]) * *vk;
            }
            velocities[leg] = vel;
        }
        (forces, velocities)
    }

    /// Fills q and v from an estimate.
    fn set_configuration(&mut self, s: &EstimatorState) {
        let r = s.base_orientation_world;
        self.q[..3].copy_from_slice(s.base_position_world_m.as_slice());
        let c = r.quaternion().coords;
        self.q[3..7].copy_from_slice(&[c.x, c.y, c.z, c.w]);
        self.q[7..].copy_from_slice(&self.q_joints);
        let v_body = r.inverse() * s.base_velocity_world_m_s;
        self.v[..3].copy_from_slice(v_body.as_slice());
        self.v[3..6].copy_from_slice(s.base_angular_velocity_body_rad_s.as_slice());
        self.v[6..].copy_from_slice(&self.qd_joints);
    }

    /// One balance tick; false when no command could be computed.
    // Per-leg loops index several per-leg arrays at once; iterators would hide that.
    #[allow(clippy::needless_range_loop)]
    fn balance_tick(&mut self, now_s: f64, imu: &Imu, out: &mut ControllerOutput) -> bool {
        let dt = self.dt_s;
        let walking = self.modes.mode() == Mode::Walk;
        // Kinematics at the last estimate (orientation from the IMU of this tick) for the
        // virtual forces and foot velocities.
        let orientation = quaternion_xyzw(imu.orientation_world_xyzw);
        let prior = self.estimator.state().copied();
        if let Some(s) = prior {
            self.set_configuration(&EstimatorState { base_orientation_world: orientation, ..s });
        } else {
            self.q[..3].fill(0.0);
            let c = orientation.quaternion().coords;
            self.q[3..7].copy_from_slice(&[c.x, c.y, c.z, c.w]);
            self.q[7..].copy_from_slice(&self.q_joints);
            self.v[..6].fill(0.0);
            self.v[6..].copy_from_slice(&self.qd_joints);
        }
        let (forces, foot_velocities) = self.foot_forces_and_velocities();
        // Contact detection against the plan.
        if walking {
            for (leg_index, leg) in self.legs.iter_mut().enumerate() {
                // Steps whose time passed before they could start are skipped.
                while let Some(k) = leg.next {
                    if leg.swing.is_none() && self.plan[k].step.end_s <= now_s {
                        leg.next = (k + 1..self.plan.len()).find(|&j| self.plan[j].step.leg == leg_index);
                    } else {
                        break;
                    }
                }
            }
            // A foot past its touchdown time still in the air holds every lift-off that is due:
            // lifting on the clock would leave the robot on one or no foot. The held steps move
            // later whole, keeping their swing durations.
            let late = self.config.balance.hold_lift_off_for_late_feet && self.legs.iter().any(|l| l.swing.is_some_and(|sw| now_s > sw.touchdown_s));
            if late {
                for leg in &self.legs {
                    if let (None, Some(k)) = (leg.swing, leg.next) {
                        let step = &mut self.plan[k].step;
                        if step.start_s <= now_s + dt {
                            let delay = now_s + dt - step.start_s;
                            step.start_s += delay;
                            step.end_s += delay;
                        }
                    }
                }
            }
        }
        let mut obs = [FootObservation { virtual_force_z_n: 0.0, velocity_world_m_s: Vector3::zeros(), planned_swing_s: None }; LEGS];
        for leg in 0..LEGS {
            let l = &self.legs[leg];
            obs[leg] = FootObservation {
                virtual_force_z_n: forces[leg].z,
                velocity_world_m_s: foot_velocities[leg],
                planned_swing_s: match (l.swing, l.next) {
                    (Some(sw), _) => Some((sw.planned.step.start_s, sw.touchdown_s)),
                    (None, Some(k)) if walking => Some((self.plan[k].step.start_s, self.plan[k].step.end_s)),
                    _ => None,
                },
            };
        }
        let mut touchdowns: [Option<Touchdown>; LEGS] = [None; LEGS];
        self.detector.update(&self.config.contact_detection, now_s, &obs, &mut touchdowns);
        // A foot that never finds the ground is declared down: the plan must go on.
        for leg in 0..LEGS {
            if let Some(sw) = self.legs[leg].swing {
                if touchdowns[leg].is_none() && !self.detector.contacts()[leg] && now_s > sw.touchdown_s + self.config.balance.max_late_touchdown_s {
                    self.detector.set_contact(leg, true);
                    touchdowns[leg] = Some(Touchdown { leg, time_s: now_s, error_s: now_s - sw.touchdown_s, assumed: true });
                    self.counters.forced_touchdowns += 1;
                }
            }
        }
        let contacts = self.detector.contacts();
        // Estimation.
        let est_in = EstimatorInput {
            orientation_world_xyzw: imu.orientation_world_xyzw,
            angular_velocity_body_rad_s: Vector3::from(imu.angular_velocity_imu_rad_s),
            linear_acceleration_body_m_s2: Vector3::from(imu.linear_acceleration_imu_m_s2),
            q_joints: &self.q_joints,
            qd_joints: &self.qd_joints,
            contact: contacts,
            planned_height_m: std::array::from_fn(|l| self.legs[l].stance_planned_height_m),
            foot_force_z_n: std::array::from_fn(|l| forces[l].z),
        };
        let est = match self.estimator.update(&self.model, &self.config.estimator, dt, &est_in) {
            Ok(s) => s,
            Err(_) => return false,
        };
        self.set_configuration(&est);
        // Lift-offs and touchdowns.
        for leg in 0..LEGS {
            if touchdowns[leg].is_some() {
                if let Some(sw) = self.legs[leg].swing.take() {
                    self.legs[leg].touchdown_error_s = now_s - sw.planned.step.end_s;
                    self.legs[leg].stance_planned_height_m = Some(sw.planned.step.touchdown_world.z);
                    self.legs[leg].normal = sw.planned.normal;
                    self.counters.touchdowns += 1;
                }
            }
            if !contacts[leg] && self.legs[leg].swing.is_none() {
                if let Some(k) = self.legs[leg].next.filter(|&k| walking && self.plan[k].step.start_s <= now_s + 0.5 * dt) {
                    let planned = self.plan[k];
                    let foot = est.foot_position_world_m[leg];
                    self.legs[leg].swing = Some(Swing {
                        planned,
                        touchdown_s: planned.step.end_s,
                        lift_off_world: foot,
                        target_world: planned.step.touchdown_world,
                        desired: FootState { position_world_m: foot, velocity_world_m_s: Vector3::zeros(), acceleration_world_m_s2: Vector3::zeros() },
                        adjuster: StepAdjuster::default(),
                    });
                    self.legs[leg].planned_foothold = planned.step.touchdown_world;
                    self.legs[leg].stance_planned_height_m = None;
                    self.legs[leg].next = self.next_step_of(leg, k);
                }
            }
        }
        // CoM and DCM.
        if center_of_mass(&self.model, &mut self.data, &self.q, &self.v).is_err() {
            return false;
        }
        let (com, vcom) = (self.data.com, self.data.vcom);
        let omega = self.config.dcm.omega();
        let dcm = com + vcom / omega;
        // The DCM plan from now.
        let reference = self.plan_dcm(now_s, &est);
        // Support height: the mean of the feet in contact (all feet when none is).
        let stance = contacts.iter().filter(|&&c| c).count();
        let support_z = if stance > 0 {
            (0..LEGS).filter(|&l| contacts[l]).map(|l| est.foot_position_world_m[l].z).sum::<f64>() / stance as f64
        } else {
            est.foot_position_world_m.iter().map(|p| p.z).sum::<f64>() / LEGS as f64
        };
        let m = momentum_rate(
            &self.config.momentum,
            &MomentumInput {
                mass_kg: self.mass_kg,
                omega,
                gravity_m_s2: self.config.dcm.gravity_m_s2,
                com_world: com,
                dcm_world: dcm,
                dcm_reference_world: reference.dcm_world,
                vrp_reference_world: reference.vrp_world,
                height_desired_m: self.com_height_m,
                height_m: com.z - support_z,
                height_rate_desired_m_s: 0.0,
                height_rate_m_s: vcom.z,
            },
        );
        // Step adjustment, speed-up and swing references.
        let adjust = self.config.balance.step_adjustment && self.plan_allows_adjustment;
        let mut adjusted_any = false;
        for leg in 0..LEGS {
            let Some(mut sw) = self.legs[leg].swing else { continue };
            let remaining = sw.touchdown_s - now_s;
            if adjust {
                let offset = step_offset(&self.config.step_adjustment, omega, remaining, &dcm, &reference.dcm_world);
                let region = sw.planned.region.as_ref().filter(|_| self.config.step_adjustment.constrain_to_region);
                sw.target_world = sw.adjuster.update(&self.config.step_adjustment, dt, offset, &sw.planned.step.touchdown_world, region);
                let earlier = swing_speedup_s(&self.config.step_adjustment, omega, self.heading_rad, remaining, &dcm, &reference.dcm_world, &reference.vrp_world);
                sw.touchdown_s = sw.touchdown_s.min(sw.planned.step.end_s - earlier);
                adjusted_any |= (sw.target_world - sw.planned.step.touchdown_world).norm() > 1e-4;
            }
            sw.desired = swing_step(&self.config.swing, &sw.desired, &sw.lift_off_world, &sw.target_world, sw.planned.step.start_s, sw.touchdown_s, now_s, dt);
            self.legs[leg].adjusted_foothold = sw.target_world;
            self.legs[leg].swing = Some(sw);
        }
        if adjusted_any {
            self.counters.step_adjustments += 1;
        }
        // Whole-body QP.
        let mut feet_in = [FootInput::in_contact_flat(); LEGS];
        for leg in 0..LEGS {
            feet_in[leg].in_contact = contacts[leg];
            feet_in[leg].contact_normal_world = self.legs[leg].normal;
            if let Some(sw) = self.legs[leg].swing.filter(|_| !contacts[leg]) {
                feet_in[leg].position_world = sw.desired.position_world_m;
                feet_in[leg].velocity_world = sw.desired.velocity_world_m_s;
                feet_in[leg].acceleration_world = sw.desired.acceleration_world_m_s2;
            } else if !contacts[leg] {
                // Out of contact without a swing (lost contact): hold where the foot is.
                feet_in[leg].position_world = est.foot_position_world_m[leg];
            }
        }
        let body = BodyOrientationTarget {
            world_R_base: UnitQuaternion::from_euler_angles(0.0, 0.0, self.heading_rad),
            angular_velocity_world: Vector3::zeros(),
            angular_acceleration_world: Vector3::zeros(),
        };
        let qp_in = InverseDynamicsQpInput {
            q: &self.q,
            v: &self.v,
            feet: &feet_in,
            linear_momentum_rate_world_n: m.linear_momentum_rate_world_n,
            body_orientation: body,
            privileged_joint_positions_rad: &self.stance[..self.n],
        };
        match self.qp.solve(&self.model, &qp_in, &mut self.qp_out) {
            Ok(()) => {
                self.tau_ff.copy_from_slice(self.qp_out.joint_torques_nm.as_slice());
                self.qdd_joints.copy_from_slice(&self.qp_out.qdd.as_slice()[6..]);
            }
            Err(_) => {
                // Hold the last torques, stop integrating.
                self.counters.qp_failures += 1;
                self.qdd_joints.fill(0.0);
            }
        }
        let _ = self.leaky.step(&self.config.leaky_integration, dt, &self.q_joints, &self.qdd_joints);
        joint_impedance_command(&self.config.joint_impedance, self.leaky.q_desired(), self.leaky.qd_desired(), &self.tau_ff, &mut self.joint_commands);
        // Hand-over from the stand-up posture: blend both commands over the gain ramp.
        let s = if self.config.modes.gain_ramp_s > 0.0 { ((now_s - self.balance_start_s) / self.config.modes.gain_ramp_s).clamp(0.0, 1.0) } else { 1.0 };
        let p = &self.config.posture;
        let c = &mut out.command;
        *c = bytemuck::Zeroable::zeroed();
        c.len = self.n as u32;
        for (b, &mi) in self.bus_to_model.iter().enumerate() {
            let j = &self.joint_commands[mi];
            c.q_des_rad[b] = (1.0 - s) * self.stance[mi] + s * j.position_rad;
            c.qd_des_rad_s[b] = s * j.velocity_rad_s;
            c.tau_ff_nm[b] = s * j.feedforward_torque_nm;
            c.kp_nm_per_rad[b] = (1.0 - s) * p.transition_kp_nm_per_rad + s * j.stiffness_nm_per_rad;
            c.kd_nms_per_rad[b] = (1.0 - s) * p.transition_kd_nm_s_per_rad + s * j.damping_nm_s_per_rad;
            c.mode[b] = JointMode::Impedance as u8;
        }
        // Status and estimate.
        let st = &mut out.status;
        st.dcm_reference_world_m = reference.dcm_world.into();
        st.dcm_estimate_world_m = dcm.into();
        st.com_world_m = com.into();
        st.vrp_world_m = m.vrp_desired_world.into();
        st.qp_iterations = self.qp_out.iterations;
        st.qp_status = qp_status_code(self.qp_out.status);
        for leg in 0..LEGS {
            st.planned_foothold_world_m[leg] = self.legs[leg].planned_foothold.into();
            st.adjusted_foothold_world_m[leg] = self.legs[leg].adjusted_foothold.into();
            st.touchdown_error_s[leg] = self.legs[leg].touchdown_error_s;
        }
        let e = &mut out.estimate;
        e.world_pose_base.position_m = est.base_position_world_m.into();
        let qc = est.base_orientation_world.quaternion().coords;
        e.world_pose_base.orientation_xyzw = [qc.x, qc.y, qc.z, qc.w];
        e.base_linear_velocity_world_m_s = est.base_velocity_world_m_s.into();
        e.base_angular_velocity_body_rad_s = est.base_angular_velocity_body_rad_s.into();
        for leg in 0..LEGS {
            e.foot_pos_world_m[leg] = est.foot_position_world_m[leg].into();
            e.contact[leg] = u8::from(contacts[leg]);
        }
        true
    }

    /// Rebuilds the contact sequence from now (steps in flight, then each leg's next steps),
    /// the CoP waypoints and the DCM plan, and returns the reference at now. On a sequence error
    /// the last plan is kept.
    fn plan_dcm(&mut self, now_s: f64, est: &EstimatorState) -> DcmReference {
        self.sequence.clear();
        for leg in &self.legs {
            if let Some(sw) = leg.swing {
                let mut s = sw.planned.step;
                s.end_s = sw.touchdown_s.max(now_s + self.dt_s);
                self.sequence.push(s);
            }
        }
        let firsts = self.legs.map(|l| l.next);
        let from = firsts.iter().flatten().copied().min();
        if let Some(from) = from {
            for k in from..self.plan.len() {
                let p = self.plan[k].step;
                if firsts[p.leg].is_some_and(|f| k >= f) {
                    self.sequence.push(p);
                }
            }
        }
        // By lift-off, as the contact sequence wants (unstable: the standard stable sort
        // allocates, and steps lifting at one instant are different legs).
        self.sequence.sort_unstable_by(|a, b| a.start_s.total_cmp(&b.start_s));
        if contact_sequence(now_s, &est.foot_position_world_m, &self.sequence, &mut self.phases).is_err() {
            self.counters.plan_errors += 1;
            return self.dcm.evaluate(now_s);
        }
        // The final stance: every leg on its last touchdown.
        let mut last = est.foot_position_world_m;
        for s in &self.sequence {
            last[s.leg] = s.touchdown_world;
        }
        let end = self.phases.last().map_or(now_s, |p| p.end_s);
        if self.phases.len() < self.phases.capacity() {
            self.phases.push(ContactPhase { start_s: end, end_s: end + self.config.balance.final_stance_s, feet_world: last.map(Some) });
        }
        self.waypoints.clear();
        let mut previous = None;
        for phase in &self.phases {
            let next_touchdown = self.sequence.iter().filter(|s| s.end_s >= phase.end_s).min_by(|a, b| a.end_s.total_cmp(&b.end_s)).map(|s| s.touchdown_world);
            let cop = phase_cop(&self.config.cop, phase, self.heading_rad, next_touchdown).or(previous);
            if let Some(c) = cop {
                self.waypoints.push((phase.start_s, phase.end_s, c));
                previous = Some(c);
            }
        }
        if self.dcm.compute(&self.config.dcm, &self.waypoints).is_err() {
            self.counters.plan_errors += 1;
        }
        self.dcm.evaluate(now_s)
    }

    #[allow(clippy::needless_range_loop)]
    fn fill_status_basics(&self, out: &mut ControllerOutput) {
        let st = &mut out.status;
        st.mode = mode_code(self.modes.mode());
        st.step_adjustments = self.counters.step_adjustments;
        let contacts = self.detector.contacts();
        let balancing = matches!(self.modes.mode(), Mode::Stand | Mode::Walk);
        for leg in 0..LEGS {
            st.contact[leg] = u8::from(balancing && contacts[leg]);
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
