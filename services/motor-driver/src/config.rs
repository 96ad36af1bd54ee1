//! The driver's TOML config (`services/motor-driver/driver.toml`) and its resolution against the
//! robot config into the core's [`DriverParams`].
//!
//! Every key has a documented default naming its source; unknown keys are refused, and every
//! error names its key. Limits can only be tightened here: the outer bounds are the URDF's joint
//! limits and the actuator type's torque and speed limits.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cairn_bus_protocol::actuator::{Actuator, ActuatorMapError, WireSide};
use cairn_robots::config::{load_robot, Robot, RobotLoadError};
use cairn_runtime::config::{ConfigLoadError, ConfigValueError, ValidateConfig};
use serde::Deserialize;

use crate::core::{DriverParams, JointLimits};

/// Which bus the driver talks over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The simulator's shared-memory bus channels (`CAN_TX`/`CAN_RX`); the default, as the
    /// simulated robot is the default everywhere (DESIGN.md section 1).
    #[default]
    Sim,
    /// SocketCAN interfaces, one per bus index (`interfaces`).
    Socketcan,
}

/// Tighter limits for one joint.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct LimitOverride {
    /// Position range, rad; default the URDF joint limits.
    pub position_rad: Option<[f64; 2]>,
    /// Speed limit, rad/s; default the actuator type's `speed_limit_rad_s`.
    pub velocity_rad_s: Option<f64>,
    /// Feed-forward torque limit, N m; default the actuator type's `torque_limit_nm`.
    pub torque_nm: Option<f64>,
}

/// `driver.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverConfig {
    /// Robot config, relative to this file. Default `../../robots/llama/llama.toml`, the LLAMA
    /// robot of DESIGN.md section 3.
    #[serde(default = "default_robot_config")]
    pub robot_config: PathBuf,
    /// Bus backend. Default `sim`.
    #[serde(default)]
    pub backend: Backend,
    /// Which side of the gearbox the motor controllers' frames are at. Default `joint`: the
    /// robot TOML's MIT ranges are joint side, as the Mini Cheetah firmware reports at the
    /// actuator output, and the simulator's motors do the same; `motor` for bare controllers on
    /// the rotor (the driver then maps through `gear_ratio`). Must match the firmware.
    #[serde(default)]
    pub frame_side: WireSide,
    /// SocketCAN interface per bus index. Default `["can0", "can1"]`: the robot config puts the
    /// front legs on bus 0 and the hind legs on bus 1.
    #[serde(default = "default_interfaces")]
    pub interfaces: Vec<String>,
    /// Control rate, Hz. Default 1000, the controller's rate (DESIGN.md section 1).
    #[serde(default = "default_rate")]
    pub control_rate_hz: f64,
    /// Control periods without a valid command before damping. Default 2 (issue 5).
    #[serde(default = "default_timeout")]
    pub command_timeout_periods: u32,
    /// How long a cycle waits for replies after sending, us. Default 800: four fifths of the
    /// 1 ms period, leaving 200 us for the core, the publish and the timer's wake-up. Longer than
    /// the period only for a lockstep simulator slower than real time (the loop then runs at
    /// the simulator's pace and counts overruns).
    #[serde(default = "default_reply_timeout")]
    pub reply_timeout_us: u64,
    /// Velocity damping in damping mode, joint side, N m s/rad. Default 2: a joint moving at the
    /// 20 rad/s speed limit meets 40 N m, a quarter of LLAMA's 160 N m peak torque.
    #[serde(default = "default_damping_kd")]
    pub damping_kd_nms_per_rad: f64,
    /// Joints whose motor loss damps every motor. Default: every joint, since a quadruped cannot
    /// stand on three legs with an unpowered knee.
    #[serde(default)]
    pub critical_joints: Option<Vec<String>>,
    /// Consecutive cycles without a reply before a motor counts as lost. Default 5: a failed
    /// motor or cable is found within 5 ms, and a badly degraded bus does not stop the robot:
    /// with 1 % of the frames lost both ways (`cairn faults`' bus-1), some one of 12 motors
    /// misses 3 replies in a row about every 1.4 s, 5 in a row about every 15 min.
    #[serde(default = "default_lost")]
    pub motor_lost_after_periods: u32,
    /// Cycles a re-arm request waits for its conditions (e-stop released, command current).
    /// Default 500 (0.5 s at 1 kHz): the supervisor releases its e-stop right after forwarding a
    /// re-arm and repeats it at 10 Hz, so the release arrives within 100 ms.
    #[serde(default = "default_rearm_window")]
    pub rearm_window_periods: u32,
    /// How far a reported position may lie beyond the joint limits before `OUT_OF_RANGE`, rad.
    /// Default 0.05: about 3 degrees of hard-stop compliance.
    #[serde(default = "default_tolerance")]
    pub reply_position_tolerance_rad: f64,
    /// Whether the first valid command arms the driver at start. Default true: start-up is not a
    /// fault; a later timeout or e-stop still needs a re-arm.
    #[serde(default = "default_true")]
    pub arm_on_first_command: bool,
    /// How long start-up waits for every motor to answer "enter motor mode", ms. Default 200:
    /// a motor answers within one cycle; the rest is margin for a loaded simulator.
    #[serde(default = "default_startup_timeout")]
    pub startup_timeout_ms: u64,
    /// Tighter limits by joint name. Default none.
    #[serde(default)]
    pub limits: BTreeMap<String, LimitOverride>,
    /// Real-time setup (locked memory, `SCHED_FIFO`, CPU affinity). Default none of them: tests
    /// and laptops run unprivileged; the robot computer's config turns them on.
    #[serde(default)]
    pub realtime: cairn_runtime::rt::RealtimeConfig,
    /// What starts a cycle. Default `timer`: a periodic timer at `control_rate_hz`, as on the
    /// robot. `lockstep` (the `sim` backend with a lockstep simulator only): a cycle starts
    /// when the controller's command for the last joint state arrives, or after
    /// `lockstep_command_wait_ms` without one, so the loop runs as fast as the machine allows
    /// and simulated time never depends on scheduling; joint states and the IMU then carry the
    /// simulator's stamps (simulated time), the clock every process of such a deployment uses.
    #[serde(default)]
    pub pacing: Pacing,
    /// With `pacing = "lockstep"`, how long a cycle waits for the controller's command before it
    /// goes on without one (counted towards `command_timeout_periods`), ms. Default 250:
    /// simulated time stands still meanwhile, so waiting costs no safety, and a controller
    /// descheduled on a loaded 2-core machine (a perception sweep takes about 80 ms) must not
    /// look dead.
    #[serde(default = "default_lockstep_wait")]
    pub lockstep_command_wait_ms: u64,
}

