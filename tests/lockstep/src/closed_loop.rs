//! The closed loop in one process, in lockstep: the simulator ([`cairn_sim::Sim`]), the
//! motor-driver's core ([`cairn_motor_driver::core::Driver`]) and the controller
//! ([`cairn_controller::controller::Controller`]) stepped one control period at a time, exactly
//! as their processes chain them: the driver turns the last command into bus frames and the
//! last replies into the joint state, the controller computes the next command from that state
//! and the last IMU sample (one period of latency, as on the robot), the simulator advances one
//! period from the frames. Deterministic for a seed; nothing waits on a clock.
//!
//! The controller reads only what the driver and the IMU give; ground truth is for the test.
//! A loop can also count each tick's allocations ([`ClosedLoop::tick_allocations`], under the
//! counting allocator of `cairn_alloc_counter`) and record every controller input in order
//! ([`ClosedLoop::record_inputs`]) for a replay.

use std::path::PathBuf;

use cairn_bus_protocol::mit::MitSpecial;
use cairn_controller::config::ControllerConfig;
use cairn_controller::controller::{Controller, ControllerInput, ControllerOutput, PlaceOnMapError};
use cairn_motor_driver::config::DriverSetup;
use cairn_motor_driver::core::{Driver, DriverInput, DriverOutput};
use cairn_motor_driver::bus::Frames;
use cairn_robots::config::{load_robot, Robot};
use cairn_robots::model::quaternion_xyzw;
use cairn_sim::config::SimConfig;
use cairn_sim::course::Course;
use cairn_sim::sim::{Sim, SimOutput};
use cairn_alloc_counter::allocations_in;
use shared_types::{FootstepPlan, GroundTruth, Imu, JointCommand, JointState, OperatorModeKind, PlanarRegions};

/// The workspace root.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// LLAMA, as every process loads it.
pub fn llama() -> Robot {
    load_robot(&workspace().join("robots/llama/llama.toml"), None).expect("LLAMA loads")
}

