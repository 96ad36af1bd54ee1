//! The simulator's TOML config (`services/sim/sim.toml` mirrors [`SimConfig::default`]).
//!
//! Owns the schema and its validation; every key has its unit in its name and its default, with
//! where the number comes from, beside its definition. It does not own the robot's parameters
//! (those are the robot TOML's, read through `cairn-robots`) nor the terrain (courses).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cairn_runtime::config::{ConfigValueError, ValidateConfig};
use serde::Deserialize;

/// The robot config used when none is given: LLAMA, beside its URDF in `robots/llama`.
pub fn default_robot_config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml")
}

/// The directory of the six named courses.
pub fn courses_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("courses")
}

/// Everything the simulator can be told.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Robot TOML (beside its URDF); a relative path is taken from the config file's directory.
    /// Default: `robots/llama/llama.toml` of this workspace.
    pub robot_config: PathBuf,
    /// Control period, ns: one `Sim::step` advances this much. Default 1 ms (the controller's
    /// 1 kHz, DESIGN.md section 1).
    pub control_period_ns: u64,
    /// Seed of every random number (noise, randomised courses). Default 1.
    pub seed: u64,
    /// Physics engine settings.
    pub physics: PhysicsConfig,
    /// Collision shapes of the robot where its description gives none (see
    /// [`crate::robot_shapes`]), and its friction.
    pub shapes: ShapesConfig,
    /// Actuator model settings that the robot TOML does not carry.
    pub actuators: ActuatorSimConfig,
    /// Frames dropped or corrupted at random on the bus (fault injection). Default none.
    pub bus_faults: BusFaultsConfig,
    /// Clock mode.
    pub clock: ClockConfig,
    /// IMU model.
    pub imu: ImuConfig,
    /// LIDAR model.
    pub lidar: LidarConfig,
    /// Fall detector.
    pub fall: FallConfig,
    /// Starting posture and height of the robot.
    pub start: StartConfig,
    /// Real-time setup of the process (memory locking, scheduling, affinity): the simulator
    /// stands in for the robot's motors, whose replies the driver waits for each period.
    /// Default none.
    pub realtime: cairn_runtime::rt::RealtimeConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            robot_config: default_robot_config(),
            control_period_ns: 1_000_000,
            seed: 1,
            physics: PhysicsConfig::default(),
            shapes: ShapesConfig::default(),
            actuators: ActuatorSimConfig::default(),
            bus_faults: BusFaultsConfig::default(),
            clock: ClockConfig::default(),
            imu: ImuConfig::default(),
            lidar: LidarConfig::default(),
            fall: FallConfig::default(),
            start: StartConfig::default(),
            realtime: cairn_runtime::rt::RealtimeConfig::default(),
        }
    }
}

/// rapier3d settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Physics steps per control period. Default 1 (a 1 ms step; a 0.5 ms step measured no
    /// better on the acceptance tests at twice the cost; see the README).
    pub steps_per_control_period: u32,
    /// Solver substeps per physics step (rapier's `num_solver_iterations`). Default 2: with 2
    /// the standing robot keeps 0.066 mm penetration, 0.02 % force error and 0.018 mm slip
    /// (4 gave 0.065 mm, 0.015 %, 0.011 mm) at twice the speed; see the README.
    pub substeps: u32,
    /// Contact softness natural frequency, Hz. Default 240: measured 0.08 mm steady
    /// penetration under the 72 kg robot, where rapier's 60 Hz default gave 1.3 mm.
    pub contact_natural_frequency_hz: f64,
    /// Contact softness damping ratio. Default 10 (rapier's default).
    pub contact_damping_ratio: f64,
    /// Gravity along world -z, m/s^2. Default 9.81 (the robot model's).
    pub gravity_m_s2: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self { steps_per_control_period: 1, substeps: 2, contact_natural_frequency_hz: 240.0, contact_damping_ratio: 10.0, gravity_m_s2: 9.81 }
    }
}

