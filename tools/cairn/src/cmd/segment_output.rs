//! `cairn segment`'s report: the cloud, the sweeps, the regions and the time per stage, as
//! tables or one JSON document with the same content.

use std::path::Path;

use cairn_perception::io::LoadedCloud;
use cairn_perception::offline::total_stage_us;
use cairn_perception::pipeline::{pose_of, Perception, Region, SweepReport};
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use shared_types::Pose;

use super::SensorPlacement;

/// The stages timed, in the pipeline's order.
pub const STAGES: [&str; 5] = ["filter", "integrate", "normals", "segment", "polygons"];

/// A pose as reported: position (m) and quaternion x, y, z, w.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseRow {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Orientation, quaternion x, y, z, w.
    pub orientation_xyzw: [f64; 4],
}

impl From<Pose> for PoseRow {
    fn from(p: Pose) -> Self {
        PoseRow { position_m: p.position_m, orientation_xyzw: p.orientation_xyzw }
    }
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct SegmentReport {
    /// The cloud read.
    pub cloud: CloudRow,
    /// Where the sensor's pose came from: `origin` (the default), `pose` or `viewpoint`.
    pub sensor_source: &'static str,
    /// The sensor's pose, the regions' frame.
    pub world_pose_sensor: PoseRow,
    /// Each sweep the cloud was cut into, in order.
    pub sweeps: Vec<SweepRow>,
    /// Wall time per stage over all sweeps, us, in the order of [`STAGES`].
    pub stage_us: [f64; 5],
    /// Their sum, us.
    pub total_us: f64,
    /// Occupied map cells at the end.
    pub map_cells: usize,
    /// The regions, the largest first.
    pub regions: Vec<RegionRow>,
}

/// The cloud as read.
#[derive(Debug, Clone, Serialize)]
pub struct CloudRow {
    /// The file.
    pub path: String,
    /// Format and encoding.
    pub format: String,
    /// Finite points read.
    pub points: usize,
    /// Non-finite points dropped by the reader.
    pub non_finite: usize,
    /// The PCD's VIEWPOINT, when it has one.
    pub viewpoint: Option<PoseRow>,
}

/// One sweep's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    /// Points in it.
    pub points: usize,
    /// Points integrated (the rest out of range).
    pub kept: usize,
    /// Occupied cells after it.
    pub map_cells: usize,
    /// Regions after it.
    pub regions: usize,
    /// Its wall time, us.
    pub total_us: f64,
}

/// One region.
#[derive(Debug, Clone, Serialize)]
pub struct RegionRow {
    /// Its id.
    pub id: u32,
    /// Its cells' centroid on its plane, m.
    pub centroid_m: [f64; 3],
    /// Unit normal, facing the sensor.
    pub normal: [f64; 3],
    /// Angle of the normal from +z or -z, whichever is nearer, deg (0 horizontal, 90 a wall).
    pub tilt_deg: f64,
    /// Area of the hull, m^2.
    pub area_m2: f64,
    /// Map cells in it.
    pub cells: usize,
    /// The region frame (origin the centroid, z the normal).
    pub world_pose_region: PoseRow,
    /// Concave hull, counter-clockwise about the normal, m.
    pub hull_m: Vec<[f64; 3]>,
    /// Convex polygons, m.
    pub polygons_m: Vec<Vec<[f64; 3]>>,
}

impl RegionRow {
    /// The row of `r`, its vertices taken out of the region frame.
    pub fn of(r: &Region) -> Self {
        let world = |v: &[f64; 2]| {
            let p = r.world_pose_region * Point3::new(v[0], v[1], 0.0);
            [p.x, p.y, p.z]
        };
        let c = r.world_pose_region.translation.vector;
        let n: Vector3<f64> = r.normal_world;
        RegionRow {
            id: r.id,
            centroid_m: [c.x, c.y, c.z],
            normal: [n.x, n.y, n.z],
            tilt_deg: n.z.abs().clamp(0.0, 1.0).acos().to_degrees(),
            area_m2: r.area_m2,
            cells: r.cells,
            world_pose_region: pose_of(&r.world_pose_region).into(),
            hull_m: r.hull_region_m.iter().map(world).collect(),
            polygons_m: r.polygons_region_m.iter().map(|p| p.iter().map(world).collect()).collect(),
        }
    }
}

impl SegmentReport {
    /// The report of a finished run.
    pub fn of(path: &Path, cloud: &LoadedCloud, placement: &SensorPlacement, perception: &Perception, reports: &[SweepReport]) -> Self {
        let stage_us = total_stage_us(reports);
        let mut regions: Vec<RegionRow> = perception.regions().into_iter().map(RegionRow::of).collect();
        regions.sort_by(|a, b| b.area_m2.total_cmp(&a.area_m2).then(a.id.cmp(&b.id)));
        SegmentReport {
            cloud: CloudRow { path: path.display().to_string(), format: format!("{:?}", cloud.format), points: cloud.points.len(), non_finite: cloud.non_finite, viewpoint: cloud.viewpoint.map(PoseRow::from) },
            sensor_source: placement.source,
            world_pose_sensor: pose_of(&placement.world_pose_sensor).into(),
            sweeps: reports.iter().map(|r| SweepRow { points: r.points_in, kept: r.points_kept, map_cells: r.map_cells, regions: r.regions, total_us: r.total_us() }).collect(),
            stage_us,
            total_us: stage_us.iter().sum(),
            map_cells: perception.map().len(),
            regions,
        }
    }

    /// The report as tables: the cloud and sweeps, the regions, the stages.
    pub fn to_table(&self) -> String {
        let c = &self.cloud;
        let [x, y, z] = self.world_pose_sensor.position_m;
        let mut out = format!("{}: {} points ({}), {} non-finite dropped; sensor at ({x:.3}, {y:.3}, {z:.3}) ({})\n", c.path, c.points, c.format, c.non_finite, self.sensor_source);
        let kept: usize = self.sweeps.iter().map(|s| s.kept).sum();
        let sizes: Vec<String> = self.sweeps.iter().map(|s| s.points.to_string()).collect();
        out.push_str(&format!("{} sweeps ({} points), {kept} points kept, {} map cells, {} regions\n\n", self.sweeps.len(), sizes.join(" + "), self.map_cells, self.regions.len()));
        out.push_str(&format!("{:>5} {:>25} {:>22} {:>6} {:>8} {:>6} {:>5} {:>5}\n", "id", "centroid x, y, z m", "normal x, y, z", "tilt", "area m2", "cells", "hull", "polys"));
        for r in &self.regions {
            let [cx, cy, cz] = r.centroid_m;
            let [nx, ny, nz] = r.normal;
            let centroid = format!("{cx:.3}, {cy:.3}, {cz:.3}");
            let normal = format!("{nx:.3}, {ny:.3}, {nz:.3}");
            out.push_str(&format!("{:>5} {centroid:>25} {normal:>22} {:>6.1} {:>8.3} {:>6} {:>5} {:>5}\n", r.id, r.tilt_deg, r.area_m2, r.cells, r.hull_m.len(), r.polygons_m.len()));
        }
        out.push_str(&format!("\n{:>10} {:>9}\n", "stage", "ms"));
        for (name, us) in STAGES.iter().zip(self.stage_us) {
            out.push_str(&format!("{name:>10} {:>9.2}\n", us / 1e3));
        }
        out.push_str(&format!("{:>10} {:>9.2}\n", "total", self.total_us / 1e3));
        out
    }
}
