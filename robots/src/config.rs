//! The per-robot TOML beside the URDF: feet, bus joint order, actuator parameters, nominal
//! stance, optional collision shapes; and [`load_robot`], which loads both and checks them against each other.
//!
//! Owns the config schema (`#[serde(deny_unknown_fields)]` everywhere, keys with units) and its
//! validation, whose errors name the offending key as a path (`actuator_types.knee.gear_ratio`).
//! It does not interpret actuator parameters (the drivers do) and does not touch dynamics.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::collision::CollisionShape;
use crate::model::Model;
use crate::spatial::Se3;
use crate::urdf::{load_urdf_file, UrdfFinding, UrdfLoadError};

/// A robot config file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name.
    pub name: String,
    /// URDF path, relative to the config file.
    pub urdf: PathBuf,
    /// Contact points.
    pub feet: Vec<FootConfig>,
    /// Movable joints in the order the actuator bus uses (every joint exactly once).
    pub bus_joint_order: Vec<String>,
    /// Actuator models by type name.
    pub actuator_types: BTreeMap<String, ActuatorType>,
    /// Which actuator drives each joint, by joint name.
    pub actuators: BTreeMap<String, ActuatorAssignment>,
    /// The nominal standing posture.
    pub nominal_stance: NominalStance,
    /// Collision shapes stated here rather than in the URDF. Default: none (the URDF's
    /// primitive `<collision>` shapes, then the simulator's defaults, apply).
    #[serde(default)]
    pub collision: CollisionConfig,
}

/// Collision shapes for a robot whose URDF has none usable (meshes, or no `<collision>`): each
/// key given replaces what the URDF says for that part.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CollisionConfig {
    /// The body as one box: full side lengths x, y, z in the base frame, m. Replaces the URDF
    /// shapes of the base body (the base link and the links fixed to it).
    pub body_size_m: Option<[f64; 3]>,
    /// Centre of that box in the base frame, m. Default zero.
    #[serde(default)]
    pub body_center_m: [f64; 3],
    /// Foot sphere radius, m; the sphere's lowest point is the foot frame. Replaces a URDF
    /// sphere at the foot.
    pub foot_radius_m: Option<f64>,
}

/// A foot: a frame or link of the URDF plus an offset, giving a new frame called `name`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FootConfig {
    /// Name of the foot frame this creates (must not clash with URDF frames).
    pub name: String,
    /// URDF frame (link or joint name) the foot is attached to. Exactly one of `frame`/`link`.
    pub frame: Option<String>,
    /// URDF link the foot is attached to. Exactly one of `frame`/`link`.
    pub link: Option<String>,
    /// Offset of the contact point in that frame, m. Default zero.
    #[serde(default)]
    pub offset_m: [f64; 3],
}

/// An actuator model: motor, gearbox and driver parameters, all at the joint side unless said.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorType {
    /// Peak joint torque, N m.
    pub torque_limit_nm: f64,
    /// Maximum joint speed, rad/s.
    pub speed_limit_rad_s: f64,
    /// Gear ratio (motor turns per joint turn).
    pub gear_ratio: f64,
    /// Rotor inertia at the motor side, kg m^2 (reflected: times gear_ratio^2).
    pub rotor_inertia_kg_m2: f64,
    /// Viscous friction at the joint, N m s/rad.
    pub viscous_friction_nm_s_per_rad: f64,
    /// Coulomb (kinetic) friction at the joint, N m.
    pub coulomb_friction_nm: f64,
    /// Breakaway (static) friction at the joint, N m; at least the Coulomb friction.
    pub stiction_nm: f64,
    /// Value ranges of the MIT-mode command and reply frames.
    pub mit: MitRanges,
}

/// Ranges that the MIT-mode protocol's fixed-point fields map onto (joint side).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MitRanges {
    /// Position range, rad.
    pub position_range_rad: [f64; 2],
    /// Velocity range, rad/s.
    pub velocity_range_rad_s: [f64; 2],
    /// Torque range, N m.
    pub torque_range_nm: [f64; 2],
    /// Stiffness gain range, N m/rad.
    pub kp_range_nm_per_rad: [f64; 2],
    /// Damping gain range, N m s/rad.
    pub kd_range_nm_s_per_rad: [f64; 2],
}