/// Collision shapes: spheres at the feet, capsules along shins and thighs, a box for the body.
/// The body and foot values are defaults: a robot whose TOML `[collision]` or URDF
/// `<collision>` gives its body shapes or foot spheres uses those ([`crate::robot_shapes`]);
/// LLAMA's gives none, so these are LLAMA's.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ShapesConfig {
    /// Foot sphere radius, m, for a robot that gives none; the sphere's lowest point is the
    /// foot frame. Default 0.025 (a rubber point foot).
    pub foot_radius_m: f64,
    /// Shin capsule radius, m. Default 0.03.
    pub shin_radius_m: f64,
    /// Thigh capsule radius, m. Default 0.045.
    pub thigh_radius_m: f64,
    /// Body box size (x, y, z), m, centred on the base frame, for a robot that gives no body
    /// shapes. Default 1.2 x 0.3 x 0.2 (LLAMA's): it spans the hip roll axes at x +-0.52 m
    /// and stays inside the hips at y +-0.175 m.
    pub body_size_m: [f64; 3],
    /// Friction coefficient of the robot's shapes (combined with the surface's by taking the
    /// smaller, so a surface's friction governs). Default 1.0.
    pub robot_friction: f64,
}

impl Default for ShapesConfig {
    fn default() -> Self {
        Self { foot_radius_m: 0.025, shin_radius_m: 0.03, thigh_radius_m: 0.045, body_size_m: [1.2, 0.3, 0.2], robot_friction: 1.0 }
    }
}

/// Actuator model settings beside the robot TOML's (torque, speed, friction, inertia, ranges).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSimConfig {
    /// Joint speed, as a fraction of the speed limit, up to which full torque is available
    /// when motoring; above it the available torque falls linearly to zero at the speed limit
    /// (a DC motor's torque-speed line with a current limit). Default 0.5 (assumed).
    pub torque_speed_corner_fraction: f64,
    /// Below this joint speed the breakaway (stiction) level bounds friction; above it the
    /// Coulomb level. rad/s. Default 0.01.
    pub stiction_speed_rad_s: f64,
    /// Encoder counts per motor revolution. Default 16384 (a 14-bit magnetic encoder, as on
    /// the Mini Cheetah actuator).
    pub encoder_counts_per_rev: u32,
    /// CAN id on which the motors reply (their data's first byte names the motor). Default 0,
    /// the reference firmware's master id.
    pub reply_can_id: u32,
    /// The motors' own CAN timeout, control periods: a motor in motor mode that receives no
    /// command frame for this many consecutive periods goes limp (kp, kd and feed-forward
    /// zero), as the firmware does; 0 disables it. Default 50 (50 ms at 1 kHz): longer than
    /// the motor-driver's `command_timeout_periods` (20 in the demo), so the driver damps first
    /// when its controller stops, and the motors go limp only when the driver falls silent.
    pub command_timeout_periods: u32,
}

impl Default for ActuatorSimConfig {
    fn default() -> Self {
        Self { torque_speed_corner_fraction: 0.5, stiction_speed_rad_s: 0.01, encoder_counts_per_rev: 16384, reply_can_id: 0, command_timeout_periods: 50 }
    }
}

/// Bus fault injection ([`crate::bus_faults`]): every frame, command or reply, is dropped with
/// `drop_rate` and otherwise corrupted with `corrupt_rate`, independently, from the seed.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BusFaultsConfig {
    /// Probability that a frame does not arrive, in [0, 1]. Default 0.
    pub drop_rate: f64,
    /// Probability that a frame that arrives is corrupted into one its receiver refuses, in
    /// [0, 1]. Default 0.
    pub corrupt_rate: f64,
    /// Simulated time from which frames are faulted, s (a fault that comes while the robot
    /// walks; before it the bus is clean). Default 0: from the start.
    pub start_s: f64,
    /// Simulated time at which the bus is clean again, s; 0 (the default): never.
    pub stop_s: f64,
}

