//! `cairn segment --cloud FILE [--config perception.toml] [--json] [--png OUT] [--pose
//! X,Y,Z,QX,QY,QZ,QW | --viewpoint]`: a recorded cloud (`.pcd`, `.ply`, `.xyz`) through the
//! perception pipeline once, offline; prints the planar regions found and the time per stage.
//!
//! Owns the command: reading the cloud (`cairn_perception::io::read_cloud`, which drops and
//! counts non-finite points), placing the sensor, the run (`cairn_perception::offline`, sweeps
//! of at most `shared_types::MAX_POINTS` in file order, said on stderr), the report
//! ([`output`]) and the picture (`super::plan_draw::render_regions`).
//!
//! **Where the points were seen from.** The pipeline measures the range filter's distances
//! from the sensor, turns each normal to face it and drops cells over `map.max_distance_m`
//! from it, so the sensor's pose matters though it moves no point:
//! - by default the points are in the cloud's frame with the sensor at its origin (a cloud in
//!   its camera's frame: the table scene);
//! - `--pose`: the sensor's pose in the cloud's frame, the points left where the file has them
//!   (a cloud in a world or odometry frame, or a map fused from many views: give a pose above
//!   and before the terrain, as it would be seen);
//! - `--viewpoint`: the PCD `VIEWPOINT` as PCL and `cairn echo --save` write it: the points
//!   are in the sensor frame and the viewpoint is the sensor's pose in the world; regions are
//!   reported in that world.
//!
//! Regions are printed in the cloud's frame (the viewpoint's world with `--viewpoint`), the
//! largest first.
//!
//! **Exit codes** (the workspace README's rule): 2 for bad input (a missing file, an unknown
//! extension, a malformed file, a cloud with no finite point, `--viewpoint` on a file without
//! one, a bad `--pose` or config, a point the pipeline refuses); 1 when the picture cannot be
//! written.

use std::path::{Path, PathBuf};
use std::time::Instant;

use cairn_perception::config::PerceptionConfig;
use cairn_perception::io::{read_cloud, LoadedCloud};
use cairn_perception::offline::{chunk_count, process_cloud};
use cairn_perception::pipeline::{isometry_of, Perception};
use nalgebra::{Isometry3, Point3};
use shared_types::{PlanarRegions, Pose, MAX_POINTS};

use super::plan_draw::{render_regions, PlanDrawConfig, PlanDrawError};

#[path = "segment_output.rs"]
pub mod output;

/// Arguments of `cairn segment`.
#[derive(clap::Args, Debug)]
pub struct SegmentArgs {
    /// The cloud: `.pcd` (ascii, binary, binary_compressed), `.ply` or `.xyz`.
    #[arg(long, value_name = "FILE")]
    pub cloud: PathBuf,
    /// The pipeline's settings (default: its defaults, as `services/perception/perception.toml`).
    #[arg(long, value_name = "perception.toml")]
    pub config: Option<PathBuf>,
    /// Print the report as JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Draw the regions from above to this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// The sensor's pose in the cloud's frame, x, y, z (m) and quaternion x, y, z, w; the points
    /// stay where the file has them (a cloud in a world or odometry frame). Default: the sensor
    /// at the cloud's origin.
    #[arg(long, value_name = "X,Y,Z,QX,QY,QZ,QW", allow_hyphen_values = true, value_parser = parse_sensor_pose, conflicts_with = "viewpoint")]
    pub pose: Option<SensorPoseArg>,
    /// Take the PCD's `VIEWPOINT` as the sensor's pose in the world and the points as in the
    /// sensor frame (as PCL and `cairn echo --save` write it); regions come out in that world.
    #[arg(long)]
    pub viewpoint: bool,
}

/// A sensor pose from the command line, checked as the pipeline checks one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPoseArg(pub Pose);

