//! The stance a robot starts from, as a planar region (proprioception): the ground under the
//! feet is never in a LIDAR's view at start (under the body, in the sensor's blind cone,
//! cleared around each foot by the self filter), so the perception seeds it from the
//! estimated feet, as elevation maps initialise the robot's footprint. The process adds it
//! to every regions sample ([`StanceSeeder`]); a perceived region higher at a point hides it
//! there (the planner takes the highest region).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::Deserialize;
use shared_types::PlanarRegion;

use crate::config_check::{check_range, PerceptionConfigError};

/// When and how the stance is seeded (`[stance]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StanceConfig {
    /// Seed the stance region at all. Default true.
    pub seed: bool,
    /// How far the region reaches past the standing feet, m. Default 0.1: past the self
    /// filter's 12 cm around each foot by nothing, short of the first rocks of the rock field
    /// (about 0.65 m ahead of the base, the front feet at 0.52 m).
    pub margin_m: f64,
    /// The base must stand at least this high above the feet's mean, m, with all four feet in
    /// contact, before the stance is taken and before a sweep is placed with the estimate.
    /// Default 0.4: two thirds of LLAMA's 0.595 m; a robot lying or standing up has its feet
    /// where it will not walk from, and until then the estimate is not one (the controller
    /// publishes its base at z 0 with no contacts while the robot drops and settles: sweeps
    /// placed with it mapped 14 ghost floors 0.47 m under the ground that stayed all run).
    pub min_base_height_m: f64,
}

impl Default for StanceConfig {
    fn default() -> Self {
        Self { seed: true, margin_m: STANCE_MARGIN_M, min_base_height_m: 0.4 }
    }
}

impl StanceConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("stance.margin_m", self.margin_m, 0.0, 1.0)?;
        check_range("stance.min_base_height_m", self.min_base_height_m, 0.0, 5.0)
    }
}

/// [`StanceConfig::margin_m`]'s default, m.
pub const STANCE_MARGIN_M: f64 = 0.1;

/// The stance region's id (the pipeline numbers its regions up from 0).
pub const STANCE_REGION_ID: u32 = u32::MAX - 1;

/// The ground under `feet_world_m` as a planar region: the plane through the feet (normal
/// from the diagonals, front-left to hind-right and front-right to hind-left), its x axis along
/// `body_yaw_rad`, a rectangle over the feet grown by `margin_m`. `None` for non-finite or
/// degenerate feet (coincident diagonals, a plane tilted past vertical).
pub fn stance_region(feet_world_m: &[Vector3<f64>; 4], body_yaw_rad: f64, margin_m: f64) -> Option<PlanarRegion> {
    let finite = feet_world_m.iter().all(|f| f.iter().all(|v| v.is_finite())) && body_yaw_rad.is_finite() && margin_m.is_finite() && margin_m >= 0.0;
    if !finite {
        return None;
    }
    let normal = (feet_world_m[0] - feet_world_m[3]).cross(&(feet_world_m[1] - feet_world_m[2]));
    let normal = if normal.z < 0.0 { -normal } else { normal }.try_normalize(1e-9).filter(|n| n.z > 0.0)?;
    let centre = feet_world_m.iter().sum::<Vector3<f64>>() / 4.0;
    let tilt = UnitQuaternion::rotation_between(&Vector3::z(), &normal).unwrap_or_else(UnitQuaternion::identity);
    let pose = Isometry3::from_parts(centre.into(), tilt * UnitQuaternion::from_euler_angles(0.0, 0.0, body_yaw_rad));
    let local: Vec<_> = feet_world_m.iter().map(|f| pose.inverse_transform_point(&(*f).into())).collect();
    let (lo, hi) = local.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| ([lo[0].min(p.x), lo[1].min(p.y)], [hi[0].max(p.x), hi[1].max(p.y)]));
    let (lo, hi) = (lo.map(|v| (v - margin_m) as f32), hi.map(|v| (v + margin_m) as f32));
    let corners = [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]];
    let mut r: PlanarRegion = bytemuck::Zeroable::zeroed();
    r.id = STANCE_REGION_ID;
    let q = pose.rotation.quaternion().coords;
    r.world_pose_region = shared_types::Pose { position_m: centre.into(), orientation_xyzw: [q.x, q.y, q.z, q.w] };
    r.hull_len = 4;
    r.hull_region_m[..4].copy_from_slice(&corners);
    r.polygon_count = 1;
    r.polygons[0].len = 4;
    r.polygons[0].vertices_region_m[..4].copy_from_slice(&corners);
    Some(r)
}