impl BusFaultsConfig {
    /// Whether frames are faulted at simulated time `t_s`.
    pub fn active_at(&self, t_s: f64) -> bool {
        t_s >= self.start_s && (self.stop_s <= 0.0 || t_s < self.stop_s)
    }
}

impl Default for BusFaultsConfig {
    fn default() -> Self {
        Self { drop_rate: 0.0, corrupt_rate: 0.0, start_s: 0.0, stop_s: 0.0 }
    }
}

/// How simulated time relates to the wall clock.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// Advance one control period when that period's command arrives (or the timeout passes).
    #[default]
    Lockstep,
    /// Advance on the wall clock at the control rate; late commands are late.
    Realtime,
}

/// The shell's clock.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ClockConfig {
    /// `lockstep` or `realtime`. Default `lockstep` (tests and benchmarks).
    pub mode: ClockMode,
    /// Lockstep: how long to wait for a period's command before stepping without one (counted
    /// as a missed command), ms. Default 100.
    pub lockstep_timeout_ms: u64,
    /// Stop after this many control periods; 0 runs until SIGTERM. Default 0.
    pub max_steps: u64,
    /// Lockstep: simulated time may run at most this many times faster than the wall clock;
    /// 0 for no limit. Default 0. A deployment whose asynchronous processes (recorder,
    /// perception, planner) must keep up with the 1 kHz loop sets it: the loop itself runs
    /// faster than real time, and what cannot keep up loses samples. Simulated time, and so
    /// the physics and the control, are the same at any factor.
    pub max_real_time_factor: f64,
    /// Realtime: the most periods a late tick steps to catch up with the wall clock. The
    /// simulated robot's physics does not wait for a descheduled simulator, so the periods a
    /// late tick missed are stepped first, without new commands (the motors hold their last,
    /// as they do when commands are late); a stall longer than this lets simulated time fall
    /// behind the wall clock by the rest, counted as lost periods, instead of a burst that
    /// would make the simulator later still. Default 50.
    pub max_catch_up_periods: u64,
}

impl Default for ClockConfig {
    fn default() -> Self {
        Self { mode: ClockMode::Lockstep, lockstep_timeout_ms: 100, max_steps: 0, max_real_time_factor: 0.0, max_catch_up_periods: 50 }
    }
}

/// IMU noise model (white noise plus a bias random walk per axis), at the base frame.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// Gyro white noise, rad/s per sample. Default 0.002 (MEMS tactical-grade class at 1 kHz).
    pub gyro_noise_rad_s: f64,
    /// Gyro bias random walk, rad/s per sqrt(s). Default 1e-4.
    pub gyro_bias_walk_rad_s_sqrt_s: f64,
    /// Accelerometer white noise, m/s^2 per sample. Default 0.02.
    pub accel_noise_m_s2: f64,
    /// Accelerometer bias random walk, m/s^2 per sqrt(s). Default 1e-3.
    pub accel_bias_walk_m_s2_sqrt_s: f64,
    /// Orientation white noise (small rotation angle per axis), rad. Default 1e-3.
    pub orientation_noise_rad: f64,
    /// Gyro full scale per axis, rad/s; readings saturate there as a real gyro's do. Default
    /// 34.9 (2000 deg/s, the usual MEMS range).
    pub gyro_range_rad_s: f64,
    /// Accelerometer full scale per axis, m/s^2; readings saturate there (a foot or body impact
    /// in a rigid simulation reaches far more). Default 156.9 (16 g, the usual MEMS range).
    pub accel_range_m_s2: f64,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: 0.002,
            gyro_bias_walk_rad_s_sqrt_s: 1e-4,
            accel_noise_m_s2: 0.02,
            accel_bias_walk_m_s2_sqrt_s: 1e-3,
            orientation_noise_rad: 1e-3,
            gyro_range_rad_s: 34.9,
            accel_range_m_s2: 156.9,
        }
    }
}

