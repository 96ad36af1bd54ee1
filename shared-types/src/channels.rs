//! The channel registry: the single source of truth for channel names, types, rates, deadlines
//! and queue depths. No channel name is spelled anywhere else; processes take a [`Channel`]
//! constant from here, and the README's channel table is generated from [`ALL`].

use core::marker::PhantomData;

use crate::types::*;
use crate::Sample;

/// Everything a process needs to know about one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelSpec {
    /// iceoryx2 service name (the deployment's prefix keeps deployments apart).
    pub name: &'static str,
    /// iceoryx2 type name of the payload.
    pub type_name: &'static str,
    /// Nominal rate, Hz; 0 for channels written on change.
    pub rate_hz: f64,
    /// Default deadline between two samples, ns; 0 for none. Launch files may tighten it.
    pub deadline_ns: u64,
    /// Samples a late subscriber receives on connecting (1 where a late joiner needs the last
    /// value: plans, maps, modes).
    pub history: usize,
    /// Samples a subscriber may queue before the oldest is overwritten.
    pub buffer: usize,
    /// Who writes it and what it carries.
    pub description: &'static str,
}

/// A channel carrying samples of type `T`: the typed handle processes open.
#[derive(Debug)]
pub struct Channel<T> {
    /// The channel's registry entry.
    pub spec: ChannelSpec,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Clone for Channel<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Channel<T> {}

impl<T: Sample> Channel<T> {
    const fn new(name: &'static str, rate_hz: f64, deadline_ns: u64, history: usize, buffer: usize, description: &'static str) -> Self {
        Self {
            spec: ChannelSpec { name, type_name: T::TYPE_NAME, rate_hz, deadline_ns, history, buffer, description },
            _payload: PhantomData,
        }
    }
}

const MS: u64 = 1_000_000;

/// Measured joint state from the motor driver, 1 kHz.
pub const JOINT_STATE: Channel<JointState> = Channel::new("driver/joint_state", 1000.0, 2 * MS, 0, 256, "motor-driver: q, qd, current-sensed tau, per-joint health");
/// IMU passed through by the motor driver, 1 kHz.
pub const IMU: Channel<Imu> = Channel::new("driver/imu", 1000.0, 2 * MS, 0, 256, "motor-driver (from robot or sim): orientation, rates, specific force");
/// Joint commands from the controller, 1 kHz.
pub const JOINT_COMMAND: Channel<JointCommand> = Channel::new("controller/joint_command", 1000.0, 2 * MS, 0, 256, "controller: impedance set points and feed-forward torques");
/// Controller status, 1 kHz.
pub const CONTROLLER_STATUS: Channel<ControllerStatus> = Channel::new("controller/status", 1000.0, 2 * MS, 0, 256, "controller: DCM, CoM, VRP, contacts, step adjustments, tick timing, the inputs each tick applied");
/// State estimate, 1 kHz.
pub const ESTIMATOR_STATE: Channel<EstimatorState> = Channel::new("controller/estimator_state", 1000.0, 2 * MS, 0, 256, "controller: base pose and twist, feet, contacts");
/// CAN frames to the motors.
pub const CAN_TX: Channel<CanFrameBatch> = Channel::new("bus/can_tx", 1000.0, 2 * MS, 0, 256, "motor-driver (sim backend): command frames for the simulated motors");
/// CAN frames from the motors.
pub const CAN_RX: Channel<CanFrameBatch> = Channel::new("bus/can_rx", 1000.0, 2 * MS, 0, 256, "sim: reply frames of the simulated motors");
/// EtherCAT process data to the slaves.
pub const ETHERCAT_TX: Channel<EthercatPdoBatch> = Channel::new("bus/ethercat_tx", 1000.0, 2 * MS, 0, 256, "motor-driver (sim backend): output process data");
/// EtherCAT process data from the slaves.
pub const ETHERCAT_RX: Channel<EthercatPdoBatch> = Channel::new("bus/ethercat_rx", 1000.0, 2 * MS, 0, 256, "sim: input process data");
/// Simulated IMU at the sensor, before the driver.
pub const SIM_IMU: Channel<Imu> = Channel::new("sim/imu", 1000.0, 2 * MS, 0, 256, "sim: IMU with noise and bias, as the hardware IMU would give it");
/// Ground truth, for tests and evaluation only.
pub const GROUND_TRUTH: Channel<GroundTruth> = Channel::new("sim/ground_truth", 1000.0, 0, 1, 256, "sim: true base pose, joints, foot forces (never read by the controller)");
/// LIDAR sweeps.
pub const POINT_CLOUD: Channel<PointCloud> = Channel::new("sensors/point_cloud", 1.0, 0, 1, 4, "sim or LIDAR driver: one 3D sweep per sample, sensor frame, with pose");
/// Planar regions.
pub const PLANAR_REGIONS: Channel<PlanarRegions> = Channel::new("perception/planar_regions", 1.0, 0, 1, 4, "perception: planes, concave hulls, convex polygons");
/// Height map.
pub const HEIGHT_MAP: Channel<HeightMap> = Channel::new("perception/height_map", 2.0, 0, 1, 4, "perception: height grid with foothold scores");
/// Perception status.
pub const PERCEPTION_STATUS: Channel<PerceptionStatus> = Channel::new("perception/status", 1.0, 0, 1, 16, "perception: sweeps integrated and rejected, rate, per-stage latency, the registration's map offset, why a sweep was rejected");
/// Footstep plans.
pub const FOOTSTEP_PLAN: Channel<FootstepPlan> = Channel::new("planner/footstep_plan", 0.0, 0, 1, 16, "planner (xgait or astar): timed footsteps");
/// Velocity commands.
pub const VELOCITY_COMMAND: Channel<VelocityCommand> = Channel::new("operator/velocity", 0.0, 0, 1, 16, "operator: body-frame velocity and gait for X-Gait streaming");
/// Goals for A*.
pub const GOAL_POSE: Channel<GoalPose> = Channel::new("operator/goal", 0.0, 0, 1, 16, "operator: goal pose, speed and gait for the A* planner");
/// Operator mode requests.
pub const OPERATOR_MODE: Channel<OperatorMode> = Channel::new("operator/mode", 0.0, 0, 1, 16, "operator: damp, stand-up, stand, walk, sit-down");
/// Supervisor health, 10 Hz and at once on every deadline miss.
pub const SUPERVISOR_HEALTH: Channel<SupervisorHealth> = Channel::new("supervisor/health", 10.0, 0, 1, 64, "supervisor: processes and channels, deadline misses, e-stop");
/// E-stop, written on change and repeated at 10 Hz.
pub const ESTOP: Channel<EStop> = Channel::new("supervisor/estop", 10.0, 0, 1, 16, "supervisor: e-stop the motor-driver obeys");
/// Requests to the supervisor.
pub const SUPERVISOR_REQUEST: Channel<SupervisorRequest> = Channel::new("supervisor/request", 0.0, 0, 0, 16, "cairn CLI or tests: start, stop, swap a process; re-arm");
/// Replies from the supervisor.
pub const SUPERVISOR_REPLY: Channel<SupervisorReply> = Channel::new("supervisor/reply", 0.0, 0, 0, 16, "supervisor: the outcome of each request");
/// Recorder statistics, 1 Hz.
pub const RECORDER_STATS: Channel<RecorderStats> = Channel::new("recorder/stats", 1.0, 0, 1, 16, "recorder: received, written, dropped per channel");
/// Synthetic 1 kHz pulse (runtime tests).
pub const PULSE_FAST: Channel<Pulse> = Channel::new("test/pulse_fast", 1000.0, 2 * MS, 0, 256, "cairn-pulse: synthetic 1 kHz channel for runtime tests");
/// Synthetic 100 Hz pulse (runtime tests).
pub const PULSE_MEDIUM: Channel<Pulse> = Channel::new("test/pulse_medium", 100.0, 20 * MS, 0, 256, "cairn-pulse: synthetic 100 Hz channel for runtime tests");
/// Synthetic 10 Hz pulse (runtime tests).
pub const PULSE_SLOW: Channel<Pulse> = Channel::new("test/pulse_slow", 10.0, 200 * MS, 0, 256, "cairn-pulse: synthetic 10 Hz channel for runtime tests");
/// IPC benchmark, ping direction.
pub const BENCH_PING: Channel<JointState> = Channel::new("bench/ping", 0.0, 0, 0, 2, "cairn bench ipc: ping (joint-state payload; queue of 2 as iceoryx2's default, so raw and Cairn run the same QoS)");
/// IPC benchmark, pong direction.
pub const BENCH_PONG: Channel<JointState> = Channel::new("bench/pong", 0.0, 0, 0, 2, "cairn bench ipc: pong (joint-state payload)");

/// Every channel, in the order of the README table.
pub static ALL: &[&ChannelSpec] = &[
    &JOINT_STATE.spec, &IMU.spec, &JOINT_COMMAND.spec, &CONTROLLER_STATUS.spec, &ESTIMATOR_STATE.spec,
    &CAN_TX.spec, &CAN_RX.spec, &ETHERCAT_TX.spec, &ETHERCAT_RX.spec, &SIM_IMU.spec, &GROUND_TRUTH.spec,
    &POINT_CLOUD.spec, &PLANAR_REGIONS.spec, &HEIGHT_MAP.spec, &PERCEPTION_STATUS.spec,
    &FOOTSTEP_PLAN.spec, &VELOCITY_COMMAND.spec,
    &GOAL_POSE.spec, &OPERATOR_MODE.spec, &SUPERVISOR_HEALTH.spec, &ESTOP.spec, &SUPERVISOR_REQUEST.spec,
    &SUPERVISOR_REPLY.spec, &RECORDER_STATS.spec, &PULSE_FAST.spec, &PULSE_MEDIUM.spec, &PULSE_SLOW.spec,
    &BENCH_PING.spec, &BENCH_PONG.spec,
];

/// The registry entry of channel `name`.
pub fn find(name: &str) -> Option<&'static ChannelSpec> {
    ALL.iter().copied().find(|c| c.name == name)
}

/// The channel table of the README, generated from [`ALL`] (a test keeps the README in step).
pub fn markdown_table() -> String {
    let mut out = String::from("| channel | type | rate | deadline | history | written by, carrying |\n| --- | --- | --- | --- | --- | --- |\n");
    for c in ALL {
        let rate = if c.rate_hz > 0.0 { format!("{} Hz", c.rate_hz) } else { "on change".to_string() };
        let deadline = if c.deadline_ns > 0 { format!("{} ms", c.deadline_ns as f64 / 1e6) } else { "-".to_string() };
        out.push_str(&format!("| `{}` | `{}` | {} | {} | {} | {} |\n", c.name, c.type_name, rate, deadline, c.history, c.description));
    }
    out
}
