//! Perception on the simulated LIDAR: the pipeline of `cairn_perception` fed the simulator's
//! sweeps, as the perception process is fed them.
//!
//! - [`perceive_sweeps`]: static sweeps of a course (`cairn_sim::scan`), each placed with its
//!   mount's pose, integrated in order; the regions as a sample.
//! - [`LoopPerception`]: inside the closed loop, each sweep the simulator publishes is placed
//!   with the controller's estimate at the sweep's end (base pose times the mount, not ground
//!   truth) and the robot's own returns are dropped with the estimated feet, as the process
//!   does with the estimator's state at the sweep's stamp (or, to tell the pipeline's errors
//!   from the drift of the estimate, with the true pose: [`Placement::TruePose`]). The ground under a standing robot
//!   is never in view (under the body, behind the sensor's blind cone, cleared around each
//!   foot by the self filter), so a loop perception can be given the stance it starts from
//!   ([`LoopPerception::seed_stance`]): a region through the estimated feet
//!   ([`stance_region`], proprioception, as elevation maps initialise the robot's footprint),
//!   added to every sample it returns. A perceived region higher at a point hides it there
//!   (the planner takes the highest region).

use cairn_perception::config::PerceptionConfig;
use cairn_perception::filter::Body;
use cairn_perception::pipeline::{isometry_of, Perception, PoseError, Sweep, SweepError, SweepReport};
pub use cairn_perception::stance::{append_stance, stance_region, STANCE_MARGIN_M, STANCE_REGION_ID};
use cairn_sim::scan::Sweep as StaticSweep;
use nalgebra::{Isometry3, Vector3};
use shared_types::{PlanarRegion, PlanarRegions, PointCloud};

use crate::closed_loop::ClosedLoop;

/// Why sweeps could not be perceived.
#[derive(Debug, thiserror::Error)]
pub enum PerceiveError {
    /// The perception settings are invalid.
    #[error(transparent)]
    Config(#[from] cairn_perception::config::PerceptionConfigError),
    /// A sweep's pose is unusable.
    #[error("sweep {index}: {source}")]
    Pose {
        /// Which sweep.
        index: usize,
        /// Why.
        source: PoseError,
    },
    /// The pipeline refused a sweep.
    #[error("sweep {index}: {source}")]
    Sweep {
        /// Which sweep.
        index: usize,
        /// Why.
        source: SweepError,
    },
}

/// The regions of `perception` as a sample (header zero).
pub fn regions_sample(perception: &Perception) -> Box<PlanarRegions> {
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    perception.write_regions(&mut out);
    out
}

/// Integrates `sweeps` in order into a fresh pipeline; the pipeline and each sweep's report.
pub fn perceive_sweeps(config: &PerceptionConfig, sweeps: &[StaticSweep]) -> Result<(Perception, Vec<SweepReport>), PerceiveError> {
    let mut p = Perception::new(config)?;
    let mut reports = Vec::with_capacity(sweeps.len());
    for (index, s) in sweeps.iter().enumerate() {
        let pose = isometry_of(&s.world_pose_sensor).map_err(|source| PerceiveError::Pose { index, source })?;
        let report = p.process(&Sweep { points_sensor: &s.points_sensor, ordered: true, world_pose_sensor: pose, body: None, register: true }).map_err(|source| PerceiveError::Sweep { index, source })?;
        reports.push(report);
    }
    Ok((p, reports))
}

/// The pipeline inside the closed loop.
pub struct LoopPerception {
    /// The pipeline.
    pub perception: Perception,
    base_pose_mount: Isometry3<f64>,
    /// Each integrated sweep's report.
    pub reports: Vec<SweepReport>,
    /// Sweeps refused, with why.
    pub refused: Vec<String>,
    /// The stance region added to every sample ([`LoopPerception::seed_stance`]).
    stance: Option<PlanarRegion>,
    /// Where each sweep is placed.
    pub placement: Placement,
}

/// Where a loop perception places each sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Placement {
    /// With the controller's estimate (base pose, feet), as the perception process does.
    #[default]
    Estimate,
    /// With the simulator's true base pose and feet, the regions then moved into the
    /// estimator's frame as it stands at the sweep ([`ClosedLoop::perceived_regions`]): a
    /// perfect localiser. It tells the pipeline's errors from those of the map built in a
    /// drifting frame; never for a walk that claims perception only.
    TruePose,
}

