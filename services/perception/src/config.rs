//! Perception's settings (`services/perception/perception.toml`): one section per stage and
//! one for the sensor, each validated at load with an error that names the key.

use std::path::Path;

use cairn_runtime::config::{ConfigLoadError, ConfigValueError, ValidateConfig};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::Deserialize;

pub use crate::config_check::{check_range, PerceptionConfigError};

use crate::cell_map::MapConfig;
use crate::filter::FilterConfig;
use crate::height_map::HeightMapConfig;
use crate::normals::NormalConfig;
use crate::polygon::PolygonConfig;
use crate::segment::SegmentConfig;

/// Every stage's settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Range, mixed-point and self filtering of each sweep.
    pub filter: FilterConfig,
    /// The cell map sweeps are integrated into.
    pub map: MapConfig,
    /// Normals per cell.
    pub normals: NormalConfig,
    /// Region growing.
    pub segmentation: SegmentConfig,
    /// Concave hulls and convex decomposition.
    pub polygon: PolygonConfig,
    /// The foothold height map.
    pub height_map: HeightMapConfig,
    /// Where the sensor sits and how sweeps are placed.
    pub sensor: SensorConfig,
    /// The stance region seeded from the estimated feet (the process's).
    pub stance: crate::stance::StanceConfig,
    /// Registration of each sweep with the map.
    pub localise: crate::localise::LocaliseConfig,
}

/// How a sweep is placed in the world (`[sensor]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// The sensor (mount) frame's position on the base, m. Default the simulator's LIDAR mount,
    /// `[0.7, 0, 0.2]`.
    pub mount_xyz_m: [f64; 3],
    /// The mount's roll, pitch, yaw on the base (fixed axes x, y, z), rad. Default the
    /// simulator's, `[0, pi/2, 0]`.
    pub mount_rpy_rad: [f64; 3],
    /// Which pose places a sweep: the estimator's base pose at the sweep's stamp times the
    /// mount (`estimator`, the default: the map is in the frame the controller and planners
    /// use), or the pose the cloud carries (`cloud`: a sensor with its own localisation).
    pub pose_source: PoseSource,
    /// The estimator pose used is the one nearest the sweep's stamp, and must be within this,
    /// ms. Default 20 (the estimator runs at 1 kHz; a gap means the controller is down).
    pub max_pose_gap_ms: f64,
}

/// See [`SensorConfig::pose_source`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// The estimator's base pose times the mount.
    Estimator,
    /// The cloud's own `world_pose_sensor`.
    Cloud,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self { mount_xyz_m: [0.7, 0.0, 0.2], mount_rpy_rad: [0.0, std::f64::consts::FRAC_PI_2, 0.0], pose_source: PoseSource::Estimator, max_pose_gap_ms: 20.0 }
    }
}

impl SensorConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        for v in self.mount_xyz_m {
            check_range("sensor.mount_xyz_m", v, -10.0, 10.0)?;
        }
        for v in self.mount_rpy_rad {
            check_range("sensor.mount_rpy_rad", v, -10.0, 10.0)?;
        }
        check_range("sensor.max_pose_gap_ms", self.max_pose_gap_ms, 0.1, 10_000.0)
    }

    /// The mount's pose on the base.
    pub fn base_pose_mount(&self) -> Isometry3<f64> {
        let [r, p, y] = self.mount_rpy_rad;
        let rotation = UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), y) * UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), p) * UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), r);
        Isometry3::from_parts(Translation3::from(nalgebra::Vector3::from(self.mount_xyz_m)), rotation)
    }
}

impl PerceptionConfig {
    /// Checks every section.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        self.filter.validate()?;
        self.map.validate()?;
        self.normals.validate()?;
        self.segmentation.validate()?;
        self.polygon.validate().map_err(|e| PerceptionConfigError::Section { section: "polygon", message: e.to_string() })?;
        self.height_map.validate()?;
        self.sensor.validate()?;
        self.stance.validate()?;
        self.localise.validate()
    }

    /// Parses and validates TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, ConfigLoadError> {
        cairn_runtime::config::parse(text, Path::new(source))
    }

    /// Reads, parses and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ConfigLoadError> {
        cairn_runtime::config::load(path)
    }
}

impl ValidateConfig for PerceptionConfig {
    fn validate(&self) -> Result<(), ConfigValueError> {
        PerceptionConfig::validate(self).map_err(|e| match e {
            PerceptionConfigError::OutOfRange { key, .. } | PerceptionConfigError::Inconsistent { key, .. } => ConfigValueError::new(key, e.to_string()),
            PerceptionConfigError::Section { section, message } => ConfigValueError::new(section, message),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_validate_and_errors_name_the_key() {
        PerceptionConfig::default().validate().unwrap();
        let e = PerceptionConfig::from_toml_str("[map]\nresolution_m = -1.0\n", "t").unwrap_err();
        assert!(e.to_string().contains("map.resolution_m"), "{e}");
        let e = PerceptionConfig::from_toml_str("[normals]\nradius = 1\n", "t").unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let e = PerceptionConfig::from_toml_str("[sensor]\npose_source = \"gps\"\n", "t").unwrap_err();
        assert!(e.to_string().contains("sensor.pose_source"), "{e}");
    }
}
