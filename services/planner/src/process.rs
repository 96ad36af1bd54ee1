//! What the planner processes share: their error type (one exit rule: 2 for a bad config or
//! robot, 1 for a failure while running), the readings of an estimator state and a config
//! both loops make, and the terrain input (`terrain` in planner.toml: the planar-regions or
//! the height-map channel, and the newest model built from it).

use cairn_robots::config::RobotLoadError;
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{ClassifyExit, ExitClass};
use cairn_runtime::{PublisherOpenError, Runtime, RuntimeInitError, Subscriber, SubscriberOpenError, Wake};
use shared_types::channels::{HEIGHT_MAP, PLANAR_REGIONS};
use shared_types::{EstimatorState, Gait, HeightMap, PlanarRegions};
use tracing::warn;

use crate::config::{PlannerConfig, TerrainSource};
use crate::height_map::{HeightMapConfig, HeightMapTerrain, OnHeightMap};
use crate::regions::RegionMap;
use crate::stream::{Blind, OnRegions, StepSurface, StreamConfig};
use crate::terrain_model::TerrainModel;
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

/// The terrain channel a planner process reads (`terrain`).
pub enum TerrainInput {
    /// `perception/planar_regions`.
    Regions(Subscriber<PlanarRegions>),
    /// `perception/height_map`, with the foothold threshold.
    HeightMap(Subscriber<HeightMap>, f64),
}

/// The newest terrain model a process has: empty regions until a sample arrives.
pub enum Terrain {
    /// Planar regions.
    Regions(RegionMap),
    /// A height map.
    HeightMap(Box<HeightMapTerrain>),
}

impl TerrainInput {
    /// Subscribes to the channel `config.terrain` names.
    pub fn open(runtime: &Runtime, config: &PlannerConfig) -> Result<Self, SubscriberOpenError> {
        Ok(match config.terrain {
            TerrainSource::Regions => Self::Regions(runtime.subscriber_with(&PLANAR_REGIONS, PLANAR_REGIONS.spec.buffer, Wake::Poll)?),
            TerrainSource::HeightMap => Self::HeightMap(runtime.subscriber_with(&HEIGHT_MAP, HEIGHT_MAP.spec.buffer, Wake::Poll)?, config.height_map.min_score),
        })
    }

    /// The model of a sample that arrived since the last call, if any; a height map that
    /// cannot be used is logged and skipped (the previous model is kept).
    pub fn poll(&mut self) -> Option<Terrain> {
        match self {
            Self::Regions(s) => s.latest().map(|r| Terrain::Regions(RegionMap::new(&r))),
            Self::HeightMap(s, min_score) => {
                let sample = s.latest()?;
                match HeightMapTerrain::new(&sample, *min_score) {
                    Ok(t) => Some(Terrain::HeightMap(Box::new(t))),
                    Err(e) => {
                        warn!("height map skipped: {e}");
                        None
                    }
                }
            }
        }
    }
}

impl Default for Terrain {
    fn default() -> Self {
        Self::Regions(RegionMap::empty())
    }
}

impl Terrain {
    /// The model, for the A* planner.
    pub fn model(&self) -> &dyn TerrainModel {
        match self {
            Self::Regions(m) => m,
            Self::HeightMap(h) => h.as_ref(),
        }
    }

    /// Runs `f` with the streaming planner's step surface on this terrain: blind over no
    /// region.
    pub fn with_surface<R>(&self, stream: &StreamConfig, height_map: &HeightMapConfig, f: impl FnOnce(&dyn StepSurface) -> R) -> R {
        match self {
            Self::Regions(m) if m.is_empty() => f(&Blind),
            Self::Regions(m) => f(&OnRegions::new(m, stream)),
            Self::HeightMap(h) => f(&OnHeightMap::new(h, height_map)),
        }
    }
}