/// A Hokuyo UTM-30LX-EW class scanner on a spinning mount.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// Simulate the LIDAR at all. Default true.
    pub enabled: bool,
    /// Field of view of one scan line, deg. Default 270 (UTM-30LX-EW).
    pub fov_deg: f64,
    /// Angle between beams, deg. Default 0.25 (UTM-30LX-EW).
    pub step_deg: f64,
    /// Scan lines per second. Default 40 (UTM-30LX-EW).
    pub scans_per_s: f64,
    /// Shortest and longest range, m. Default 0.1 and 30 (UTM-30LX-EW).
    pub range_min_m: f64,
    /// Longest range, m.
    pub range_max_m: f64,
    /// Range noise standard deviation, m. Default 0.01: three sigma is the +-30 mm of the data
    /// sheet.
    pub range_noise_std_m: f64,
    /// Two halves of a beam footprint further apart in range than this give a mixed
    /// ("flying") return between them, m. Default 0.05.
    pub mixed_pixel_gap_m: f64,
    /// Beam divergence, deg: the footprint is sampled at +-half of it. Default 0.25.
    pub beam_divergence_deg: f64,
    /// Mount rotation speed, rev/s; one half turn of a 270 deg scanner covers the sphere and
    /// makes one published sweep. Default 0.5048, about a sweep per second (the POINT_CLOUD
    /// rate) but not exactly: a real spindle is not phase-locked to its scanner. At 0.5 every
    /// sweep's 40 lines fall in the same 40 planes, 4.5 deg apart, and a robot standing still
    /// never sees between them (6 cm on the ground under a sensor 0.8 m up); at 0.5048 each
    /// sweep turns 1.74 deg past the half turn, 0.38 of the line spacing (the golden ratio's
    /// part), so successive sweeps fall between the earlier ones.
    pub mount_rev_per_s: f64,
    /// Mount pose on the base: position (m) and roll-pitch-yaw (rad). The mount spins about its
    /// own z axis; the scan plane contains that axis. Default 0.7 m ahead (clear of the body's
    /// front face at 0.6 m, so the ground ahead and below is in view), 0.2 m up, the spin axis
    /// pitched to point forward (pi/2) as a Multisense-style spinning head.
    pub mount_xyz_m: [f64; 3],
    /// Mount orientation, roll-pitch-yaw, rad (see `mount_xyz_m`).
    pub mount_rpy_rad: [f64; 3],
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            fov_deg: 270.0,
            step_deg: 0.25,
            scans_per_s: 40.0,
            range_min_m: 0.1,
            range_max_m: 30.0,
            range_noise_std_m: 0.01,
            mixed_pixel_gap_m: 0.05,
            beam_divergence_deg: 0.25,
            mount_rev_per_s: 0.5048,
            mount_xyz_m: [0.7, 0.0, 0.2],
            mount_rpy_rad: [0.0, std::f64::consts::FRAC_PI_2, 0.0],
        }
    }
}

impl LidarConfig {
    /// Checks every key (named `lidar.<key>`); [`SimConfig`]'s validation runs this, and so
    /// does a static scan ([`crate::scan`]), which takes a `LidarConfig` on its own.
    pub fn validate(&self) -> Result<(), ConfigValueError> {
        let l = self;
        positive("lidar.fov_deg", l.fov_deg)?;
        positive("lidar.step_deg", l.step_deg)?;
        positive("lidar.scans_per_s", l.scans_per_s)?;
        positive("lidar.range_min_m", l.range_min_m)?;
        if l.range_max_m.partial_cmp(&l.range_min_m) != Some(std::cmp::Ordering::Greater) {
            return Err(ConfigValueError::new("lidar.range_max_m", "must exceed range_min_m"));
        }
        non_negative("lidar.range_noise_std_m", l.range_noise_std_m)?;
        positive("lidar.mixed_pixel_gap_m", l.mixed_pixel_gap_m)?;
        non_negative("lidar.beam_divergence_deg", l.beam_divergence_deg)?;
        positive("lidar.mount_rev_per_s", l.mount_rev_per_s)?;
        if l.fov_deg > 360.0 || (l.fov_deg / l.step_deg) as usize + 1 > 4096 {
            return Err(ConfigValueError::new("lidar.step_deg", "at most 4096 beams in at most 360 deg"));
        }
        Ok(())
    }
}