/// Takes the stance once, from the first estimate that stands ([`StanceConfig`]), and says
/// whether one has stood.
#[derive(Debug, Clone, Default)]
pub struct StanceSeeder {
    config: StanceConfig,
    stance: Option<PlanarRegion>,
    stood: bool,
}

impl StanceSeeder {
    /// A seeder with `config`.
    pub fn new(config: StanceConfig) -> Self {
        Self { config, stance: None, stood: false }
    }

    /// Looks at one estimate (base pose, feet, contacts); takes the stance from the first
    /// that stands on four feet high enough, kept in the map's frame (`map_offset_m`, the
    /// pipeline's [`crate::pipeline::Perception::map_offset_m`] now). Returns whether the stance
    /// is held.
    pub fn observe(&mut self, world_pose_base: &Isometry3<f64>, feet_world_m: &[Vector3<f64>; 4], contact: &[u8; 4], map_offset_m: &Vector3<f64>) -> bool {
        if !self.stood && contact.iter().all(|&c| c != 0) {
            let feet_z = feet_world_m.iter().map(|f| f.z).sum::<f64>() / 4.0;
            self.stood = world_pose_base.translation.z - feet_z >= self.config.min_base_height_m;
            if self.stood && self.config.seed {
                self.stance = stance_region(&feet_world_m.map(|f| f + map_offset_m), world_pose_base.rotation.euler_angles().2, self.config.margin_m);
            }
        }
        self.stance.is_some()
    }

    /// Whether an estimate has stood on four feet high enough (from then on a sweep may be
    /// placed with the estimate).
    pub fn stood(&self) -> bool {
        self.stood
    }

    /// The stance region, once taken, in the map's frame.
    pub fn stance(&self) -> Option<&PlanarRegion> {
        self.stance.as_ref()
    }
}

/// Appends `stance` to `out` moved by `shift_m` (the map's frame into the estimator's, minus
/// the map's offset) when there is room (a full sample keeps what was perceived).
pub fn append_stance(out: &mut shared_types::PlanarRegions, stance: Option<&PlanarRegion>, shift_m: &Vector3<f64>) {
    if let Some(s) = stance.filter(|_| (out.len as usize) < out.regions.len()) {
        let mut s = *s;
        for (p, d) in s.world_pose_region.position_m.iter_mut().zip(shift_m.iter()) {
            *p += d;
        }
        out.regions[out.len as usize] = s;
        out.len += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stance_is_taken_once_an_estimate_stands_and_not_before() {
        let mut s = StanceSeeder::new(StanceConfig::default());
        let feet = [Vector3::new(0.5, 0.3, 0.0), Vector3::new(0.5, -0.3, 0.0), Vector3::new(-0.5, 0.3, 0.0), Vector3::new(-0.5, -0.3, 0.0)];
        let base = |z: f64| Isometry3::translation(0.0, 0.0, z);
        // The controller's estimate before it estimates: base at 0, no contacts.
        assert!(!s.observe(&base(0.0), &[Vector3::zeros(); 4], &[0; 4], &Vector3::zeros()) && !s.stood());
        // Standing up: four contacts, the base still low.
        assert!(!s.observe(&base(0.2), &feet, &[1; 4], &Vector3::zeros()) && !s.stood());
        assert!(s.observe(&base(0.59), &feet, &[1; 4], &Vector3::new(0.0, 0.0, 0.01)) && s.stood());
        let z = s.stance().unwrap().world_pose_region.position_m[2];
        assert!((z - 0.01).abs() < 1e-9, "kept in the map's frame: {z}");
        let mut off = StanceSeeder::new(StanceConfig { seed: false, ..StanceConfig::default() });
        assert!(!off.observe(&base(0.59), &feet, &[1; 4], &Vector3::zeros()) && off.stood(), "no stance region, but stood");
    }
}
