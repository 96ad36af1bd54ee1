//! Perception outputs: LIDAR point clouds, planar regions and the height map.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Points per cloud.
pub const MAX_POINTS: usize = 65_536;
/// Planar regions per sample.
pub const MAX_REGIONS: usize = 256;
/// Vertices of a region's concave hull.
pub const MAX_HULL_VERTICES: usize = 128;
/// Convex polygons per region.
pub const MAX_CONVEX_POLYGONS: usize = 16;
/// Vertices per convex polygon.
pub const MAX_POLYGON_VERTICES: usize = 16;
/// Cells per side of the height map.
pub const HEIGHT_MAP_CELLS: usize = 128;
/// Largest coordinate accepted anywhere in the world, m.
pub const MAX_WORLD_COORD_M: f64 = 1.0e4;

/// A rigid pose: position and orientation (quaternion x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/Pose/v1")]
pub struct Pose {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Orientation, quaternion stored x, y, z, w.
    pub orientation_xyzw: [f64; 4],
}
crate::describe_struct!(Pose { position_m, orientation_xyzw });

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose { position_m: [0.0; 3], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };

    pub(crate) fn check(&self, c: &Check, field: &'static str) -> Result<(), SampleValidateError> {
        c.all_in_range(field, &self.position_m, -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        c.unit_quaternion(field, &self.orientation_xyzw)
    }
}

/// One 3D sweep of the spinning LIDAR.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/PointCloud/v1")]
pub struct PointCloud {
    /// Sample header.
    pub header: Header,
    /// Number of valid points.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Pose of the sensor frame in the world frame at the scan.
    pub world_pose_sensor: Pose,
    /// Points `[x, y, z, intensity]` in the sensor frame, m.
    pub points_sensor: [[f32; 4]; MAX_POINTS],
}
crate::describe_struct!(PointCloud { header, len, _pad, world_pose_sensor, points_sensor [len] });
crate::impl_sample!(PointCloud, "cairn/PointCloud/v1");

impl Validate for PointCloud {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("PointCloud");
        let n = c.len("len", self.len, MAX_POINTS)?;
        self.world_pose_sensor.check(&c, "world_pose_sensor")?;
        c.all_finite_f32("points_sensor", bytemuck::cast_slice(&self.points_sensor[..n]))
    }
}

/// A convex polygon in its region's plane frame.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/ConvexPolygon/v1")]
pub struct ConvexPolygon {
    /// Number of valid vertices.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Vertices `[x, y]` in the region frame, counter-clockwise, m.
    pub vertices_region_m: [[f32; 2]; MAX_POLYGON_VERTICES],
}
crate::describe_struct!(ConvexPolygon { len, _pad, vertices_region_m [len] });

/// A planar region: a plane, its concave hull and a convex decomposition of it.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/PlanarRegion/v1")]
pub struct PlanarRegion {
    /// Region id, stable across updates where the region is tracked.
    pub id: u32,
    /// Number of valid concave hull vertices.
    pub hull_len: u32,
    /// Number of valid convex polygons.
    pub polygon_count: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Region frame in the world: origin on the plane, z along the plane normal.
    pub world_pose_region: Pose,
    /// Concave hull vertices `[x, y]` in the region frame, m.
    pub hull_region_m: [[f32; 2]; MAX_HULL_VERTICES],
    /// Convex decomposition of the hull.
    pub polygons: [ConvexPolygon; MAX_CONVEX_POLYGONS],
}
crate::describe_struct!(PlanarRegion { id, hull_len, polygon_count, _pad, world_pose_region, hull_region_m [hull_len], polygons [polygon_count] });

/// The planar regions perception currently sees.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/PlanarRegions/v1")]
pub struct PlanarRegions {
    /// Sample header.
    pub header: Header,
    /// Number of valid regions.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Regions.
    pub regions: [PlanarRegion; MAX_REGIONS],
}
crate::describe_struct!(PlanarRegions { header, len, _pad, regions [len] });
crate::impl_sample!(PlanarRegions, "cairn/PlanarRegions/v1");

impl Validate for PlanarRegions {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("PlanarRegions");
        let n = c.len("len", self.len, MAX_REGIONS)?;
        for r in &self.regions[..n] {
            r.world_pose_region.check(&c, "regions.world_pose_region")?;
            let h = c.len("regions.hull_len", r.hull_len, MAX_HULL_VERTICES)?;
            c.all_finite_f32("regions.hull_region_m", bytemuck::cast_slice(&r.hull_region_m[..h]))?;
            let p = c.len("regions.polygon_count", r.polygon_count, MAX_CONVEX_POLYGONS)?;
            for poly in &r.polygons[..p] {
                let v = c.len("regions.polygons.len", poly.len, MAX_POLYGON_VERTICES)?;
                c.all_finite_f32("regions.polygons.vertices_region_m", bytemuck::cast_slice(&poly.vertices_region_m[..v]))?;
            }
        }
        Ok(())
    }
}