/// Fall detector bounds.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FallConfig {
    /// The base below this height above the terrain under it is a fall, m. Default 0.25
    /// (under half the nominal 0.59 m).
    pub min_base_height_m: f64,
    /// Tilt of the base z axis from vertical beyond this is a fall, rad. Default 0.8 (46 deg).
    pub max_tilt_rad: f64,
    /// The detector arms once the robot has stood (no fall condition) this long without a
    /// break, s. Default 0: armed from the first period the robot stands, so a robot that
    /// starts lying has not fallen and one that starts standing and collapses has. A
    /// deployment whose controller stands the robot up from the start posture sets more (the
    /// demo: 1 s), since the robot sags while the controller's gains ramp up.
    pub arm_after_s: f64,
}

impl Default for FallConfig {
    fn default() -> Self {
        Self { min_base_height_m: 0.25, max_tilt_rad: 0.8, arm_after_s: 0.0 }
    }
}

/// LLAMA lying on its belly, legs folded (bus order): each hip pitch at its URDF lower limit
/// (-0.87 rad, thigh swung forward), each knee at its lower limit (-2.09 rad, shin folded back
/// up along the thigh, the foot above the hip), hip rolls at zero. The knees are then the lowest
/// points, 0.25 m below the base frame (0.207 m of thigh plus the 0.045 m capsule radius), and
/// the body box's underside is 0.15 m above the ground: the robot rests on its four knees, held
/// against the hip pitch limits by its own weight, with no motor torque needed. Use it as
/// `[start]`, or build it with [`StartConfig::llama_lying`].
pub const LLAMA_LYING_JOINT_POSITIONS_RAD: [(&str, f64); 12] = [
    ("fl_hip_roll", 0.0),
    ("fl_hip_pitch", -0.87),
    ("fl_knee", -2.09),
    ("fr_hip_roll", 0.0),
    ("fr_hip_pitch", -0.87),
    ("fr_knee", -2.09),
    ("hl_hip_roll", 0.0),
    ("hl_hip_pitch", -0.87),
    ("hl_knee", -2.09),
    ("hr_hip_roll", 0.0),
    ("hr_hip_pitch", -0.87),
    ("hr_knee", -2.09),
];

/// Where and how the robot starts.
///
/// By default (no `[start]` section) the robot starts in its nominal stance (the robot TOML's
/// `nominal_stance`) with its lowest foot point on the ground. With a posture, the lowest point
/// of any robot collider (body box, thighs, shins, feet) is placed `drop_height_m` above the
/// ground under the course's start, so a lying posture spawns resting on its body or knees,
/// not sunk into the ground. The robot always starts at rest, its motors outside motor mode.
///
/// LLAMA lying down (the same as [`LLAMA_LYING_JOINT_POSITIONS_RAD`]):
///
/// ```toml
/// [start]
/// drop_height_m = 0.0
///
/// [start.joint_positions_rad]
/// fl_hip_pitch = -0.87
/// fl_knee = -2.09
/// fr_hip_pitch = -0.87
/// fr_knee = -2.09
/// hl_hip_pitch = -0.87
/// hl_knee = -2.09
/// hr_hip_pitch = -0.87
/// hr_knee = -2.09
/// ```
///
/// (The hip rolls are left out: the nominal stance has them at zero.)
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    /// Joint name -> starting angle, rad (URDF convention). Joints not listed start at the
    /// nominal stance's angle. Every name must be one of the robot's `bus_joint_order` and every
    /// angle within the joint's URDF limits (checked by `Sim::new`, which knows the robot; the
    /// error names the key `start.joint_positions_rad.<name>`). Default empty: the nominal
    /// stance.
    pub joint_positions_rad: BTreeMap<String, f64>,
    /// How far above the ground the lowest point of the robot starts, m; it falls from there.
    /// Default 0.0: resting on the ground (a contact at zero depth, so nothing bounces).
    pub drop_height_m: f64,
}

