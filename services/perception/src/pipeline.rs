//! The REA pipeline end to end: a sweep is checked, filtered, registered with the map
//! ([`crate::localise`]), integrated into the cell map, and only what it changed is refitted,
//! regrown and polygonised; the regions and the height map are read out into their samples,
//! moved from the map's frame into the estimator's by the registration's offset.
//!
//! Owns the map, the registration, the segmentation and each region's polygons. A region's outline is drawn
//! through its cells that lie on its plane within three medians of their distances and have at
//! least half the segmentation's core count of its cells around them (a stray return at an
//! edge stretches no hull), and grown by half a cell: it runs
//! through the outer cells' means, half a cell inside the surface. Never reads the clock except to
//! time its stages for the status sample.

use std::time::Instant;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use shared_types::{ConvexPolygon, HeightMap, PlanarRegion, PlanarRegions, Pose, MAX_POINTS, MAX_REGIONS, MAX_WORLD_COORD_M};

use crate::cell_map::CellMap;
use crate::config::{PerceptionConfig, PerceptionConfigError};
use crate::filter::{filter_sweep, Body, FilterCounts};
use crate::height_map::build_height_map;
use crate::localise::{Localiser, Registration, RegistrationRefused};
use crate::normals::{median_band, update_normals};
use crate::polygon::polygonise;
use crate::segment::{Segment, Segmentation};

/// A region's outline passes through its cells within this many medians of their distances
/// from its plane (about two standard deviations of Gaussian noise)...
const OUTLINE_BAND_MEDIANS: f64 = 3.0;
/// ...and never narrower than this, m.
const MIN_OUTLINE_BAND_M: f64 = 0.006;

/// One sweep as the pipeline takes it.
#[derive(Debug, Clone, Copy)]
pub struct Sweep<'a> {
    /// Points `[x, y, z, intensity]` in the sensor frame, m.
    pub points_sensor: &'a [[f32; 4]],
    /// The points keep the scanner's order (the mixed-return filter needs it).
    pub ordered: bool,
    /// The sensor's pose in the world when the sweep was taken (the estimator's, not truth).
    pub world_pose_sensor: Isometry3<f64>,
    /// The robot, to drop its own returns; `None` for clouds from elsewhere.
    pub body: Option<Body>,
    /// Register the sweep with the map before integrating it ([`crate::localise`]); false
    /// when the pose is exact, as for the chunks of one offline cloud.
    pub register: bool,
}

/// Why a sweep was rejected; the map is left as it was.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// No points.
    #[error("the sweep has no points")]
    Empty,
    /// More points than a sample holds.
    #[error("the sweep has {len} points, over the capacity of {max}")]
    OverCapacity {
        /// Points given.
        len: usize,
        /// Most accepted.
        max: usize,
    },
    /// A point with a NaN or infinite coordinate.
    #[error("point {index} is not finite: {point:?}")]
    NonFinitePoint {
        /// Its index.
        index: usize,
        /// Its value.
        point: [f32; 4],
    },
    /// The sensor pose is unusable.
    #[error("the sensor pose: {0}")]
    Pose(#[from] PoseError),
}

/// Why a pose cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    /// A NaN or infinite number.
    #[error("not finite")]
    NonFinite,
    /// The quaternion's norm is not 1.
    #[error("the quaternion (x, y, z, w) has norm {norm}, not 1")]
    NotUnitQuaternion {
        /// Its norm.
        norm: f64,
    },
    /// A position beyond any world coordinate.
    #[error("position {position_m:?} beyond {MAX_WORLD_COORD_M} m")]
    OutOfWorld {
        /// The position.
        position_m: [f64; 3],
    },
}

/// `pose` (quaternion x, y, z, w) as an isometry, checked: finite, unit within 1e-3 (as the
/// samples' validation), inside the world.
pub fn isometry_of(pose: &Pose) -> Result<Isometry3<f64>, PoseError> {
    let q = pose.orientation_xyzw;
    if !pose.position_m.iter().chain(q.iter()).all(|v| v.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(PoseError::NotUnitQuaternion { norm });
    }
    if pose.position_m.iter().any(|v| v.abs() > MAX_WORLD_COORD_M) {
        return Err(PoseError::OutOfWorld { position_m: pose.position_m });
    }
    let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
    Ok(Isometry3::from_parts(Vector3::from(pose.position_m).into(), rotation))
}