impl LoopPerception {
    /// A pipeline with `config`; its `[sensor]` mount must be the simulator's.
    pub fn new(config: &PerceptionConfig) -> Result<Self, PerceiveError> {
        Ok(Self { perception: Perception::new(config)?, base_pose_mount: config.sensor.base_pose_mount(), reports: Vec::new(), refused: Vec::new(), stance: None, placement: Placement::Estimate })
    }

    /// From now on every sample also holds the stance the loop's robot stands on now
    /// ([`stance_region`] of the estimated feet, [`STANCE_MARGIN_M`]); false when there is
    /// no estimate or its feet make no plane.
    pub fn seed_stance(&mut self, l: &ClosedLoop) -> bool {
        let Some(est) = l.controller.estimate() else { return false };
        let offset = self.perception.map_offset_m();
        self.stance = stance_region(&est.foot_position_world_m.map(|f| f + offset), est.base_orientation_world.euler_angles().2, STANCE_MARGIN_M);
        self.stance.is_some()
    }

    /// Integrates the sweep the loop's last period completed, if any; the regions after it.
    pub fn step(&mut self, l: &ClosedLoop) -> Option<Box<PlanarRegions>> {
        let cloud: &PointCloud = l.completed_sweep()?;
        let est = l.controller.estimate()?;
        let (world_pose_base, feet_world_m) = match self.placement {
            Placement::Estimate => (Isometry3::from_parts(est.base_position_world_m.into(), est.base_orientation_world), est.foot_position_world_m),
            Placement::TruePose => {
                let t = l.truth();
                let pose = Isometry3::from_parts(Vector3::from(t.world_pose_base.position_m).into(), cairn_robots::model::quaternion_xyzw(t.world_pose_base.orientation_xyzw));
                (pose, t.foot_pos_world_m.map(Vector3::from))
            }
        };
        let body = Body { world_pose_base, feet_world_m };
        let n = (cloud.len as usize).min(cloud.points_sensor.len());
        let sweep = Sweep { points_sensor: &cloud.points_sensor[..n], ordered: true, world_pose_sensor: world_pose_base * self.base_pose_mount, body: Some(body), register: true };
        match self.perception.process(&sweep) {
            Ok(r) => {
                self.reports.push(r);
                let mut out = regions_sample(&self.perception);
                if self.placement == Placement::TruePose {
                    out = l.perceived_regions(&out)?;
                }
                append_stance(&mut out, self.stance.as_ref(), &-self.perception.map_offset_m());
                Some(out)
            }
            Err(e) => {
                self.refused.push(format!("at {:.2} s: {e}", l.now_s()));
                None
            }
        }
    }
}

/// A course perceived from static mounts, measured against its terrain truth.
pub struct CourseMeasurement {
    /// The pipeline after the sweeps.
    pub perception: Perception,
    /// Each sweep's report.
    pub reports: Vec<SweepReport>,
    /// The regions tilted at most [`WALKABLE_TILT_DEG`], measured against the truth faces.
    pub eval: crate::perception_eval::EvalReport,
    /// Regions with a sample farther than [`OFF_TERRAIN_M`] from every terrain surface: built
    /// of flying points. Empty when all lie on the terrain. (The truth's faces leave out box
    /// sides and the ground beyond the course; the terrain itself does not.)
    pub off_terrain: Vec<String>,
}

/// Regions tilted more than this are sides (the truth has none), left out of the comparison
/// with the truth faces, deg.
pub const WALKABLE_TILT_DEG: f64 = 45.0;
/// A region's polygon sample farther than this from the terrain is off it, m.
pub const OFF_TERRAIN_M: f64 = 0.03;

