//! The pure core: [`Sim`] owns the world, the robot, its actuators and motors, and the sensors,
//! and [`Sim::step`] advances one control period from that period's bus frames.
//!
//! It never reads the wall clock: simulated time is the number of steps times the control
//! period, and every random number comes from one ChaCha8 stream seeded from the config, so
//! the same seed, course and frames give bit-identical outputs. It opens no channel (the
//! shell in [`crate::run`] does).
//!
//! ## One period
//!
//! 1. The motors decode this period's frames and reply with the state measured at the start of
//!    the period (encoder position, velocity, current-sensed torque): the controller sees the
//!    robot one bus cycle late, as on hardware. With `[bus_faults]`, frames are dropped or
//!    corrupted on their way in and the replies on their way out ([`crate::bus_faults`]).
//! 2. For each physics step of the period, each motor turns its command into a torque from its
//!    own encoder reading, limited by the torque-speed curve; the joint's dry friction bound
//!    (stiction at rest, Coulomb in motion), viscous damping and reflected rotor inertia are
//!    handed to rapier, which treats them implicitly; rapier steps.
//! 3. Ground truth, the fall detector, the IMU and the LIDAR read the new state.
//!
//! ## Start posture and pushes
//!
//! The config's `[start]` ([`crate::config::StartConfig`]) sets the starting joint angles and
//! the drop height; [`Sim::push_base`] applies an external force at the base's centre of mass
//! over the next physics steps (push-recovery tests). Both are deterministic: the same seed,
//! frames and pushes give bit-identical runs.

use cairn_bus_protocol::actuator::{Actuator as WireMap, ActuatorMapError, WireSide};
use cairn_robots::config::Robot;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;
use shared_types::{CanFrame, GroundTruth, Imu, PointCloud, Pose as SamplePose};

use crate::actuator::Actuator;
use crate::bus_faults::{BusFaultStats, BusFaults, Direction};
use crate::config::SimConfig;
use crate::course::Course;
use crate::imu::ImuModel;
use crate::lidar::Lidar;
use crate::motor::{BusStats, Measured, MotorBus, SimMotor};
use crate::world::{self, Part, RobotPhysics, WorldBuildError};

/// Why a simulator could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimBuildError {
    /// The world could not be built.
    #[error(transparent)]
    World(#[from] WorldBuildError),
    /// A joint's actuator is missing from the robot config (it validates this; kept for
    /// configs built in code).
    #[error("joint `{0}` has no actuator")]
    NoActuator(String),
    /// The bus protocol's joint-to-wire map refused the config.
    #[error(transparent)]
    Wire(#[from] ActuatorMapError),
    /// A `[start]` joint the robot does not have.
    #[error("`start.joint_positions_rad.{joint}`: the robot has no joint `{joint}` (its joints: {known})")]
    UnknownStartJoint {
        /// The name given.
        joint: String,
        /// The robot's joints, bus order, comma-separated.
        known: String,
    },
    /// A `[start]` angle outside the joint's URDF limits.
    #[error("`start.joint_positions_rad.{joint}`: {value} rad is outside the joint's limits [{lower}, {upper}] rad")]
    StartOutOfLimits {
        /// The joint.
        joint: String,
        /// The angle given, rad.
        value: f64,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
}

/// Why [`Sim::push_base`] refused a push.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PushError {
    /// A force component is NaN or infinite.
    #[error("push force must be finite, got {0:?} N")]
    NonFiniteForce([f64; 3]),
    /// The duration is negative, NaN or infinite.
    #[error("push duration must be finite and zero or positive, got {0} s")]
    BadDuration(f64),
}

/// What one step produces.
pub struct SimOutput {
    /// Reply frames of the motors, in the order of the commands.
    pub replies: Vec<CanFrame>,
    /// The IMU sample (header left for the publisher).
    pub imu: Imu,
    /// Ground truth (header left for the publisher).
    pub ground_truth: GroundTruth,
    /// The last completed LIDAR sweep.
    pub cloud: Box<PointCloud>,
    /// True when this step completed a sweep into `cloud`.
    pub cloud_ready: bool,
}

impl Default for SimOutput {
    fn default() -> Self {
        Self {
            replies: Vec::with_capacity(shared_types::MAX_CAN_FRAMES),
            imu: bytemuck::Zeroable::zeroed(),
            ground_truth: bytemuck::Zeroable::zeroed(),
            cloud: bytemuck::allocation::zeroed_box(),
            cloud_ready: false,
        }
    }
}

/// The simulated robot in its world.
pub struct Sim {
    config: SimConfig,
    /// The rapier world (public for tests and tools that add objects or inspect contacts).
    pub world: PhysicsWorld,
    /// The robot's handles and joints.
    pub robot: RobotPhysics,
    actuators: Vec<Actuator>,
    /// The simulated motors.
    pub bus: MotorBus,
    faults: BusFaults,
    /// This period's frames as they arrive, after the faults.
    arrived: Vec<CanFrame>,
    imu: ImuModel,
    lidar: Option<Lidar>,
    rng: ChaCha8Rng,
    steps: u64,
    /// Since when the robot stands (base high enough, upright, no thigh or body on the
    /// terrain) without a break, ns of simulated time.
    up_since_ns: Option<u64>,
    /// The robot has stood `fall.arm_after_s` (the config's docs): only then can it fall.
    fall_armed: bool,
    fallen: bool,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    measured: Vec<Measured>,
    /// The push in progress: its force (world frame, N) and the simulated time it still lasts.
    push_force: Vector,
    push_remaining_ns: u64,
    /// The base body carries a push force from the last physics step (to clear).
    push_applied: bool,
}

fn sample_pose(p: &Pose) -> SamplePose {
    let q = p.rotation;
    SamplePose { position_m: p.translation.to_array(), orientation_xyzw: [q.x, q.y, q.z, q.w] }
}

/// Which parts other than the feet touch the terrain ([`Sim::touching_parts`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TouchingParts {
    /// A shape of the body.
    pub body: bool,
    /// Thighs, bit `k` for foot `k`.
    pub thighs: u8,
    /// Shins, bit `k` for foot `k`.
    pub shins: u8,
}

