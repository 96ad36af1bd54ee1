//! The planner process's TOML (`services/planner/planner.toml`): which robot, how often to
//! replan, and each planner's section, validated at load with errors that name the key.

use std::path::{Path, PathBuf};

use cairn_runtime::config::{ConfigLoadError, ConfigValueError, ValidateConfig};
use serde::Deserialize;

use crate::astar::AstarConfig;
use crate::follow::FollowConfig;
use crate::height_map::HeightMapConfig;
use crate::stream::StreamConfig;
use crate::trot_timing::TrotTimingConfig;
use crate::xgait::XGaitConfig;

/// The planner process's config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// The robot config, relative to this file (its nominal stance is the default X-Gait
    /// rectangle).
    pub robot_config: PathBuf,
    /// How often the streaming planner replans, Hz. Default 10: a step is 0.3-0.5 s, so a new
    /// command reaches the next step that has not started.
    #[serde(default = "default_update_rate_hz")]
    pub update_rate_hz: f64,
    /// A velocity command older than this is taken as zero (the operator let go), s. Default
    /// 0.5.
    #[serde(default = "default_command_timeout_s")]
    pub command_timeout_s: f64,
    /// Whether the controller may adjust the streamed steps. Default true.
    #[serde(default = "yes")]
    pub step_adjustment: bool,
    /// The gait cycle and the stance rectangle.
    #[serde(default)]
    pub xgait: XGaitConfig,
    /// The streaming planner.
    #[serde(default)]
    pub stream: StreamConfig,
    /// A trot's cycle and swing following its speed; absent, the `[xgait]` timing is kept.
    #[serde(default)]
    pub trot_timing: Option<TrotTimingConfig>,
    /// The A* planner.
    #[serde(default)]
    pub astar: AstarConfig,
    /// How an A* plan is walked and replanned.
    #[serde(default)]
    pub follow: FollowConfig,
    /// The terrain model both planners plan on. Default `regions`.
    #[serde(default)]
    pub terrain: TerrainSource,
    /// The height-map terrain (used with `terrain = "height_map"`).
    #[serde(default)]
    pub height_map: HeightMapConfig,
}

/// Which perception output the planners plan on (`terrain`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerrainSource {
    /// `perception/planar_regions` (the paper's model; the default, what every trial measured
    /// so far ran on).
    #[default]
    Regions,
    /// `perception/height_map`: the foothold-scored grid of section 7 ([`crate::height_map`]).
    HeightMap,
}

fn default_update_rate_hz() -> f64 {
    10.0
}

fn default_command_timeout_s() -> f64 {
    0.5
}

fn yes() -> bool {
    true
}

impl ValidateConfig for PlannerConfig {
    fn validate(&self) -> Result<(), ConfigValueError> {
        if !(self.update_rate_hz.is_finite() && (0.5..=1000.0).contains(&self.update_rate_hz)) {
            return Err(ConfigValueError::new("update_rate_hz", format!("must be in [0.5, 1000] Hz, got {}", self.update_rate_hz)));
        }
        if !(self.command_timeout_s.is_finite() && self.command_timeout_s > 0.0) {
            return Err(ConfigValueError::new("command_timeout_s", "must be a positive number"));
        }
        // Each section's error names its full key in its message; the section is the key here.
        let section = |name: &str, e: &dyn std::fmt::Display| ConfigValueError::new(name, e.to_string());
        self.xgait.validate().map_err(|e| section("xgait", &e))?;
        self.stream.validate().map_err(|e| section("stream", &e))?;
        if let Some(t) = &self.trot_timing {
            t.validate().map_err(|e| section("trot_timing", &e))?;
        }
        self.astar.validate().map_err(|e| section("astar", &e))?;
        self.follow.validate().map_err(|e| section("follow", &e))?;
        self.height_map.validate().map_err(|e| section("height_map", &e))?;
        Ok(())
    }
}

impl PlannerConfig {
    /// Reads and validates `path`; `robot_config` becomes relative to the file.
    pub fn load(path: &Path) -> Result<Self, ConfigLoadError> {
        let mut c: Self = cairn_runtime::config::load(path)?;
        c.robot_config = path.parent().unwrap_or(Path::new(".")).join(&c.robot_config);
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<PlannerConfig, ConfigLoadError> {
        cairn_runtime::config::parse(text, Path::new("planner.toml"))
    }

    #[test]
    fn the_shipped_config_loads() {
        let c = PlannerConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("planner.toml")).expect("planner.toml loads");
        assert!(c.robot_config.ends_with("robots/llama/llama.toml"));
        assert_eq!(c.stream.preview_steps, 16);
    }

    #[test]
    fn a_bad_value_names_its_key() {
        let e = parse("robot_config = 'r.toml'\n[stream]\npreview_steps = 0\n").unwrap_err().to_string();
        assert!(e.contains("stream.preview_steps"), "{e}");
        let e = parse("robot_config = 'r.toml'\n[xgait]\nswing_s = -1.0\n").unwrap_err().to_string();
        assert!(e.contains("xgait.swing_s"), "{e}");
        let e = parse("robot_config = 'r.toml'\nupdate_rate_hz = 0.0\n").unwrap_err().to_string();
        assert!(e.contains("update_rate_hz"), "{e}");
        let e = parse("robot_config = 'r.toml'\n[stream]\npreview = 3\n").unwrap_err().to_string();
        assert!(e.contains("preview"), "{e}");
        let e = parse("robot_config = 'r.toml'\n[height_map]\nmin_score = 0.0\n").unwrap_err().to_string();
        assert!(e.contains("height_map.min_score"), "{e}");
        let e = parse("robot_config = 'r.toml'\n[height_map]\nsearch_radius_m = -0.1\n").unwrap_err().to_string();
        assert!(e.contains("height_map.search_radius_m"), "{e}");
        let e = parse("robot_config = 'r.toml'\nterrain = 'voxels'\n").unwrap_err().to_string();
        assert!(e.contains("terrain"), "{e}");
    }

    #[test]
    fn the_terrain_model_defaults_to_regions_and_can_be_the_height_map() {
        let c = parse("robot_config = 'r.toml'\n").expect("loads");
        assert_eq!((c.terrain, c.height_map), (TerrainSource::Regions, HeightMapConfig::default()));
        let c = parse("robot_config = 'r.toml'\nterrain = 'height_map'\n[height_map]\nmin_score = 0.7\n").expect("loads");
        assert_eq!(c.terrain, TerrainSource::HeightMap);
        assert_eq!(c.height_map.min_score, 0.7);
    }
}