/// Which actuator drives a joint and where it sits on the bus.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorAssignment {
    /// A key of `actuator_types`.
    pub actuator_type: String,
    /// Bus (CAN channel) index.
    pub bus: u8,
    /// Device id on that bus.
    pub bus_id: u8,
    /// Sign from motor to joint: +1 when the motor turns the joint's positive way, -1 when it is
    /// mounted mirrored. Default +1 (no mirroring), the motor-driver applies it to position,
    /// velocity and torque.
    #[serde(default = "default_direction")]
    pub direction: i8,
}

fn default_direction() -> i8 {
    1
}

/// Nominal standing posture.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NominalStance {
    /// Base height above flat ground, m.
    pub base_height_m: f64,
    /// Joint positions by joint name, rad; every movable joint.
    pub joint_positions_rad: BTreeMap<String, f64>,
}

/// Why a robot config could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum RobotConfigLoadError {
    /// The file could not be read.
    #[error("cannot read robot config {path}: {source}")]
    Io {
        /// Path.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// Not valid TOML for this schema (unknown keys are rejected here, with their name).
    #[error("robot config {path}: {message}")]
    Parse {
        /// Path or `<string>`.
        path: String,
        /// Parser message, naming the key.
        message: String,
    },
    /// A key holds a value that does not fit the robot.
    #[error("robot config key `{key}`: {message}")]
    Invalid {
        /// Dotted key path.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// Why [`load_robot`] failed.
#[derive(Debug, thiserror::Error)]
pub enum RobotLoadError {
    /// The config is wrong.
    #[error(transparent)]
    Config(#[from] RobotConfigLoadError),
    /// The URDF is wrong.
    #[error(transparent)]
    Urdf(#[from] UrdfLoadError),
}

fn invalid(key: impl Into<String>, message: impl Into<String>) -> RobotConfigLoadError {
    RobotConfigLoadError::Invalid { key: key.into(), message: message.into() }
}

impl RobotConfig {
    /// Parses a config from TOML text (`source` names it in errors).
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, RobotConfigLoadError> {
        toml::from_str(text).map_err(|e| RobotConfigLoadError::Parse { path: source.to_string(), message: e.to_string() })
    }

    /// Reads and parses a config file.
    pub fn from_file(path: &Path) -> Result<Self, RobotConfigLoadError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| RobotConfigLoadError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Checks every key against `model` (the URDF's). Errors name the key.
    pub fn validate(&self, model: &Model) -> Result<(), RobotConfigLoadError> {
        let joints: Vec<&str> = model.joint_names();
        self.validate_feet(model)?;
        self.validate_bus_joint_order(&joints)?;
        for (name, t) in &self.actuator_types {
            validate_actuator_type(&format!("actuator_types.{name}"), t)?;
        }
        self.validate_actuators(model, &joints)?;
        self.validate_nominal_stance(model, &joints)?;
        self.collision.validate()
    }

    /// `feet`: each names exactly one existing frame or link, a finite offset and a new name.
    fn validate_feet(&self, model: &Model) -> Result<(), RobotConfigLoadError> {
        for (i, foot) in self.feet.iter().enumerate() {
            let key = format!("feet[{i}]");
            match (&foot.frame, &foot.link) {
                (Some(_), Some(_)) | (None, None) => {
                    return Err(invalid(&key, "give exactly one of `frame` and `link`"));
                }
                (Some(f), None) | (None, Some(f)) => {
                    if model.frame_id(f).is_none() {
                        let k = if foot.frame.is_some() { "frame" } else { "link" };
                        return Err(invalid(format!("{key}.{k}"), format!("`{f}` is not a frame or link of the URDF")));
                    }
                }
            }
            if foot.offset_m.iter().any(|x| !x.is_finite()) {
                return Err(invalid(format!("{key}.offset_m"), "must be finite"));
            }
            if model.frame_id(&foot.name).is_some() || self.feet[..i].iter().any(|f| f.name == foot.name) {
                return Err(invalid(format!("{key}.name"), format!("`{}` is already a frame name", foot.name)));
            }
        }
        Ok(())
    }

    /// `bus_joint_order`: every movable joint of `joints` exactly once.
    fn validate_bus_joint_order(&self, joints: &[&str]) -> Result<(), RobotConfigLoadError> {
        let mut seen = HashSet::new();
        for (i, j) in self.bus_joint_order.iter().enumerate() {
            let key = format!("bus_joint_order[{i}]");
            if !joints.contains(&j.as_str()) {
                return Err(invalid(key, format!("`{j}` is not a movable joint of the URDF")));
            }
            if !seen.insert(j.as_str()) {
                return Err(invalid(key, format!("`{j}` is listed twice")));
            }
        }
        if let Some(j) = joints.iter().find(|j| !seen.contains(**j)) {
            return Err(invalid("bus_joint_order", format!("joint `{j}` is missing")));
        }
        Ok(())
    }

    /// `actuators`: one per movable joint, of a known type, direction +-1, unique bus ids, and a
    /// torque limit within the URDF's effort limit.
    fn validate_actuators(&self, model: &Model, joints: &[&str]) -> Result<(), RobotConfigLoadError> {
        let mut ids = HashSet::new();
        for (joint, a) in &self.actuators {
            let key = format!("actuators.{joint}");
            let body = model
                .body_of_joint(joint)
                .ok_or_else(|| invalid(&key, format!("`{joint}` is not a movable joint of the URDF")))?;
            let t = self.actuator_types.get(&a.actuator_type).ok_or_else(|| {
                invalid(format!("{key}.actuator_type"), format!("`{}` is not a key of actuator_types", a.actuator_type))
            })?;
            if a.direction != 1 && a.direction != -1 {
                return Err(invalid(format!("{key}.direction"), format!("must be 1 or -1, got {}", a.direction)));
            }
            if !ids.insert((a.bus, a.bus_id)) {
                return Err(invalid(format!("{key}.bus_id"), format!("bus {} id {} is used twice", a.bus, a.bus_id)));
            }
            if let Some(l) = model.bodies[body].limits {
                if l.effort > 0.0 && t.torque_limit_nm > l.effort {
                    return Err(invalid(
                        format!("actuator_types.{}.torque_limit_nm", a.actuator_type),
                        format!("{} N m exceeds the URDF effort limit {} N m of joint `{joint}`", t.torque_limit_nm, l.effort),
                    ));
                }
            }
        }
        if let Some(j) = joints.iter().find(|j| !self.actuators.contains_key(**j)) {
            return Err(invalid("actuators", format!("joint `{j}` has no actuator")));
        }
        Ok(())
    }

    /// `nominal_stance`: a positive base height and every movable joint's position, within its
    /// limits.
    fn validate_nominal_stance(&self, model: &Model, joints: &[&str]) -> Result<(), RobotConfigLoadError> {
        let s = &self.nominal_stance;
        if !(s.base_height_m.is_finite() && s.base_height_m > 0.0) {
            return Err(invalid("nominal_stance.base_height_m", "must be positive"));
        }
        for (joint, &q) in &s.joint_positions_rad {
            let key = format!("nominal_stance.joint_positions_rad.{joint}");
            let body = model
                .body_of_joint(joint)
                .ok_or_else(|| invalid(&key, format!("`{joint}` is not a movable joint of the URDF")))?;
            if let Some(l) = model.bodies[body].limits {
                if !(q >= l.lower && q <= l.upper) {
                    return Err(invalid(key, format!("{q} rad is outside the joint limits [{}, {}]", l.lower, l.upper)));
                }
            }
        }
        if let Some(j) = joints.iter().find(|j| !s.joint_positions_rad.contains_key(**j)) {
            return Err(invalid("nominal_stance.joint_positions_rad", format!("joint `{j}` is missing")));
        }
        Ok(())
    }

    /// Operational foot frames to add to the model: (name, body, body_X_foot). Call after
    /// [`RobotConfig::validate`].
    pub fn foot_frames(&self, model: &Model) -> Vec<(String, usize, Se3)> {
        self.feet
            .iter()
            .filter_map(|foot| {
                let base = foot.frame.as_ref().or(foot.link.as_ref())?;
                let f = &model.frames[model.frame_id(base)?];
                let offset = Se3::new(nalgebra::Matrix3::identity(), nalgebra::Vector3::from(foot.offset_m));
                Some((foot.name.clone(), f.body, f.body_X_frame.compose(&offset)))
            })
            .collect()
    }
}

impl CollisionConfig {
    fn validate(&self) -> Result<(), RobotConfigLoadError> {
        let positive = |key: &str, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { Err(invalid(key, format!("must be positive, got {v}"))) };
        for v in self.body_size_m.iter().flatten() {
            positive("collision.body_size_m", *v)?;
        }
        if let Some(v) = self.body_center_m.iter().find(|v| !v.is_finite()) {
            return Err(invalid("collision.body_center_m", format!("must be finite, got {v}")));
        }
        self.foot_radius_m.map_or(Ok(()), |r| positive("collision.foot_radius_m", r))
    }
}

fn validate_actuator_type(key: &str, t: &ActuatorType) -> Result<(), RobotConfigLoadError> {
    let positive = [
        ("torque_limit_nm", t.torque_limit_nm),
        ("speed_limit_rad_s", t.speed_limit_rad_s),
        ("gear_ratio", t.gear_ratio),
    ];
    for (k, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(format!("{key}.{k}"), format!("must be positive, got {v}")));
        }
    }
    let non_negative = [
        ("rotor_inertia_kg_m2", t.rotor_inertia_kg_m2),
        ("viscous_friction_nm_s_per_rad", t.viscous_friction_nm_s_per_rad),
        ("coulomb_friction_nm", t.coulomb_friction_nm),
        ("stiction_nm", t.stiction_nm),
    ];
    for (k, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return Err(invalid(format!("{key}.{k}"), format!("must be zero or positive, got {v}")));
        }
    }
    if t.stiction_nm < t.coulomb_friction_nm {
        return Err(invalid(
            format!("{key}.stiction_nm"),
            format!("{} N m is below the Coulomb friction {} N m", t.stiction_nm, t.coulomb_friction_nm),
        ));
    }
    let m = &t.mit;
    let ranges = [
        ("position_range_rad", m.position_range_rad),
        ("velocity_range_rad_s", m.velocity_range_rad_s),
        ("torque_range_nm", m.torque_range_nm),
        ("kp_range_nm_per_rad", m.kp_range_nm_per_rad),
        ("kd_range_nm_s_per_rad", m.kd_range_nm_s_per_rad),
    ];
    for (k, [lo, hi]) in ranges {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(invalid(format!("{key}.mit.{k}"), format!("needs finite min < max, got [{lo}, {hi}]")));
        }
    }
    // The wire format must be able to carry every torque and speed the actuator can produce.
    if m.torque_range_nm[0] > -t.torque_limit_nm || m.torque_range_nm[1] < t.torque_limit_nm {
        return Err(invalid(format!("{key}.mit.torque_range_nm"), format!("must cover +-torque_limit_nm ({})", t.torque_limit_nm)));
    }
    if m.velocity_range_rad_s[0] > -t.speed_limit_rad_s || m.velocity_range_rad_s[1] < t.speed_limit_rad_s {
        return Err(invalid(
            format!("{key}.mit.velocity_range_rad_s"),
            format!("must cover +-speed_limit_rad_s ({})", t.speed_limit_rad_s),
        ));
    }
    if m.kp_range_nm_per_rad[0] < 0.0 || m.kd_range_nm_s_per_rad[0] < 0.0 {
        return Err(invalid(format!("{key}.mit"), "gain ranges must start at zero or above"));
    }
    Ok(())
}

/// A robot loaded from its config: the model with the foot frames added, the config, and the
/// URDF's findings.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The model, including one operational frame per foot.
    pub model: Model,
    /// The validated config.
    pub config: RobotConfig,
    /// Frame index of each foot, in config order.
    pub foot_frames: Vec<usize>,
    /// Warnings from the URDF.
    pub findings: Vec<UrdfFinding>,
    /// The URDF's primitive collision shapes, placed on the model's bodies.
    pub collisions: Vec<CollisionShape>,
}

/// Loads a config and the URDF it names, validates one against the other and adds the foot
/// frames. `urdf_override` replaces the config's `urdf` key (the CLI's `--urdf`).
pub fn load_robot(config_path: &Path, urdf_override: Option<&Path>) -> Result<Robot, RobotLoadError> {
    let config = RobotConfig::from_file(config_path)?;
    let urdf_path = match urdf_override {
        Some(p) => p.to_path_buf(),
        None => config_path.parent().unwrap_or(Path::new(".")).join(&config.urdf),
    };
    let loaded = load_urdf_file(&urdf_path)?;
    config.validate(&loaded.model)?;
    let frames = config.foot_frames(&loaded.model);
    let model = loaded.model.with_frames(frames);
    let foot_frames = config.feet.iter().filter_map(|f| model.frame_id(&f.name)).collect();
    Ok(Robot { model, config, foot_frames, findings: loaded.findings, collisions: loaded.collisions })
}