impl Sim {
    /// A simulator of `robot` on `course` at the course's start, at rest, motors outside motor
    /// mode. Without a `[start]` posture the robot stands in its nominal stance with its lowest
    /// foot point on the ground; with one (`config.start`), in that posture with the lowest point
    /// of any of its colliders `drop_height_m` above the ground.
    ///
    /// Errors: a `[start]` joint the robot does not have, or an angle outside its URDF limits
    /// (both naming `start.joint_positions_rad.<joint>`), besides world and actuator errors.
    pub fn new(config: &SimConfig, robot: &Robot, course: &Course) -> Result<Self, SimBuildError> {
        let order = &robot.config.bus_joint_order;
        for (name, &value) in &config.start.joint_positions_rad {
            if !order.contains(name) {
                return Err(SimBuildError::UnknownStartJoint { joint: name.clone(), known: order.join(", ") });
            }
            let limits = robot.model.body_of_joint(name).and_then(|b| robot.model.bodies[b].limits);
            if let Some(l) = limits {
                if !(l.lower <= value && value <= l.upper) {
                    return Err(SimBuildError::StartOutOfLimits { joint: name.clone(), value, lower: l.lower, upper: l.upper });
                }
            }
        }
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::new(0.0, 0.0, -config.physics.gravity_m_s2);
        w.integration_parameters = world::integration_parameters(&config.physics, config.physics_step_s());
        world::add_terrain(&mut w, course)?;
        // Collision detection with no time passing: the terrain becomes queryable.
        w.integration_parameters.dt = 0.0;
        w.step();
        w.integration_parameters.dt = config.physics_step_s();
        let [x, y] = course.start.xy_m;
        let ground = world::terrain_height(&w, x, y, 100.0).unwrap_or(0.0);
        let start = &config.start;
        let q0: Vec<f64> = order
            .iter()
            .map(|j| start.joint_positions_rad.get(j).or_else(|| robot.config.nominal_stance.joint_positions_rad.get(j)).copied().unwrap_or(0.0))
            .collect();
        // Spawn with the lowest point of the robot `drop_height_m` above the ground: the foot
        // spheres' bottoms are not the foot frames once the shins tilt, and in a lying posture
        // knees or the body are lowest, so measure all colliders on a scratch copy of the robot.
        // (In the nominal stance the feet are lowest, so this is the lowest foot point, as
        // before the start posture existed; a zero drop height adds exactly nothing.)
        let rot = Rotation::from_rotation_z(course.start.yaw_rad);
        let mut scratch = PhysicsWorld::new();
        let lowest = RobotPhysics::build(&mut scratch, robot, &config.shapes, Pose::from_parts(Vector::ZERO, rot), &q0)?.lowest_z(&scratch);
        let base = Pose::from_parts(Vector::new(x, y, ground - lowest + start.drop_height_m), rot);
        let robot_physics = RobotPhysics::build(&mut w, robot, &config.shapes, base, &q0)?;
        let mut actuators = Vec::new();
        for j in &robot.config.bus_joint_order {
            let a = robot.config.actuators.get(j).ok_or_else(|| SimBuildError::NoActuator(j.clone()))?;
            let t = robot.config.actuator_types.get(&a.actuator_type).ok_or_else(|| SimBuildError::NoActuator(j.clone()))?;
            actuators.push(Actuator::new(t, &config.actuators));
        }
        // The simulator's motors report at the joint side, as the Mini Cheetah firmware does.
        let motors: Vec<SimMotor> = WireMap::from_robot(&robot.config, WireSide::Joint)?.into_iter().map(SimMotor::new).collect();
        let faults = BusFaults::new(&config.bus_faults, config.seed, motors.iter().map(|m| (m.wire.bus, u32::from(m.wire.can_id))));
        {
            let mb = robot_physics.multibody_mut(&mut w);
            for (j, a) in robot_physics.joints.iter().zip(&actuators) {
                mb.damping_mut()[j.dof] = a.viscous_nm_s_per_rad;
                mb.armature_mut()[j.dof] = a.reflected_inertia_kg_m2;
            }
        }
        let n = actuators.len();
        let lidar = config.lidar.enabled.then(|| Lidar::new(&config.lidar, config.control_period_ns));
        let mut sim = Sim {
            config: config.clone(),
            world: w,
            robot: robot_physics,
            actuators,
            bus: MotorBus::new(motors, config.actuators.reply_can_id, config.actuators.command_timeout_periods),
            faults,
            arrived: Vec::with_capacity(shared_types::MAX_CAN_FRAMES),
            imu: ImuModel::new(&config.imu),
            lidar,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            steps: 0,
            up_since_ns: None,
            fall_armed: false,
            fallen: false,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            tau: vec![0.0; n],
            measured: vec![Measured { position_rad: 0.0, velocity_rad_s: 0.0, torque_nm: 0.0 }; n],
            push_force: Vector::ZERO,
            push_remaining_ns: 0,
            push_applied: false,
        };
        // Contacts for the first step's ground truth.
        sim.world.integration_parameters.dt = 0.0;
        sim.world.step();
        sim.world.integration_parameters.dt = sim.config.physics_step_s();
        Ok(sim)
    }