impl Default for StartConfig {
    fn default() -> Self {
        Self { joint_positions_rad: BTreeMap::new(), drop_height_m: 0.0 }
    }
}

impl StartConfig {
    /// LLAMA lying on its knees ([`LLAMA_LYING_JOINT_POSITIONS_RAD`]), on the ground.
    pub fn llama_lying() -> Self {
        Self { joint_positions_rad: LLAMA_LYING_JOINT_POSITIONS_RAD.iter().map(|&(j, q)| (j.to_string(), q)).collect(), drop_height_m: 0.0 }
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must be positive, got {v}")))
    }
}

fn probability(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must be a probability in [0, 1], got {v}")))
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must be zero or positive, got {v}")))
    }
}

impl ValidateConfig for SimConfig {
    fn validate(&self) -> Result<(), ConfigValueError> {
        if self.control_period_ns == 0 {
            return Err(ConfigValueError::new("control_period_ns", "must be positive"));
        }
        let p = &self.physics;
        if p.steps_per_control_period == 0 || !self.control_period_ns.is_multiple_of(u64::from(p.steps_per_control_period)) {
            return Err(ConfigValueError::new("physics.steps_per_control_period", "must be positive and divide control_period_ns"));
        }
        if p.substeps == 0 {
            return Err(ConfigValueError::new("physics.substeps", "must be positive"));
        }
        non_negative("clock.max_real_time_factor", self.clock.max_real_time_factor)?;
        non_negative("fall.arm_after_s", self.fall.arm_after_s)?;
        positive("physics.contact_natural_frequency_hz", p.contact_natural_frequency_hz)?;
        positive("physics.contact_damping_ratio", p.contact_damping_ratio)?;
        non_negative("physics.gravity_m_s2", p.gravity_m_s2)?;
        let s = &self.shapes;
        positive("shapes.foot_radius_m", s.foot_radius_m)?;
        positive("shapes.shin_radius_m", s.shin_radius_m)?;
        positive("shapes.thigh_radius_m", s.thigh_radius_m)?;
        for v in s.body_size_m {
            positive("shapes.body_size_m", v)?;
        }
        non_negative("shapes.robot_friction", s.robot_friction)?;
        let a = &self.actuators;
        if !(0.0..1.0).contains(&a.torque_speed_corner_fraction) || a.torque_speed_corner_fraction == 0.0 {
            return Err(ConfigValueError::new("actuators.torque_speed_corner_fraction", "must be in (0, 1)"));
        }
        positive("actuators.stiction_speed_rad_s", a.stiction_speed_rad_s)?;
        if a.encoder_counts_per_rev < 2 {
            return Err(ConfigValueError::new("actuators.encoder_counts_per_rev", "must be at least 2"));
        }
        if a.reply_can_id > 0x7FF {
            return Err(ConfigValueError::new("actuators.reply_can_id", "must fit an 11-bit CAN id"));
        }
        probability("bus_faults.drop_rate", self.bus_faults.drop_rate)?;
        probability("bus_faults.corrupt_rate", self.bus_faults.corrupt_rate)?;
        non_negative("bus_faults.start_s", self.bus_faults.start_s)?;
        non_negative("bus_faults.stop_s", self.bus_faults.stop_s)?;
        let i = &self.imu;
        non_negative("imu.gyro_noise_rad_s", i.gyro_noise_rad_s)?;
        non_negative("imu.gyro_bias_walk_rad_s_sqrt_s", i.gyro_bias_walk_rad_s_sqrt_s)?;
        non_negative("imu.accel_noise_m_s2", i.accel_noise_m_s2)?;
        non_negative("imu.accel_bias_walk_m_s2_sqrt_s", i.accel_bias_walk_m_s2_sqrt_s)?;
        non_negative("imu.orientation_noise_rad", i.orientation_noise_rad)?;
        self.lidar.validate()?;
        positive("fall.min_base_height_m", self.fall.min_base_height_m)?;
        positive("fall.max_tilt_rad", self.fall.max_tilt_rad)?;
        for (name, &q) in &self.start.joint_positions_rad {
            if !q.is_finite() {
                return Err(ConfigValueError::new(format!("start.joint_positions_rad.{name}"), format!("must be finite, got {q}")));
            }
        }
        non_negative("start.drop_height_m", self.start.drop_height_m)?;
        Ok(())
    }
}