fn parse_sensor_pose(text: &str) -> Result<SensorPoseArg, String> {
    let values: Vec<f64> = text.split(',').map(str::trim).map_while(|p| p.parse().ok()).collect();
    if text.split(',').count() != 7 || values.len() != 7 {
        return Err(format!("`{text}` is not X,Y,Z,QX,QY,QZ,QW (seven numbers: position m, unit quaternion)"));
    }
    let pose = Pose { position_m: [values[0], values[1], values[2]], orientation_xyzw: [values[3], values[4], values[5], values[6]] };
    isometry_of(&pose).map_err(|e| format!("`{text}`: {e}"))?;
    Ok(SensorPoseArg(pose))
}

/// Bad input to `cairn segment` (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum SegmentInputError {
    /// The file holds no finite point.
    #[error("{}: no finite point in the cloud ({non_finite} non-finite dropped)", .path.display())]
    EmptyCloud {
        /// The file.
        path: PathBuf,
        /// Points dropped as NaN or infinite.
        non_finite: usize,
    },
    /// `--viewpoint` on a file that has none (PLY, XYZ).
    #[error("{}: --viewpoint, but the file has no VIEWPOINT (only PCD files carry one); give --pose", .path.display())]
    NoViewpoint {
        /// The file.
        path: PathBuf,
    },
    /// The file's viewpoint is not a usable pose.
    #[error("{}: its VIEWPOINT: {source}", .path.display())]
    BadViewpoint {
        /// The file.
        path: PathBuf,
        /// Why.
        source: cairn_perception::pipeline::PoseError,
    },
}

/// The picture could not be written: a failure of the run (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("--png: {0}")]
pub struct SegmentPngError(#[from] pub PlanDrawError);

/// Where the sensor was put, and from what.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPlacement {
    /// `origin`, `pose` or `viewpoint`.
    pub source: &'static str,
    /// The sensor's pose in the frame the regions are reported in.
    pub world_pose_sensor: Isometry3<f64>,
}

/// Runs `cairn segment`.
pub fn run(args: SegmentArgs) -> anyhow::Result<()> {
    let config = match &args.config {
        Some(path) => PerceptionConfig::load(path)?,
        None => PerceptionConfig::default(),
    };
    eprintln!("reading {}", args.cloud.display());
    let started = Instant::now();
    let cloud = read_cloud(&args.cloud)?;
    eprintln!("read {} points ({:?}), {} non-finite dropped, in {:.0} ms", cloud.points.len(), cloud.format, cloud.non_finite, started.elapsed().as_secs_f64() * 1e3);
    if cloud.points.is_empty() {
        return Err(SegmentInputError::EmptyCloud { path: args.cloud.clone(), non_finite: cloud.non_finite }.into());
    }
    let (placement, points_world_m) = place(&args, &cloud)?;
    let chunks = chunk_count(points_world_m.len());
    if chunks > 1 {
        eprintln!("{} points are over a sweep's {MAX_POINTS}: processing them as {chunks} sweeps in file order", points_world_m.len());
    }
    let mut perception = Perception::new(&config)?;
    let points = points_world_m.len();
    let reports = process_cloud(&mut perception, &points_world_m, &placement.world_pose_sensor, |chunk, of| {
        let first = chunk * MAX_POINTS;
        eprintln!("sweep {}/{of}: points {first}..{}", chunk + 1, (first + MAX_POINTS).min(points));
    })?;
    let report = output::SegmentReport::of(&args.cloud, &cloud, &placement, &perception, &reports);
    if let Some(png) = &args.png {
        draw(&perception, png)?;
        eprintln!("drew {}", png.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_table());
    }
    Ok(())
}