/// `iso` as a sample pose (quaternion stored x, y, z, w).
pub fn pose_of(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion().coords;
    Pose { position_m: iso.translation.vector.into(), orientation_xyzw: [q.x, q.y, q.z, q.w] }
}

/// A region as published: its frame, concave hull and convex polygons in that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Stable id.
    pub id: u32,
    /// Region frame in the world: origin at the cells' centroid on the plane, z along the
    /// normal (the smallest rotation taking world z to it, as IHMC's regions).
    pub world_pose_region: Isometry3<f64>,
    /// Unit normal, world frame.
    pub normal_world: Vector3<f64>,
    /// Concave hull, counter-clockwise, region frame, m.
    pub hull_region_m: Vec<[f64; 2]>,
    /// Convex polygons, counter-clockwise, region frame, m.
    pub polygons_region_m: Vec<Vec<[f64; 2]>>,
    /// Area of the hull, m^2.
    pub area_m2: f64,
    /// Cells in the region.
    pub cells: usize,
}

/// Stages timed, in the order of `shared_types::PERCEPTION_STAGES` less the height map.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SweepReport {
    /// Wall time of filter, integrate (registration and insertion), normals, segment and
    /// polygons, us.
    pub stage_us: [f64; 5],
    /// The sweep's registration with the map.
    pub registration: Registration,
    /// The map's offset from the estimator's frame after the sweep, m.
    pub map_offset_m: [f64; 3],
    /// Points in the sweep.
    pub points_in: usize,
    /// Points integrated.
    pub points_kept: usize,
    /// What each filter dropped.
    pub dropped: FilterCounts,
    /// Occupied cells after the sweep.
    pub map_cells: usize,
    /// Cells refitted.
    pub cells_updated: usize,
    /// Cells evicted.
    pub cells_evicted: usize,
    /// Regions after the sweep.
    pub regions: usize,
    /// Regions regrown and polygonised.
    pub regions_updated: usize,
    /// Regrown regions that could not be polygonised (degenerate), left out.
    pub regions_degenerate: usize,
}

impl SweepReport {
    /// Total wall time, us.
    pub fn total_us(&self) -> f64 {
        self.stage_us.iter().sum()
    }
}

/// The pipeline's state.
pub struct Perception {
    config: PerceptionConfig,
    map: CellMap,
    localiser: Localiser,
    segmentation: Segmentation,
    regions: Vec<Option<Region>>,
    points_world: Vec<Vector3<f32>>,
    refitted: Vec<u32>,
    sensor_world_m: Vector3<f64>,
}