/// Why a course could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum MeasureCourseError {
    /// Scanning failed.
    #[error(transparent)]
    Scan(#[from] cairn_sim::scan::ScanError),
    /// The course's truth could not be built.
    #[error(transparent)]
    Truth(#[from] cairn_sim::course_regions::CourseRegionsError),
    /// Perceiving failed.
    #[error(transparent)]
    Perceive(#[from] PerceiveError),
    /// The evaluation refused its input.
    #[error(transparent)]
    Eval(#[from] crate::perception_eval::EvalError),
}

/// Sweeps taken from the start mount before the others: the robot stands there a few seconds
/// before it walks (the stand-up), and the spindle turns on between sweeps.
pub const STANDING_SWEEPS: usize = 3;

/// Scans `course` from mounts `height_m` over the terrain every `spacing_m` from its start to
/// its far end (`cairn_sim::scan::mounts_along`, the spin axis forward; [`STANDING_SWEEPS`]
/// from the first), perceives the sweeps and measures the regions: walkable ones against the truth faces, observed where a return
/// fell near them (`perception_eval::returns_near`); every region against the terrain surface.
pub fn measure_course(course: &cairn_sim::Course, config: &PerceptionConfig, height_m: f64, spacing_m: f64, seed: u64) -> Result<CourseMeasurement, MeasureCourseError> {
    use crate::perception_eval::{evaluate_regions, returns_near, world_points, EvalConfig};
    use cairn_sim::scan::{mounts_along, TerrainScene};
    let scene = TerrainScene::new(course)?;
    let [_, _, x_max, _] = course.extent_xy();
    let end = [x_max.max(course.goal.xy_m[0]), course.start.xy_m[1]];
    let mut mounts = mounts_along(&scene, course.start.xy_m, end, height_m, spacing_m)?;
    let first = mounts[0];
    mounts.splice(0..0, std::iter::repeat_n(first, STANDING_SWEEPS - 1));
    let sweeps = scene.scan(&cairn_sim::config::LidarConfig::default(), &mounts, seed)?;
    let (perception, reports) = perceive_sweeps(config, &sweeps)?;
    let all = regions_sample(&perception);
    let walkable = walkable_only(&all, WALKABLE_TILT_DEG);
    let points: Vec<[f64; 3]> = sweeps.iter().flat_map(world_points).collect();
    let truth = cairn_sim::course_regions::course_planar_regions(course)?;
    let eval = evaluate_regions(&walkable, &truth, &returns_near(&points), &EvalConfig::default())?;
    let mut off_terrain = Vec::new();
    for r in &all.regions[..all.len as usize] {
        if let Some(d) = polygon_samples(r).into_iter().map(|p| scene.distance_to_terrain_m(p, 1.0).unwrap_or(1.0)).find(|&d| d > OFF_TERRAIN_M) {
            off_terrain.push(format!("region {}: a sample {d:.3} m from the terrain", r.id));
        }
    }
    Ok(CourseMeasurement { perception, reports, eval, off_terrain })
}

/// The regions of `regions` tilted at most `max_tilt_deg`.
pub fn walkable_only(regions: &PlanarRegions, max_tilt_deg: f64) -> Box<PlanarRegions> {
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    for r in &regions.regions[..regions.len as usize] {
        let [x, y, _, _] = r.world_pose_region.orientation_xyzw;
        // The region's z axis's world z: 1 - 2 (x^2 + y^2) for a unit quaternion.
        if (1.0 - 2.0 * (x * x + y * y)).clamp(-1.0, 1.0).acos().to_degrees() <= max_tilt_deg {
            out.regions[out.len as usize] = *r;
            out.len += 1;
        }
    }
    out
}

/// Points of a region's convex polygons in the world: the centroid, and each vertex and edge
/// midpoint pulled 1 cm towards it.
fn polygon_samples(r: &shared_types::PlanarRegion) -> Vec<[f64; 3]> {
    let Ok(pose) = isometry_of(&r.world_pose_region) else { return Vec::new() };
    let mut out = Vec::new();
    for poly in &r.polygons[..r.polygon_count as usize] {
        let v = &poly.vertices_region_m[..poly.len as usize];
        if v.is_empty() {
            continue;
        }
        let c = v.iter().fold([0.0f64; 2], |a, p| [a[0] + f64::from(p[0]), a[1] + f64::from(p[1])]).map(|s| s / v.len() as f64);
        let to_world = |x: f64, y: f64| (pose * nalgebra::Point3::new(x, y, 0.0)).coords.into();
        out.push(to_world(c[0], c[1]));
        let mids = (0..v.len()).map(|i| [0.5 * (v[i][0] + v[(i + 1) % v.len()][0]), 0.5 * (v[i][1] + v[(i + 1) % v.len()][1])]);
        for p in v.iter().copied().chain(mids) {
            let (dx, dy) = (c[0] - f64::from(p[0]), c[1] - f64::from(p[1]));
            let d = dx.hypot(dy).max(1e-9);
            let k = (0.01 / d).min(1.0);
            out.push(to_world(f64::from(p[0]) + dx * k, f64::from(p[1]) + dy * k));
        }
    }
    out
}

#[cfg(test)]
#[path = "perceive_height_map_tests.rs"]
mod height_map_tests;

#[cfg(test)]
mod tests {
    use super::{stance_region, STANCE_REGION_ID};
    use cairn_planner::regions::RegionMap;
    use nalgebra::{Vector2, Vector3};

    fn sample(r: shared_types::PlanarRegion) -> Box<shared_types::PlanarRegions> {
        let mut out: Box<shared_types::PlanarRegions> = bytemuck::zeroed_box();
        out.regions[0] = r;
        out.len = 1;
        out
    }

    #[test]
    fn the_stance_region_holds_every_foot_on_their_plane_with_the_margin_past_them() {
        // A stance turned 30 deg, on ground 0.1 m up rising 5 % along world x.
        let yaw = 30f64.to_radians();
        let rot = nalgebra::Rotation2::new(yaw);
        let feet = [[0.52, 0.275], [0.52, -0.275], [-0.52, 0.275], [-0.52, -0.275]].map(|[x, y]| {
            let p = Vector2::new(1.0, 2.0) + rot * Vector2::new(x, y);
            Vector3::new(p.x, p.y, 0.1 + 0.05 * p.x)
        });
        let r = stance_region(&feet, yaw, 0.1).expect("four feet make a plane");
        assert_eq!(r.id, STANCE_REGION_ID);
        let map = RegionMap::new(&sample(r));
        for f in &feet {
            let p = map.project(f.xy()).expect("a foot is on the region");
            assert!((p.point_world_m.z - f.z).abs() < 1e-5, "on the feet's plane: {} vs {}", p.point_world_m.z, f.z);
            assert!((p.distance_inside_m - 0.1).abs() < 1e-3, "the margin past each foot (x-y, on a 5 % slope): {}", p.distance_inside_m);
        }
        // 0.15 m ahead of the front feet, along the body: off the region.
        assert!(map.project(Vector2::new(1.0, 2.0) + rot * Vector2::new(0.67, 0.0)).is_none());
        assert!(map.project(Vector2::new(1.0, 2.0) + rot * Vector2::new(0.6, 0.0)).is_some());
    }

    #[test]
    fn no_stance_region_from_feet_that_make_no_plane_or_are_not_numbers() {
        let line = [0.0, 0.1, 0.2, 0.3].map(|x| Vector3::new(x, 0.0, 0.0));
        assert!(stance_region(&line, 0.0, 0.1).is_none(), "feet in a line");
        let mut feet = [[0.5, 0.3], [0.5, -0.3], [-0.5, 0.3], [-0.5, -0.3]].map(|[x, y]| Vector3::new(x, y, 0.0));
        assert!(stance_region(&feet, 0.0, f64::NAN).is_none());
        assert!(stance_region(&feet, 0.0, -0.1).is_none());
        feet[2].z = f64::NAN;
        assert!(stance_region(&feet, 0.0, 0.1).is_none());
    }
}