/// The sensor's placement and the points in the frame the regions are reported in.
fn place(args: &SegmentArgs, cloud: &LoadedCloud) -> Result<(SensorPlacement, Vec<[f32; 3]>), SegmentInputError> {
    if let Some(SensorPoseArg(pose)) = args.pose {
        // Checked when parsed.
        let world_pose_sensor = isometry_of(&pose).unwrap_or_else(|_| Isometry3::identity());
        return Ok((SensorPlacement { source: "pose", world_pose_sensor }, cloud.points.clone()));
    }
    if !args.viewpoint {
        return Ok((SensorPlacement { source: "origin", world_pose_sensor: Isometry3::identity() }, cloud.points.clone()));
    }
    let view = cloud.viewpoint.ok_or_else(|| SegmentInputError::NoViewpoint { path: args.cloud.clone() })?;
    let world_pose_sensor = isometry_of(&view).map_err(|source| SegmentInputError::BadViewpoint { path: args.cloud.clone(), source })?;
    let points = cloud
        .points
        .iter()
        .map(|p| {
            let q = world_pose_sensor * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    Ok((SensorPlacement { source: "viewpoint", world_pose_sensor }, points))
}

/// The regions from above, the view just around them.
fn draw(perception: &Perception, path: &Path) -> Result<(), SegmentPngError> {
    let mut regions: Box<PlanarRegions> = bytemuck::zeroed_box();
    let left_out = perception.write_regions(&mut regions);
    if left_out > 0 {
        eprintln!("--png: {left_out} smallest regions left out (a sample holds {})", shared_types::MAX_REGIONS);
    }
    let config = PlanDrawConfig { context_m: 0.1, ..PlanDrawConfig::default() };
    render_regions(&regions, &config)?.write_png(path)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sensor_pose_is_seven_numbers_with_a_unit_quaternion() {
        let p = parse_sensor_pose("1, -0.5,3,0,0,0,1").unwrap();
        assert_eq!(p.0.position_m, [1.0, -0.5, 3.0]);
        for bad in ["1,2,3", "1,2,3,0,0,0,1,0", "1,2,x,0,0,0,1", "1,2,3,0,0,0,2", "nan,0,0,0,0,0,1"] {
            let e = parse_sensor_pose(bad).unwrap_err();
            assert!(e.contains(bad), "{bad}: {e}");
        }
        assert!(parse_sensor_pose("1,2,3,0,0,0,2").unwrap_err().contains("norm 2"));
    }

    #[test]
    fn the_table_lists_each_region_and_every_stage() {
        // A 1.2 m floor 1 m under the sensor, in the middle of each 2 cm cell.
        let points: Vec<[f32; 3]> = (0..3600).map(|i| [(i % 60) as f32 * 0.02 - 0.59, (i / 60) as f32 * 0.02 - 0.59, -1.0]).collect();
        let cloud = LoadedCloud { points, non_finite: 7, viewpoint: None, format: cairn_perception::io::CloudFormat::Xyz };
        let args = SegmentArgs { cloud: "floor.xyz".into(), config: None, json: false, png: None, pose: None, viewpoint: false };
        let (placement, points) = place(&args, &cloud).unwrap();
        let mut perception = Perception::new(&PerceptionConfig::default()).unwrap();
        let reports = process_cloud(&mut perception, &points, &placement.world_pose_sensor, |_, _| {}).unwrap();
        let report = output::SegmentReport::of(&args.cloud, &cloud, &placement, &perception, &reports);
        assert_eq!(report.regions.len(), 1);
        let r = &report.regions[0];
        assert!(r.tilt_deg < 0.1 && (r.centroid_m[2] + 1.0).abs() < 1e-4 && (r.area_m2 - 1.44).abs() < 0.05, "{r:?}");
        assert!(r.hull_m.iter().all(|v| (v[2] + 1.0).abs() < 1e-4), "the hull in the cloud's frame");
        let table = report.to_table();
        assert!(table.starts_with("floor.xyz: 3600 points (Xyz), 7 non-finite dropped; sensor at (0.000, 0.000, 0.000) (origin)"), "{table}");
        let row = table.lines().skip_while(|l| !l.trim_start().starts_with("id ")).nth(1).unwrap_or_else(|| panic!("{table}"));
        assert!(row.trim_start().starts_with(&format!("{} ", r.id)), "{row}");
        assert!(row.contains("0.000, 0.000, 1.000") && row.contains(&format!("{:.3}", r.area_m2)), "{row}");
        for stage in output::STAGES.iter().chain(&["total"]) {
            assert!(table.lines().any(|l| l.trim_start().starts_with(stage)), "{stage}: {table}");
        }
        assert!(matches!(place(&SegmentArgs { viewpoint: true, ..args }, &cloud), Err(SegmentInputError::NoViewpoint { .. })));
    }
}