/// The seed of a closed-loop test: `CAIRN_TEST_SEED` if set, else 1 (so a run can be repeated on
/// other noise draws: `CAIRN_TEST_SEED=2 cargo test ...`).
pub fn seed() -> u64 {
    std::env::var("CAIRN_TEST_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1)
}

/// Simulator settings for closed-loop tests: LIDAR off (no perception in these tests), seed
/// given.
pub fn sim_config(seed: u64) -> SimConfig {
    let mut c = SimConfig { seed, robot_config: workspace().join("robots/llama/llama.toml"), ..SimConfig::default() };
    c.lidar.enabled = false;
    c
}

/// [`sim_config`] with the simulator's LIDAR on (its default sweeps, about one a second), for
/// the loops that perceive their terrain ([`crate::perceive::LoopPerception`]).
pub fn sim_config_with_lidar(seed: u64) -> SimConfig {
    let mut c = sim_config(seed);
    c.lidar.enabled = true;
    c
}

/// The perception pipeline's shipped config (`services/perception/perception.toml`).
pub fn perception_config() -> cairn_perception::config::PerceptionConfig {
    cairn_perception::config::PerceptionConfig::load(&workspace().join("services/perception/perception.toml")).expect("perception.toml loads")
}

/// The controller's shipped config.
pub fn controller_config() -> ControllerConfig {
    ControllerConfig::load(&workspace().join("services/controller/controller.toml")).expect("controller.toml loads")
}

/// One input the controller was given, in the order it was given, or a tick's outcome.
// Ticks are nearly all of a recording: boxing them would only add an allocation each.
#[allow(clippy::large_enum_variant)]
pub enum RecordedInput {
    /// An operator mode request.
    Mode {
        /// The mode asked for.
        kind: OperatorModeKind,
        /// When.
        now_ns: u64,
    },
    /// A footstep plan, with the planar regions handed over with it.
    Plan {
        /// The plan.
        plan: Box<FootstepPlan>,
        /// Its regions, if any.
        regions: Option<Box<PlanarRegions>>,
        /// When.
        now_ns: u64,
    },
    /// A tick's measurements and the joint command the controller gave.
    Tick {
        /// The tick's time.
        now_ns: u64,
        /// The joint state from the driver.
        joint_state: JointState,
        /// The IMU sample.
        imu: Imu,
        /// The command given.
        command: JointCommand,
    },
}

/// A heap copy of `regions` (0.8 MB: never on the stack).
pub fn boxed_regions(regions: &PlanarRegions) -> Box<PlanarRegions> {
    let mut copy: Box<PlanarRegions> = bytemuck::zeroed_box();
    bytemuck::bytes_of_mut(&mut *copy).copy_from_slice(bytemuck::bytes_of(regions));
    copy
}

/// Sim, driver and controller in lockstep.
pub struct ClosedLoop {
    /// The simulator (tests may push it).
    pub sim: Sim,
    sim_out: SimOutput,
    driver: Driver,
    driver_out: DriverOutput,
    /// The controller.
    pub controller: Controller,
    /// The robot the loop simulates and controls.
    pub robot: Robot,
    /// The controller's last output.
    pub out: ControllerOutput,
    command: Option<JointCommand>,
    replies: Frames,
    period_ns: u64,
    steps: u64,
    fell: bool,
    /// Wall-clock time of every controller tick, ns (this machine, test profile).
    pub tick_ns: Vec<u64>,
    /// The planar regions plans are made on (`send_plan` hands them over), if any.
    pub regions: Option<Box<PlanarRegions>>,
    /// Allocations the controller's last tick made (non-zero only under a counting allocator).
    pub tick_allocations: usize,
    /// Every controller input since [`ClosedLoop::record_inputs`], if called.
    pub recording: Option<Vec<RecordedInput>>,
}

impl ClosedLoop {
    /// Median and p99 of the controller's tick time so far, us.
    pub fn tick_percentiles_us(&self) -> (f64, f64) {
        let mut t = self.tick_ns.clone();
        t.sort_unstable();
        let at = |q: f64| t.get(((t.len().saturating_sub(1)) as f64 * q).round() as usize).copied().unwrap_or(0) as f64 / 1e3;
        (at(0.5), at(0.99))
    }

    /// A loop on `course` with the given configs; the motors are put in motor mode.
    pub fn new(course: &Course, sim: SimConfig, controller: ControllerConfig) -> Self {
        let robot = llama();
        let setup = DriverSetup::load(&workspace().join("services/motor-driver/driver.toml")).expect("driver.toml loads");
        let driver = Driver::new(setup.params).expect("driver params");
        let period_ns = sim.control_period_ns;
        let mut sim = Sim::new(&sim, &robot, course).expect("sim builds");
        let controller = Controller::new(&robot, controller).expect("controller builds");
        let mut sim_out = SimOutput::default();
        let mut frames = Frames::default();
        driver.special_frames(MitSpecial::EnterMotorMode, &mut frames);
        sim.step(frames.as_slice(), &mut sim_out);
        let mut replies = Frames::default();
        for f in &sim_out.replies {
            replies.push(*f);
        }
        Self { sim, sim_out, driver, driver_out: DriverOutput::default(), controller, robot, out: ControllerOutput::default(), command: None, replies, period_ns, steps: 0, fell: false, tick_ns: Vec::new(), regions: None, tick_allocations: 0, recording: None }
    }

    /// Simulated time, ns (the controller's and the plans' clock).
    pub fn now_ns(&self) -> u64 {
        self.sim.time_ns()
    }

    /// Simulated time, s.
    pub fn now_s(&self) -> f64 {
        self.now_ns() as f64 * 1e-9
    }

    /// The last ground truth.
    pub fn truth(&self) -> &GroundTruth {
        &self.sim_out.ground_truth
    }

    /// The LIDAR sweep the last period completed, if it completed one (the simulator's LIDAR
    /// must be on: [`sim_config`] turns it off).
    pub fn completed_sweep(&self) -> Option<&shared_types::PointCloud> {
        self.sim_out.cloud_ready.then_some(&*self.sim_out.cloud)
    }

    /// Records every controller input from now on into [`ClosedLoop::recording`]; called
    /// before the first step, the recording replays the controller's whole life.
    pub fn record_inputs(&mut self) {
        self.recording = Some(Vec::new());
    }

    /// Asks the controller for `mode` now.
    pub fn request(&mut self, mode: OperatorModeKind) {
        let now = self.now_ns();
        self.controller.request_mode(mode, now);
        if let Some(r) = &mut self.recording {
            r.push(RecordedInput::Mode { kind: mode, now_ns: now });
        }
    }

    /// `truth` (planar regions in the simulator's frame) as a perfect perception would give
    /// them: in the controller's world frame, which drifts from the simulator's as the
    /// estimate does. Each region moves by the planar transform (yaw and translation) that
    /// takes the true base pose to the estimated one; roll and pitch come from the IMU and are
    /// not corrected. `None` before there is an estimate.
    pub fn perceived_regions(&self, truth: &PlanarRegions) -> Option<Box<PlanarRegions>> {
        use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
        let est = self.controller.estimate()?;
        let t = self.truth().world_pose_base;
        let true_yaw = quaternion_xyzw(t.orientation_xyzw).euler_angles().2;
        let est_yaw = est.base_orientation_world.euler_angles().2;
        let planar = |p: Vector3<f64>, yaw: f64| Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
        let est_from_true = planar(est.base_position_world_m, est_yaw) * planar(Vector3::from(t.position_m), true_yaw).inverse();
        let mut out = boxed_regions(truth);
        let n = (out.len as usize).min(out.regions.len());
        for r in &mut out.regions[..n] {
            let pose = Isometry3::from_parts(Translation3::from(Vector3::from(r.world_pose_region.position_m)), quaternion_xyzw(r.world_pose_region.orientation_xyzw));
            let moved = est_from_true * pose;
            let q = moved.rotation.quaternion().coords;
            r.world_pose_region = shared_types::Pose { position_m: moved.translation.vector.into(), orientation_xyzw: [q.x, q.y, q.z, q.w] };
        }
        Some(out)
    }

    /// Places the standing robot on the course's map, as a localiser would: the controller's
    /// estimate moves so that its base is over the true base and its feet at the mean terrain
    /// height under the true feet; from then on the course's frame is the controller's.
    pub fn place_on_course(&mut self) -> Result<(), PlaceOnMapError> {
        let t = *self.truth();
        let ground = t.foot_pos_world_m.iter().map(|f| self.sim.terrain_at(f[0], f[1]).map_or(0.0, |(h, _)| h)).sum::<f64>() / 4.0;
        self.controller.place_on_map([t.world_pose_base.position_m[0], t.world_pose_base.position_m[1]], ground)
    }

    /// Hands the controller a plan now, with [`ClosedLoop::regions`].
    pub fn send_plan(&mut self, plan: &FootstepPlan) {
        let now = self.now_ns();
        self.controller.set_plan(plan, self.regions.as_deref(), now).expect("plan accepted");
        if let Some(r) = &mut self.recording {
            r.push(RecordedInput::Plan { plan: Box::new(*plan), regions: self.regions.as_deref().map(boxed_regions), now_ns: now });
        }
    }

    /// One control period.
    pub fn step(&mut self) {
        let input = DriverInput { now_ns: self.now_ns(), command: self.command.as_ref(), commands_refused_upstream: 0, estop: None, rearm: false, replies: self.replies.as_slice() };
        self.driver.step(&input, &mut self.driver_out);
        let imu = self.sim_out.imu;
        let now_ns = self.now_ns();
        let mut tick_ns = 0;
        self.tick_allocations = allocations_in(|| {
            let t0 = std::time::Instant::now();
            self.controller.tick(&ControllerInput { now_ns, joint_state: &self.driver_out.state, imu: &imu }, &mut self.out);
            tick_ns = t0.elapsed().as_nanos() as u64;
        });
        self.tick_ns.push(tick_ns);
        self.command = Some(self.out.command);
        if let Some(r) = &mut self.recording {
            r.push(RecordedInput::Tick { now_ns, joint_state: self.driver_out.state, imu, command: self.out.command });
        }
        self.sim.step(self.driver_out.frames.as_slice(), &mut self.sim_out);
        self.replies.clear();
        for f in &self.sim_out.replies {
            self.replies.push(*f);
        }
        self.steps += 1;
        self.fell |= self.down_now();
    }

    /// The robot is down now (ground truth): base less than 0.3 m over the terrain under it,
    /// tilted more than 0.6 rad, or a part other than a foot touching the terrain.
    pub fn down_now(&self) -> bool {
        let t = self.truth();
        let [x, y, _] = t.world_pose_base.position_m;
        let [qx, qy, _, _] = t.world_pose_base.orientation_xyzw;
        // The base z axis's world z component: 1 - 2 (x^2 + y^2) for a unit quaternion.
        let up_z = 1.0 - 2.0 * (qx * qx + qy * qy);
        let ground_m = self.sim.terrain_at(x, y).map_or(0.0, |(h, _)| h);
        t.world_pose_base.position_m[2] - ground_m < 0.3 || up_z < 0.6f64.cos() || t.body_contact != 0
    }

    /// Starts watching for a fall (the simulator's own flag latches through stand-up).
    pub fn watch_for_fall(&mut self) {
        self.fell = false;
    }

    /// Whether the robot was down at any period since [`ClosedLoop::watch_for_fall`].
    pub fn fell(&self) -> bool {
        self.fell
    }

    /// Runs for `seconds` of simulated time, calling `each` after every period.
    pub fn run_for(&mut self, seconds: f64, mut each: impl FnMut(&mut Self)) {
        let n = (seconds * 1e9 / self.period_ns as f64).round() as u64;
        for _ in 0..n {
            self.step();
            each(self);
        }
    }
}