/// What starts a driver cycle (`pacing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pacing {
    /// A periodic timer at the control rate.
    #[default]
    Timer,
    /// The controller's command (a lockstep simulation).
    Lockstep,
}

fn default_lockstep_wait() -> u64 {
    250
}

fn default_robot_config() -> PathBuf {
    PathBuf::from("../../robots/llama/llama.toml")
}
fn default_interfaces() -> Vec<String> {
    vec!["can0".into(), "can1".into()]
}
fn default_rate() -> f64 {
    1000.0
}
fn default_timeout() -> u32 {
    2
}
fn default_reply_timeout() -> u64 {
    800
}
fn default_damping_kd() -> f64 {
    2.0
}
fn default_lost() -> u32 {
    5
}
fn default_rearm_window() -> u32 {
    500
}
fn default_tolerance() -> f64 {
    0.05
}
fn default_true() -> bool {
    true
}
fn default_startup_timeout() -> u64 {
    200
}

impl ValidateConfig for DriverConfig {
    fn validate(&self) -> Result<(), ConfigValueError> {
        if !(self.control_rate_hz.is_finite() && self.control_rate_hz > 0.0 && self.control_rate_hz <= 10_000.0) {
            return Err(ConfigValueError::new("control_rate_hz", format!("must be in (0, 10000] Hz, got {}", self.control_rate_hz)));
        }
        if self.command_timeout_periods == 0 {
            return Err(ConfigValueError::new("command_timeout_periods", "must be at least 1"));
        }
        if self.motor_lost_after_periods == 0 {
            return Err(ConfigValueError::new("motor_lost_after_periods", "must be at least 1"));
        }
        if !(self.damping_kd_nms_per_rad.is_finite() && self.damping_kd_nms_per_rad >= 0.0) {
            return Err(ConfigValueError::new("damping_kd_nms_per_rad", format!("must be zero or positive, got {}", self.damping_kd_nms_per_rad)));
        }
        if !(self.reply_position_tolerance_rad.is_finite() && self.reply_position_tolerance_rad >= 0.0) {
            return Err(ConfigValueError::new("reply_position_tolerance_rad", "must be zero or positive"));
        }
        if self.reply_timeout_us == 0 || self.reply_timeout_us > 1_000_000 {
            return Err(ConfigValueError::new("reply_timeout_us", format!("must be in 1..=1000000 us, got {}", self.reply_timeout_us)));
        }
        if self.pacing == Pacing::Lockstep && self.backend != Backend::Sim {
            return Err(ConfigValueError::new("pacing", "lockstep pacing needs the sim backend (a real bus runs on the timer)"));
        }
        if self.lockstep_command_wait_ms == 0 || self.lockstep_command_wait_ms > 60_000 {
            return Err(ConfigValueError::new("lockstep_command_wait_ms", format!("must be in 1..=60000 ms, got {}", self.lockstep_command_wait_ms)));
        }
        if self.backend == Backend::Socketcan && self.interfaces.is_empty() {
            return Err(ConfigValueError::new("interfaces", "the socketcan backend needs at least one interface"));
        }
        for (joint, l) in &self.limits {
            if let Some([lo, hi]) = l.position_rad {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(ConfigValueError::new(format!("limits.{joint}.position_rad"), format!("needs finite min <= max, got [{lo}, {hi}]")));
                }
            }
            for (k, v) in [("velocity_rad_s", l.velocity_rad_s), ("torque_nm", l.torque_nm)] {
                if let Some(v) = v {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(ConfigValueError::new(format!("limits.{joint}.{k}"), format!("must be zero or positive, got {v}")));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Loading the driver's configuration failed.
#[derive(Debug, thiserror::Error)]
pub enum DriverConfigLoadError {
    /// `driver.toml` is unreadable or wrong.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The robot config or its URDF is wrong.
    #[error(transparent)]
    Robot(#[from] RobotLoadError),
    /// The robot's actuators cannot be mapped.
    #[error("robot config: {0}")]
    Actuators(#[from] ActuatorMapError),
    /// A driver key does not fit the robot.
    #[error("driver config {path}: {source}")]
    Invalid {
        /// `driver.toml`.
        path: PathBuf,
        /// Key and problem.
        source: ConfigValueError,
    },
}

/// The driver config with the robot resolved: what the process runs with.
#[derive(Debug, Clone)]
pub struct DriverSetup {
    /// The config as read.
    pub config: DriverConfig,
    /// The core's parameters.
    pub params: DriverParams,
    /// The control period, ns.
    pub period_ns: u64,
}

impl DriverSetup {
    /// Reads `driver.toml` at `path`, loads the robot it names and resolves the limits.
    pub fn load(path: &Path) -> Result<Self, DriverConfigLoadError> {
        let config: DriverConfig = cairn_runtime::config::load(path)?;
        let robot_path = path.parent().unwrap_or(Path::new(".")).join(&config.robot_config);
        let robot = load_robot(&robot_path, None)?;
        let actuators = Actuator::from_robot(&robot.config, config.frame_side)?;
        let invalid = |source: ConfigValueError| DriverConfigLoadError::Invalid { path: path.to_path_buf(), source };
        let names: Vec<&str> = actuators.iter().map(|a| a.joint.as_str()).collect();
        check_limit_keys(&config, &names).map_err(invalid)?;
        let limits = resolve_limits(&config, &robot, &actuators).map_err(invalid)?;
        let critical = resolve_critical(&config, &names).map_err(invalid)?;
        check_interfaces(&config, &actuators).map_err(invalid)?;
        let period_ns = (1e9 / config.control_rate_hz).round() as u64;
        check_damping(&config, &limits).map_err(invalid)?;
        let params = DriverParams {
            actuators,
            limits,
            critical,
            command_timeout_periods: config.command_timeout_periods,
            damping_kd_nms_per_rad: config.damping_kd_nms_per_rad,
            motor_lost_after_periods: config.motor_lost_after_periods,
            rearm_window_periods: config.rearm_window_periods,
            reply_position_tolerance_rad: config.reply_position_tolerance_rad,
            arm_on_first_command: config.arm_on_first_command,
        };
        Ok(Self { config, params, period_ns })
    }
}

/// Every `limits` key of `config` names a joint among `names`.
fn check_limit_keys(config: &DriverConfig, names: &[&str]) -> Result<(), ConfigValueError> {
    for joint in config.limits.keys() {
        if !names.contains(&joint.as_str()) {
            return Err(ConfigValueError::new(format!("limits.{joint}"), format!("`{joint}` is not a joint of the robot")));
        }
    }
    Ok(())
}

/// The limits of each of `actuators`: `config`'s override, or else the outer bound (the URDF's
/// joint limits within the wire range, the actuator type's speed and torque limits); an override
/// wider than the outer bound is refused.
fn resolve_limits(config: &DriverConfig, robot: &Robot, actuators: &[Actuator]) -> Result<Vec<JointLimits>, ConfigValueError> {
    let mut limits = Vec::with_capacity(actuators.len());
    for a in actuators {
        let t = &robot.config.actuator_types[&robot.config.actuators[&a.joint].actuator_type];
        let urdf = robot.model.body_of_joint(&a.joint).and_then(|b| robot.model.bodies[b].limits);
        let scale = a.joint_scale;
        let outer = [
            urdf.map_or(scale.position_rad.min, |l| l.lower.max(scale.position_rad.min)),
            urdf.map_or(scale.position_rad.max, |l| l.upper.min(scale.position_rad.max)),
        ];
        let o = config.limits.get(&a.joint).copied().unwrap_or_default();
        let key = |k: &str| format!("limits.{}.{k}", a.joint);
        let position = o.position_rad.unwrap_or(outer);
        if position[0] < outer[0] || position[1] > outer[1] {
            return Err(ConfigValueError::new(key("position_rad"), format!("{position:?} rad is wider than the joint limits {outer:?}")));
        }
        let velocity = o.velocity_rad_s.unwrap_or(t.speed_limit_rad_s);
        if velocity > t.speed_limit_rad_s {
            return Err(ConfigValueError::new(key("velocity_rad_s"), format!("{velocity} rad/s exceeds the actuator's {} rad/s", t.speed_limit_rad_s)));
        }
        let torque = o.torque_nm.unwrap_or(t.torque_limit_nm);
        if torque > t.torque_limit_nm {
            return Err(ConfigValueError::new(key("torque_nm"), format!("{torque} N m exceeds the actuator's {} N m", t.torque_limit_nm)));
        }
        limits.push(JointLimits {
            position_rad: position,
            velocity_rad_s: velocity,
            torque_nm: torque,
            kp_max_nm_per_rad: scale.kp_nm_per_rad.max,
            kd_max_nms_per_rad: scale.kd_nms_per_rad.max,
        });
    }
    Ok(limits)
}

/// Whether each joint of `names` is critical: all of them without `critical_joints`, else the
/// ones it lists.
fn resolve_critical(config: &DriverConfig, names: &[&str]) -> Result<Vec<bool>, ConfigValueError> {
    Ok(match &config.critical_joints {
        None => vec![true; names.len()],
        Some(list) => {
            let mut c = vec![false; names.len()];
            for (k, j) in list.iter().enumerate() {
                let i = names.iter().position(|n| n == j).ok_or_else(|| {
                    ConfigValueError::new(format!("critical_joints[{k}]"), format!("`{j}` is not a joint of the robot"))
                })?;
                c[i] = true;
            }
            c
        }
    })
}

/// With SocketCAN, every bus the robot's `actuators` use has an interface.
fn check_interfaces(config: &DriverConfig, actuators: &[Actuator]) -> Result<(), ConfigValueError> {
    let max_bus = actuators.iter().map(|a| a.bus).max().unwrap_or(0);
    if config.backend == Backend::Socketcan && usize::from(max_bus) >= config.interfaces.len() {
        return Err(ConfigValueError::new(
            "interfaces",
            format!("the robot uses bus {max_bus} but only {} interface(s) are configured", config.interfaces.len()),
        ));
    }
    Ok(())
}

/// The damping gain fits every joint's MIT kd range.
fn check_damping(config: &DriverConfig, limits: &[JointLimits]) -> Result<(), ConfigValueError> {
    let kd_max = params_kd_max(limits);
    if config.damping_kd_nms_per_rad > kd_max {
        return Err(ConfigValueError::new(
            "damping_kd_nms_per_rad",
            format!("{} N m s/rad exceeds the MIT kd range ({kd_max}) of a joint", config.damping_kd_nms_per_rad),
        ));
    }
    Ok(())
}

fn params_kd_max(limits: &[JointLimits]) -> f64 {
    limits.iter().map(|l| l.kd_max_nms_per_rad).fold(f64::INFINITY, f64::min)
}