    /// Simulated time, ns since the start.
    pub fn time_ns(&self) -> u64 {
        self.steps * self.config.control_period_ns
    }

    /// Bus counters.
    pub fn bus_stats(&self) -> BusStats {
        self.bus.stats
    }

    /// What the bus fault injection did.
    pub fn bus_fault_stats(&self) -> BusFaultStats {
        self.faults.stats
    }

    /// The course's surface under world (x, y), from 100 m up: its height, m, and upward unit
    /// normal, world; `None` over the void. For tests and tools that place footholds on the
    /// true terrain (a planner sees the terrain only through perception).
    pub fn terrain_at(&self, x: f64, y: f64) -> Option<(f64, [f64; 3])> {
        world::terrain_surface(&self.world, x, y, 100.0).map(|(h, n)| (h, [n.x, n.y, n.z]))
    }

    /// The robot's parts other than its feet touching the terrain now (ground truth, the same
    /// test as `GroundTruth::body_contact`, which is any of them): for tests that must tell a
    /// shin on a step's edge from the body on the ground.
    pub fn touching_parts(&self) -> TouchingParts {
        self.parts_within(world::TOUCH_DISTANCE_M)
    }

    /// The parts other than the feet with a contact point at most `distance_m` from the
    /// terrain (rapier's speculative points reach out to its prediction distance): for tests
    /// that check what counts as a touch.
    pub fn parts_within(&self, distance_m: f64) -> TouchingParts {
        let mut t = TouchingParts::default();
        for &(c, part) in &self.robot.parts {
            if matches!(part, Part::Foot(_)) || !RobotPhysics::terrain_within(&self.world, c, distance_m) {
                continue;
            }
            match part {
                Part::Body => t.body = true,
                Part::Thigh(k) => t.thighs |= 1 << k,
                Part::Shin(k) => t.shins |= 1 << k,
                Part::Foot(_) => {}
            }
        }
        t
    }