/// A fixed grid of terrain heights around the robot, with a foothold score per cell.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/HeightMap/v1")]
pub struct HeightMap {
    /// Sample header.
    pub header: Header,
    /// World x, y of the grid centre, m.
    pub center_world_m: [f64; 2],
    /// Cell edge length, m.
    pub resolution_m: f64,
    /// Cell heights in the world frame, row-major (x fastest), m; meaningful where `known` is 1.
    pub height_world_m: [f32; HEIGHT_MAP_CELLS * HEIGHT_MAP_CELLS],
    /// Foothold score per cell, 0 (unusable) to 1 (ideal).
    pub foothold_score: [f32; HEIGHT_MAP_CELLS * HEIGHT_MAP_CELLS],
    /// 1 where the cell has been observed.
    pub known: [u8; HEIGHT_MAP_CELLS * HEIGHT_MAP_CELLS],
}
crate::describe_struct!(HeightMap { header, center_world_m, resolution_m, height_world_m, foothold_score, known });
crate::impl_sample!(HeightMap, "cairn/HeightMap/v1");

impl Validate for HeightMap {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("HeightMap");
        c.all_in_range("center_world_m", &self.center_world_m, -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        c.range("resolution_m", self.resolution_m, 1e-3, 10.0)?;
        for i in 0..self.known.len() {
            if self.known[i] != 0 {
                c.range("height_world_m", f64::from(self.height_world_m[i]), -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)
                    .map_err(|e| SampleValidateError { index: Some(i), ..e })?;
                c.range("foothold_score", f64::from(self.foothold_score[i]), 0.0, 1.0)
                    .map_err(|e| SampleValidateError { index: Some(i), ..e })?;
            }
        }
        Ok(())
    }
}

/// Stages of the perception pipeline, in the order they run; indexes
/// [`PerceptionStatus::stage_latency_us`].
pub const PERCEPTION_STAGES: [&str; 7] = ["filter", "integrate", "normals", "segment", "polygons", "height_map", "total"];

/// Perception's health and timing, one sample per processed sweep (and per rejected one).
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/PerceptionStatus/v2")]
pub struct PerceptionStatus {
    /// Sample header.
    pub header: Header,
    /// Stamp of the sweep this status is about, ns.
    pub cloud_stamp_ns: u64,
    /// Sweeps integrated since start.
    pub sweeps_integrated: u64,
    /// Sweeps rejected since start (invalid sample, no pose for the stamp).
    pub sweeps_rejected: u64,
    /// Sweeps integrated per second over the last few, Hz.
    pub rate_hz: f64,
    /// Wall time of each stage for this sweep, us, in the order of [`PERCEPTION_STAGES`].
    pub stage_latency_us: [f64; 7],
    /// The map's offset from the estimator's frame after this sweep (map = estimator +
    /// offset), m: the estimator's drift the scan-to-map registration has corrected since the
    /// first sweep.
    pub map_offset_m: [f64; 3],
    /// Points in the sweep.
    pub points_in: u32,
    /// Points kept by the filters.
    pub points_kept: u32,
    /// Occupied map cells after integration.
    pub map_cells: u32,
    /// Cells whose normal was recomputed this sweep.
    pub cells_updated: u32,
    /// Cells evicted to keep the map within capacity, this sweep.
    pub cells_evicted: u32,
    /// Planar regions published.
    pub regions: u32,
    /// Regions re-polygonised this sweep (the others were unchanged).
    pub regions_updated: u32,
    /// 1 when this sweep was rejected; `error` says why.
    pub rejected: u32,
    /// Points of this sweep the registration matched to the map.
    pub registration_matched: u32,
    /// Why the registration kept the offset: 0 it moved or agreed, 1 not run (off, or the
    /// first sweep), 2 too few matches, 3 a step too large.
    pub registration_refused: u32,
    /// Why the last sweep was rejected, empty when it was not.
    pub error: [u8; 96],
}
crate::describe_struct!(PerceptionStatus { header, cloud_stamp_ns, sweeps_integrated, sweeps_rejected, rate_hz, stage_latency_us, map_offset_m, points_in, points_kept, map_cells, cells_updated, cells_evicted, regions, regions_updated, rejected, registration_matched, registration_refused, error (text) });
crate::impl_sample!(PerceptionStatus, "cairn/PerceptionStatus/v2");

impl Validate for PerceptionStatus {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("PerceptionStatus");
        c.all_finite("stage_latency_us", &self.stage_latency_us)?;
        c.all_finite("rate_hz", &[self.rate_hz])?;
        c.all_finite("map_offset_m", &self.map_offset_m)?;
        c.text("error", &self.error)
    }
}