impl SimConfig {
    /// Loads `path` (validated), resolving `robot_config` against the file's directory.
    pub fn load(path: &Path) -> Result<Self, cairn_runtime::config::ConfigLoadError> {
        let mut c: SimConfig = cairn_runtime::config::load(path)?;
        if c.robot_config.is_relative() {
            c.robot_config = path.parent().unwrap_or(Path::new(".")).join(&c.robot_config);
        }
        Ok(c)
    }

    /// The physics step, s.
    pub fn physics_step_s(&self) -> f64 {
        self.control_period_ns as f64 * 1e-9 / f64::from(self.physics.steps_per_control_period)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_start_values_are_refused_naming_their_key() {
        let mut c = SimConfig { start: StartConfig::llama_lying(), ..SimConfig::default() };
        assert_eq!(c.validate(), Ok(()));
        c.start.joint_positions_rad.insert("fl_knee".into(), f64::NAN);
        assert_eq!(c.validate().unwrap_err().key, "start.joint_positions_rad.fl_knee");
        let mut c = SimConfig::default();
        c.start.drop_height_m = -0.1;
        assert_eq!(c.validate().unwrap_err().key, "start.drop_height_m");
        c.start.drop_height_m = f64::INFINITY;
        assert_eq!(c.validate().unwrap_err().key, "start.drop_height_m");
    }

    #[test]
    fn bus_fault_rates_outside_zero_to_one_are_refused_naming_their_key() {
        for bad in [-0.01, 1.01, f64::NAN, f64::INFINITY] {
            let mut c = SimConfig::default();
            c.bus_faults.drop_rate = bad;
            assert_eq!(c.validate().unwrap_err().key, "bus_faults.drop_rate", "{bad}");
            let mut c = SimConfig::default();
            c.bus_faults.corrupt_rate = bad;
            assert_eq!(c.validate().unwrap_err().key, "bus_faults.corrupt_rate", "{bad}");
        }
        let text = "[bus_faults]\ndrop_rate = 1.0\ncorrupt_rate = 0.1\n[actuators]\ncommand_timeout_periods = 0\n";
        let c: SimConfig = cairn_runtime::config::parse(text, Path::new("t.toml")).unwrap();
        assert_eq!((c.bus_faults.drop_rate, c.bus_faults.corrupt_rate, c.actuators.command_timeout_periods), (1.0, 0.1, 0));
    }

    #[test]
    fn a_start_section_parses_and_unknown_start_keys_are_refused() {
        let text = "[start]\ndrop_height_m = 0.1\n[start.joint_positions_rad]\nfl_knee = -2.09\n";
        let c: SimConfig = cairn_runtime::config::parse(text, Path::new("t.toml")).unwrap();
        assert_eq!(c.start.drop_height_m, 0.1);
        assert_eq!(c.start.joint_positions_rad.get("fl_knee"), Some(&-2.09));
        let err = cairn_runtime::config::parse::<SimConfig>("[start]\nheight_m = 0.1\n", Path::new("t.toml")).unwrap_err();
        assert!(err.to_string().contains("start"), "{err}");
    }
}