impl Perception {
    /// An empty model with `config` (validated here).
    pub fn new(config: &PerceptionConfig) -> Result<Self, PerceptionConfigError> {
        config.validate()?;
        Ok(Self {
            config: config.clone(),
            map: CellMap::new(&config.map),
            localiser: Localiser::new(&config.localise),
            segmentation: Segmentation::new(),
            regions: Vec::new(),
            points_world: Vec::with_capacity(MAX_POINTS),
            refitted: Vec::new(),
            sensor_world_m: Vector3::zeros(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &PerceptionConfig {
        &self.config
    }

    /// The cell map.
    pub fn map(&self) -> &CellMap {
        &self.map
    }

    /// The map's offset from the estimator's frame (map = estimator + offset), m: what the
    /// registration has corrected of the estimator's drift since the first sweep.
    pub fn map_offset_m(&self) -> Vector3<f64> {
        self.localiser.offset_m()
    }

    /// Where the last sweep was taken from, map frame, m.
    pub fn sensor_world_m(&self) -> Vector3<f64> {
        self.sensor_world_m
    }

    /// Checks, filters and integrates one sweep and updates the regions it changed.
    pub fn process(&mut self, sweep: &Sweep) -> Result<SweepReport, SweepError> {
        check_sweep(sweep)?;
        let mut report = SweepReport { points_in: sweep.points_sensor.len(), ..SweepReport::default() };
        let mut t = Instant::now();
        let mut lap = |stage: usize, report: &mut SweepReport| {
            report.stage_us[stage] = t.elapsed().as_secs_f64() * 1e6;
            t = Instant::now();
        };
        self.points_world.clear();
        report.dropped = filter_sweep(&self.config.filter, sweep.points_sensor, sweep.ordered, &sweep.world_pose_sensor, sweep.body.as_ref(), &mut self.points_world);
        report.points_kept = self.points_world.len();
        lap(0, &mut report);
        if sweep.register {
            report.registration = self.localiser.register(&self.map, &self.points_world);
        } else {
            report.registration.refused = Some(RegistrationRefused::NotRun);
        }
        let offset = self.localiser.offset_m();
        report.map_offset_m = offset.into();
        let shift = offset.cast::<f32>();
        for p in &mut self.points_world {
            *p += shift;
        }
        self.sensor_world_m = sweep.world_pose_sensor.translation.vector + offset;
        let counts = self.map.integrate(&self.points_world, &self.sensor_world_m);
        report.cells_evicted = counts.evicted;
        report.map_cells = self.map.len();
        lap(1, &mut report);
        let changed = self.map.take_changed();
        let normals = update_normals(&mut self.map, &changed, &self.sensor_world_m, &self.config.normals, &mut self.refitted);
        report.cells_updated = normals.fitted;
        lap(2, &mut report);
        let update = self.segmentation.update(&mut self.map, &self.refitted, &self.config.segmentation);
        lap(3, &mut report);
        for &slot in &update.removed {
            if let Some(r) = self.regions.get_mut(slot as usize) {
                *r = None;
            }
        }
        for &slot in &update.regrown {
            let region = self.segmentation.region(slot).and_then(|seg| self.polygonise(slot, seg));
            report.regions_degenerate += usize::from(region.is_none());
            if self.regions.len() <= slot as usize {
                self.regions.resize(slot as usize + 1, None);
            }
            self.regions[slot as usize] = region;
        }
        report.regions_updated = update.regrown.len();
        report.regions = self.regions.iter().flatten().count();
        lap(4, &mut report);
        Ok(report)
    }

    /// The region frame, hull and polygons of `seg`; `None` when its points are degenerate.
    fn polygonise(&self, slot: u32, seg: &Segment) -> Option<Region> {
        let normal = seg.plane.normal;
        let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &normal).unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
        let origin = seg.plane.centroid;
        let world_pose_region = Isometry3::from_parts(origin.into(), rotation);
        let inv = world_pose_region.inverse();
        // A cell off the region's plane by more than its cells' own spread, or with few of its
        // region around it, is a stray return at an edge (a mixed one that lay near one
        // surface): it stays in the region, but does not stretch the outline over the gap.
        let mut around = Vec::new();
        let radius = self.config.segmentation.radius_m as f32;
        let min_around = self.config.segmentation.min_core_neighbours.div_ceil(2);
        let off = |c: u32| seg.plane.distance(&self.map.cell(c).mean_world_m.cast()).abs();
        let mut dist: Vec<f64> = seg.cells.iter().map(|&c| off(c)).collect();
        let band = median_band(&mut dist, OUTLINE_BAND_MEDIANS, MIN_OUTLINE_BAND_M)?;
        let points: Vec<[f64; 2]> = seg
            .cells
            .iter()
            .filter(|&&c| {
                self.map.neighbours(&self.map.cell(c).mean_world_m, radius, &mut around);
                off(c) <= band && around.iter().filter(|&&j| self.map.cell(j).region == slot).count() >= min_around
            })
            .map(|&c| {
                let p = inv * Point3::from(self.map.cell(c).mean_world_m.cast::<f64>());
                [p.x, p.y]
            })
            .collect();
        let shape = polygonise(&points, &self.config.polygon).ok()?;
        // The hull runs through the outer cells' means, which lie inside the surface those
        // cells stand for: half a cell in, on average, at an edge.
        let grow = self.config.map.resolution_m / 2.0;
        let polygons_region_m = shape.polygons.iter().map(|p| dilate(p, grow)).collect();
        Some(Region { id: seg.id, world_pose_region, normal_world: normal, hull_region_m: dilate(&shape.hull, grow), polygons_region_m, area_m2: shape.area_m2, cells: seg.cells.len() })
    }

    /// The regions, by id, in the map's frame.
    pub fn regions(&self) -> Vec<&Region> {
        let mut out: Vec<&Region> = self.regions.iter().flatten().collect();
        out.sort_unstable_by_key(|r| r.id);
        out
    }

    /// Writes the regions into `out` in the estimator's frame (its header is the caller's), the
    /// largest first when there are more than a sample holds; returns how many were left out.
    pub fn write_regions(&self, out: &mut PlanarRegions) -> usize {
        let mut regions = self.regions();
        let left_out = regions.len().saturating_sub(MAX_REGIONS);
        if left_out > 0 {
            regions.sort_by(|a, b| b.area_m2.total_cmp(&a.area_m2).then(a.id.cmp(&b.id)));
            regions.truncate(MAX_REGIONS);
            regions.sort_unstable_by_key(|r| r.id);
        }
        out.len = regions.len() as u32;
        let to_estimator = -self.localiser.offset_m();
        for (dst, r) in out.regions.iter_mut().zip(&regions) {
            write_region(r, &to_estimator, dst);
        }
        left_out
    }

    /// Fills `out` with the height map around `center_world_m`, both in the estimator's frame
    /// (header left to the caller).
    pub fn write_height_map(&self, center_world_m: [f64; 2], out: &mut HeightMap) {
        build_height_map(&self.map, center_world_m, &-self.localiser.offset_m(), &self.config.height_map, out);
    }
}

/// `polygon` (counter-clockwise) with every edge moved `d` outward: each vertex along the
/// bisector of its two edges' outward normals, at most `3 d` (a sharp spike is blunted).
pub fn dilate(polygon: &[[f64; 2]], d: f64) -> Vec<[f64; 2]> {
    let n = polygon.len();
    if n < 3 {
        return polygon.to_vec();
    }
    let normal = |i: usize| {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy).max(1e-12);
        [dy / len, -dx / len]
    };
    (0..n)
        .map(|i| {
            let (p, q) = (normal((i + n - 1) % n), normal(i));
            let k = d / (1.0 + p[0] * q[0] + p[1] * q[1]).max(1e-9);
            let (mx, my) = ((p[0] + q[0]) * k, (p[1] + q[1]) * k);
            let len = mx.hypot(my);
            let cap = if len > 3.0 * d { 3.0 * d / len } else { 1.0 };
            [polygon[i][0] + mx * cap, polygon[i][1] + my * cap]
        })
        .collect()
}

fn check_sweep(sweep: &Sweep) -> Result<(), SweepError> {
    let n = sweep.points_sensor.len();
    if n == 0 {
        return Err(SweepError::Empty);
    }
    if n > MAX_POINTS {
        return Err(SweepError::OverCapacity { len: n, max: MAX_POINTS });
    }
    if let Some(index) = sweep.points_sensor.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(SweepError::NonFinitePoint { index, point: sweep.points_sensor[index] });
    }
    let iso = &sweep.world_pose_sensor;
    isometry_of(&pose_of(iso))?;
    if let Some(b) = &sweep.body {
        isometry_of(&pose_of(&b.world_pose_base))?;
        if !b.feet_world_m.iter().all(|f| f.iter().all(|v| v.is_finite())) {
            return Err(PoseError::NonFinite.into());
        }
    }
    Ok(())
}

/// Writes `r` moved by `shift_m` (the map's frame into the estimator's).
fn write_region(r: &Region, shift_m: &Vector3<f64>, dst: &mut PlanarRegion) {
    *dst = bytemuck::Zeroable::zeroed();
    dst.id = r.id;
    dst.world_pose_region = pose_of(&(nalgebra::Translation3::from(*shift_m) * r.world_pose_region));
    let hull = &r.hull_region_m[..r.hull_region_m.len().min(dst.hull_region_m.len())];
    dst.hull_len = hull.len() as u32;
    for (d, v) in dst.hull_region_m.iter_mut().zip(hull) {
        *d = [v[0] as f32, v[1] as f32];
    }
    let polys = &r.polygons_region_m[..r.polygons_region_m.len().min(dst.polygons.len())];
    dst.polygon_count = polys.len() as u32;
    for (d, p) in dst.polygons.iter_mut().zip(polys) {
        write_polygon(p, d);
    }
}

fn write_polygon(p: &[[f64; 2]], d: &mut ConvexPolygon) {
    let p = &p[..p.len().min(d.vertices_region_m.len())];
    d.len = p.len() as u32;
    for (dv, v) in d.vertices_region_m.iter_mut().zip(p) {
        *dv = [v[0] as f32, v[1] as f32];
    }
}

#[cfg(test)]
#[path = "pipeline_tests.rs"]
mod tests;
