//! What the planner processes share: their error type (one exit rule: 2 for a bad config or
//! robot, 1 for a failure while running) and the readings of an estimator state and a config
//! both loops make.

use cairn_robots::config::RobotLoadError;
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{ClassifyExit, ExitClass};
use cairn_runtime::{PublisherOpenError, RuntimeInitError, SubscriberOpenError};
use shared_types::{EstimatorState, Gait};

use crate::xgait::{preset_phase_rad, XGaitConfig};

/// Why the planner process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum PlannerRunError {
    /// The config file is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The robot config or URDF is invalid.
    #[error(transparent)]
    Robot(#[from] RobotLoadError),
    /// The deployment could not be joined.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// The plan channel could not be opened for writing.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// An input channel could not be opened for reading.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// The A* planner refused the robot or its config.
    #[error("the A* planner cannot be built: {0}")]
    Astar(String),
}

impl ClassifyExit for PlannerRunError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Config(_) | Self::Robot(_) | Self::Astar(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Publisher(_) | Self::Subscriber(_) | Self::Signals(_) => ExitClass::Runtime,
        }
    }
}

/// The base's yaw in an estimator state (its quaternion is stored x, y, z, w).
pub fn base_yaw_rad(est: &EstimatorState) -> f64 {
    cairn_robots::model::quaternion_xyzw(est.world_pose_base.orientation_xyzw).euler_angles().2
}

/// The preset a config's phase is nearest (the plan's `gait` code).
pub fn gait_of(xgait: &XGaitConfig) -> Gait {
    [Gait::Trot, Gait::Amble, Gait::Pace].into_iter().min_by(|a, b| (preset_phase_rad(*a) - xgait.phase_rad).abs().total_cmp(&(preset_phase_rad(*b) - xgait.phase_rad).abs())).unwrap_or(Gait::Trot)
}