    /// The config the simulator runs with.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Joint positions and velocities now, bus order.
    pub fn joint_state(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.q.len();
        let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
        self.robot.joint_state(&self.world, &mut q, &mut qd);
        (q, qd)
    }

    /// The motor torques of the last physics step, bus order (what current sensing reports).
    pub fn motor_torques(&self) -> &[f64] {
        &self.tau
    }

    /// Pushes the base: a constant force `force_world_n` (world frame, N) at the base body's
    /// centre of mass for `duration_s` of simulated time, starting with the next [`Sim::step`]
    /// and acting over every physics step it spans (a push from a stick or a pulled rope; no
    /// torque about the centre of mass). The duration is taken to the nanosecond; a last,
    /// partial physics step gets the force scaled by the fraction of the step it covers, so the
    /// impulse is `force * duration` exactly. A push replaces one still in progress; a zero
    /// duration cancels it.
    ///
    /// The force is a rapier user force on the base link, which the multibody's dynamics
    /// include; while a push acts (and on the step after it), the simulator owns the base
    /// body's user force and clears it each physics step.
    ///
    /// Errors: a non-finite force component, or a negative or non-finite duration; the push in
    /// progress (if any) is then left as it was.
    pub fn push_base(&mut self, force_world_n: [f64; 3], duration_s: f64) -> Result<(), PushError> {
        if !force_world_n.iter().all(|f| f.is_finite()) {
            return Err(PushError::NonFiniteForce(force_world_n));
        }
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(PushError::BadDuration(duration_s));
        }
        self.push_force = Vector::from_array(force_world_n);
        // Saturates at u64::MAX ns (585 years) for absurdly long pushes.
        self.push_remaining_ns = (duration_s * 1e9).round() as u64;
        Ok(())
    }

    /// Sets the base's push force for the next physics step and counts its time down.
    fn apply_push(&mut self) {
        if self.push_remaining_ns == 0 && !self.push_applied {
            return;
        }
        let step_ns = self.config.control_period_ns / u64::from(self.config.physics.steps_per_control_period);
        let on = self.push_remaining_ns.min(step_ns);
        self.push_remaining_ns -= on;
        let force = if on == step_ns { self.push_force } else { self.push_force * (on as f64 / step_ns as f64) };
        let rb = &mut self.world.bodies[self.robot.bodies[0]];
        rb.reset_forces(true);
        rb.add_force(force, true);
        self.push_applied = on > 0;
    }

    /// Advances one control period with this period's bus `frames`; fills `out`.
    pub fn step(&mut self, frames: &[CanFrame], out: &mut SimOutput) {
        self.robot.joint_state(&self.world, &mut self.q, &mut self.qd);
        for (i, a) in self.actuators.iter().enumerate() {
            self.measured[i] = Measured { position_rad: a.encoder(self.q[i]), velocity_rad_s: self.qd[i], torque_nm: self.tau[i] };
        }
        out.replies.clear();
        self.arrived.clear();
        self.arrived.extend_from_slice(frames);
        let faulted = self.config.bus_faults.active_at(self.time_ns() as f64 * 1e-9);
        if faulted {
            self.faults.apply(Direction::Command, &mut self.arrived);
        }
        self.bus.deliver(&self.arrived, &self.measured, &mut out.replies);
        if faulted {
            self.faults.apply(Direction::Reply, &mut out.replies);
        }
        for _ in 0..self.config.physics.steps_per_control_period {
            self.robot.joint_state(&self.world, &mut self.q, &mut self.qd);
            for (i, (a, m)) in self.actuators.iter().zip(&self.bus.motors).enumerate() {
                self.tau[i] = a.deliverable_torque(m.torque(a.encoder(self.q[i]), self.qd[i]), self.qd[i]);
            }
            let mb = self.robot.multibody_mut(&mut self.world);
            for (j, (a, qd)) in self.robot.joints.iter().zip(self.actuators.iter().zip(&self.qd)) {
                mb.frictions_mut()[j.dof] = a.dry_friction_nm(*qd);
            }
            self.robot.apply_joint_torques(&mut self.world, &self.tau);
            self.apply_push();
            self.world.step();
        }
        self.steps += 1;
        self.fill_ground_truth(&mut out.ground_truth);
        self.fill_imu(&mut out.imu);
        out.cloud_ready = match &mut self.lidar {
            Some(l) => l.step(&self.world, &self.robot, &mut self.rng, self.steps, &mut out.cloud),
            None => false,
        };
    }

    fn fill_ground_truth(&mut self, gt: &mut GroundTruth) {
        let base_h = self.robot.bodies[0];
        let rb = &self.world.bodies[base_h];
        let pose = *rb.position();
        gt.sim_time_ns = self.time_ns();
        gt.world_pose_base = sample_pose(&pose);
        gt.base_linear_velocity_world_m_s = rb.velocity_at_point(pose.translation).to_array();
        gt.base_angular_velocity_world_rad_s = rb.angvel().to_array();
        let n = self.q.len();
        gt.joint_len = n as u32;
        self.robot.joint_state(&self.world, &mut self.q, &mut self.qd);
        gt.q_rad = [0.0; shared_types::MAX_JOINTS];
        gt.qd_rad_s = [0.0; shared_types::MAX_JOINTS];
        gt.q_rad[..n].copy_from_slice(&self.q);
        gt.qd_rad_s[..n].copy_from_slice(&self.qd);
        gt.foot_pos_world_m = [[0.0; 3]; shared_types::LEGS];
        gt.foot_force_world_n = [[0.0; 3]; shared_types::LEGS];
        let mut body_contact = false;
        let mut thigh_or_body = false;
        for &(c, part) in &self.robot.parts {
            match part {
                Part::Foot(k) => {
                    gt.foot_pos_world_m[k] = self.robot.foot_position(&self.world, k).to_array();
                    gt.foot_force_world_n[k] = RobotPhysics::contact_force(&self.world, c).to_array();
                }
                other => {
                    if RobotPhysics::touches_terrain(&self.world, c) {
                        body_contact = true;
                        thigh_or_body |= matches!(other, Part::Body | Part::Thigh(_));
                    }
                }
            }
        }
        gt.body_contact = u8::from(body_contact);
        let p = pose.translation;
        let height = world::terrain_height(&self.world, p.x, p.y, p.z).map_or(f64::INFINITY, |h| p.z - h);
        let up = pose.rotation * Vector::Z;
        let tilt = up.z.clamp(-1.0, 1.0).acos();
        let f = &self.config.fall;
        let down = thigh_or_body || height < f.min_base_height_m || tilt > f.max_tilt_rad;
        let now_ns = self.time_ns();
        self.up_since_ns = if down { None } else { Some(self.up_since_ns.unwrap_or(now_ns)) };
        self.fall_armed |= self.up_since_ns.is_some_and(|t| (now_ns - t) as f64 * 1e-9 >= f.arm_after_s);
        self.fallen |= self.fall_armed && down;
        gt.fallen = u8::from(self.fallen);
    }

    fn fill_imu(&mut self, imu: &mut Imu) {
        let rb = &self.world.bodies[self.robot.bodies[0]];
        let pose = *rb.position();
        let r = self.imu.read(
            &mut self.rng,
            self.config.control_period_ns as f64 * 1e-9,
            pose.rotation,
            rb.angvel(),
            rb.velocity_at_point(pose.translation),
            self.world.gravity,
        );
        let q = r.orientation;
        imu.orientation_world_xyzw = [q.x, q.y, q.z, q.w];
        imu.angular_velocity_imu_rad_s = r.angular_velocity.to_array();
        imu.linear_acceleration_imu_m_s2 = r.specific_force.to_array();
    }
}
