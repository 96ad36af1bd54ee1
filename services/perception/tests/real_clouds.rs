//! The pipeline on real recorded clouds (`tests/data/clouds`, see its README), with its default
//! settings, each cloud through [`process_cloud`] as `cairn segment` runs it.
//!
//! **anymal_stairs_06.pcd** is not one depth image: its x and y lie on a 2 cm grid and every
//! point is there six times (18 323 distinct points of 107 772), the vertices of a triangulated
//! elevation map fused from the robot's depth camera as it climbed, in the odometry frame. It
//! is 2.5-D: the risers and the side wall are no vertical faces of points, only cells stepping
//! up. No single sensor pose took it, and its PCD `VIEWPOINT` is the identity (PCL's default):
//! the odometry origin, under every surface, so every normal would face down (tested below).
//! It is processed as seen from [`STAIRS_VIEW`], 3 m up over the near edge: above every
//! surface, 1.2 to 5.0 m from every point, so the filter's default 0.3-8 m range and the map's
//! 8 m horizontal reach keep all of it and nothing needs another setting.
//!
//! The truth, measured here with numpy on the file's distinct points (independent of the
//! crate): each level's core, 2 to 4 cm inside its edges in x and the well-seen middle band
//! y 0.3-1.1 m, its median z. The surfaces are not flat: a least-squares plane through each
//! core tilts 1.2 to 3.4 deg (the treads rise 4-6 cm a metre in x), the landing drops 3 cm
//! toward y 1.4 m and the upper landing bows by 4 cm over its 1.8 m; so "horizontal" is
//! within 4 deg here and heights are compared at the core's centre.
//!
//! **table_scene_mug_stereo_textured.pcd** is a stereo camera's organised cloud in the camera
//! frame (z forward, y down): the camera is at the origin. Truth from a RANSAC fit (numpy, 1 cm
//! band, then least squares on the inliers): the table's plane has normal
//! (0.016, -0.838, -0.546), 0.5285 m from the camera (124 158 inliers), so the camera looked
//! down at it 33 deg, and its normal is 33 deg from the camera's -y, not along it; a wall
//! perpendicular to it (89.5 deg) 1.916 m away. The wall is the larger surface (0.31 m^2 of
//! 2 cm cells against the table's 0.19), so the table is the largest region within 1.2 m.

use std::path::{Path, PathBuf};

use cairn_perception::config::PerceptionConfig;
use cairn_perception::io::{read_cloud, LoadedCloud};
use cairn_perception::offline::{chunk_count, process_cloud, total_stage_us};
use cairn_perception::pipeline::{Perception, Region, SweepReport};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/clouds").join(name)
}

/// Where the stairs are seen from (module docs), the cloud's frame.
const STAIRS_VIEW: [f64; 3] = [1.0, 0.8, 3.0];

/// A level of the staircase: its core in x (y is 0.3-1.1 m), the measured truth (median z of
/// the core) and the data README's figure, m.
struct Level {
    name: &'static str,
    x_m: [f64; 2],
    z_m: f64,
    readme_z_m: f64,
}

const LEVELS: [Level; 5] = [
    Level { name: "landing", x_m: [1.41, 2.41], z_m: 0.598, readme_z_m: 0.60 },
    Level { name: "tread 1", x_m: [2.51, 2.73], z_m: 0.768, readme_z_m: 0.77 },
    Level { name: "tread 2", x_m: [2.81, 3.01], z_m: 0.937, readme_z_m: 0.93 },
    Level { name: "tread 3", x_m: [3.11, 3.31], z_m: 1.101, readme_z_m: 1.11 },
    Level { name: "upper landing", x_m: [3.41, 5.21], z_m: 1.275, readme_z_m: 1.27 },
];
const CORE_Y_M: [f64; 2] = [0.3, 1.1];

fn run(cloud: &LoadedCloud, sensor_world_m: [f64; 3]) -> (Perception, Vec<SweepReport>) {
    let mut p = Perception::new(&PerceptionConfig::default()).unwrap();
    let pose = Isometry3::from_parts(Translation3::from(Vector3::from(sensor_world_m)), UnitQuaternion::identity());
    let reports = process_cloud(&mut p, &cloud.points, &pose, |_, _| {}).unwrap();
    (p, reports)
}

fn tilt_deg(normal: &Vector3<f64>, axis: &Vector3<f64>) -> f64 {
    normal.dot(axis).clamp(-1.0, 1.0).acos().to_degrees()
}

/// The height of `r`'s plane at world (x, y).
fn plane_z_at(r: &Region, x: f64, y: f64) -> f64 {
    let (o, n) = (r.world_pose_region.translation.vector, r.normal_world);
    o.z - (n.x * (x - o.x) + n.y * (y - o.y)) / n.z
}

/// `r`'s hull holds world (x, y) on its plane.
fn hull_holds(r: &Region, x: f64, y: f64) -> bool {
    let p = r.world_pose_region.inverse() * Point3::new(x, y, plane_z_at(r, x, y));
    let hull = &r.hull_region_m;
    let mut inside = false;
    for (a, b) in hull.iter().zip(hull.iter().cycle().skip(1)) {
        if (a[1] > p.y) != (b[1] > p.y) && p.x < a[0] + (p.y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            inside = !inside;
        }
    }
    inside
}

fn print_figures(name: &str, p: &Perception, reports: &[SweepReport]) {
    let stage = total_stage_us(reports);
    eprintln!("{name}: {} sweeps, stages filter/integrate/normals/segment/polygons {:.1?} ms, total {:.1} ms", reports.len(), stage.map(|s| s / 1e3), stage.iter().sum::<f64>() / 1e3);
    let mut regions = p.regions();
    regions.sort_by(|a, b| b.area_m2.total_cmp(&a.area_m2));
    for r in regions {
        let c = r.world_pose_region.translation.vector;
        eprintln!("  region {:3}: centroid ({:.3}, {:.3}, {:.3}) normal ({:.3}, {:.3}, {:.3}) tilt {:.1} deg, {:.3} m^2, {} cells", r.id, c.x, c.y, c.z, r.normal_world.x, r.normal_world.y, r.normal_world.z, tilt_deg(&r.normal_world, &Vector3::z()), r.area_m2, r.cells);
    }
}

#[test]
fn the_stairs_truth_is_what_the_file_holds() {
    // Guards the table above against the file or the reader: each core's median z again.
    let c = read_cloud(&data("anymal_stairs_06.pcd")).unwrap();
    let mut distinct = c.points.clone();
    distinct.sort_by(|a, b| a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal));
    distinct.dedup();
    assert_eq!((c.points.len(), distinct.len()), (107_772, 18_323), "each elevation-map vertex six times");
    for level in &LEVELS {
        let mut z: Vec<f32> = distinct
            .iter()
            .filter(|p| (level.x_m[0] - 1e-3..=level.x_m[1] + 1e-3).contains(&f64::from(p[0])) && (CORE_Y_M[0]..=CORE_Y_M[1]).contains(&f64::from(p[1])))
            .map(|p| p[2])
            .collect();
        z.sort_by(f32::total_cmp);
        let median = f64::from(z[z.len() / 2]);
        assert!((median - level.z_m).abs() < 0.002, "{}: median {median:.4} over {} points", level.name, z.len());
        assert!((level.z_m - level.readme_z_m).abs() < 0.01, "{}: the README's figure agrees within 1 cm", level.name);
    }
}

#[test]
fn the_stairs_landings_and_treads_are_horizontal_regions_at_their_heights() {
    let c = read_cloud(&data("anymal_stairs_06.pcd")).unwrap();
    let (p, reports) = run(&c, STAIRS_VIEW);
    print_figures("anymal_stairs_06", &p, &reports);
    assert_eq!(reports.len(), chunk_count(c.points.len()));
    assert_eq!(reports.iter().map(|r| r.points_kept).sum::<usize>(), c.points.len(), "all in range of the view");
    let regions = p.regions();
    let mut matched = Vec::new();
    for level in &LEVELS {
        let (x, y) = (0.5 * (level.x_m[0] + level.x_m[1]), 0.5 * (CORE_Y_M[0] + CORE_Y_M[1]));
        let found = regions
            .iter()
            .filter(|r| r.normal_world.z > 0.0 && tilt_deg(&r.normal_world, &Vector3::z()) <= 4.0 && hull_holds(r, x, y))
            .find(|r| (plane_z_at(r, x, y) - level.z_m).abs() <= 0.02 && r.area_m2 >= 0.08);
        let Some(r) = found else { panic!("{}: no horizontal region at z {:.3} over ({x:.2}, {y:.2})", level.name, level.z_m) };
        eprintln!("{}: region {} at z {:.3} (truth {:.3}), tilt {:.1} deg, {:.3} m^2", level.name, r.id, plane_z_at(r, x, y), level.z_m, tilt_deg(&r.normal_world, &Vector3::z()), r.area_m2);
        matched.push(r.id);
    }
    matched.sort_unstable();
    matched.dedup();
    assert_eq!(matched.len(), LEVELS.len(), "a region per level");
    // Treads are horizontal and risers vertical: nothing in between of any size. (One strip of
    // 0.03 m^2 at 31-34 deg is there: the map's near edge, where it drops 0.18 m from the
    // landing over two 2 cm columns, a riser a 2.5-D map turns into a slope.)
    let total: f64 = regions.iter().map(|r| r.area_m2).sum();
    let slanted: Vec<&&Region> = regions.iter().filter(|r| (20.0..=70.0).contains(&tilt_deg(&r.normal_world, &Vector3::z()))).collect();
    for r in &slanted {
        assert!(r.area_m2 < 0.05, "region {} tilted {:.1} deg over {:.3} m^2", r.id, tilt_deg(&r.normal_world, &Vector3::z()), r.area_m2);
    }
    let slanted_area: f64 = slanted.iter().map(|r| r.area_m2).sum();
    assert!(slanted_area < 0.02 * total, "slanted {slanted_area:.3} of {total:.3} m^2");
}

#[test]
fn the_stairs_seen_from_their_viewpoint_face_down() {
    // The file's VIEWPOINT is the identity: the odometry origin, below every surface. The
    // levels are found all the same (heights do not depend on the view) but face the origin.
    let c = read_cloud(&data("anymal_stairs_06.pcd")).unwrap();
    let view = c.viewpoint.expect("a PCD has a viewpoint");
    assert_eq!((view.position_m, view.orientation_xyzw), ([0.0; 3], [0.0, 0.0, 0.0, 1.0]));
    let (p, _) = run(&c, view.position_m);
    let big: Vec<&Region> = p.regions().into_iter().filter(|r| r.area_m2 > 0.1).collect();
    assert!(big.len() >= 5, "{} regions over 0.1 m^2", big.len());
    assert!(big.iter().all(|r| r.normal_world.z < -0.98), "every large level faces down, to the origin");
}

#[test]
fn the_table_scene_finds_the_table_and_the_wall_behind_it() {
    let c = read_cloud(&data("table_scene_mug_stereo_textured.pcd")).unwrap();
    // Organised 640 x 480: the reader keeps the finite points and counts the rest (the
    // pipeline would refuse a sweep with a NaN in it).
    assert_eq!((c.points.len(), c.non_finite), (209_280, 97_920));
    let (p, reports) = run(&c, [0.0; 3]);
    print_figures("table_scene", &p, &reports);
    assert_eq!(reports.len(), 4, "209 280 points in sweeps of 65 536");
    let regions = p.regions();
    let offset = |r: &Region| -r.normal_world.dot(&r.world_pose_region.translation.vector);
    let range = |r: &Region| r.world_pose_region.translation.vector.norm();
    let table_normal = Vector3::new(0.016_18, -0.837_86, -0.545_65);
    let table = regions.iter().filter(|r| range(r) < 1.2).max_by(|a, b| a.area_m2.total_cmp(&b.area_m2)).expect("a region within 1.2 m");
    assert!(tilt_deg(&table.normal_world, &table_normal) < 3.0, "the table's normal {:?}", table.normal_world);
    assert!((offset(table) - 0.5285).abs() < 0.01, "the table {:.4} m from the camera", offset(table));
    assert!(table.area_m2 > 0.12, "most of the table's 0.19 m^2: {:.3}", table.area_m2);
    // The normal faces the camera, up the camera's -y; 33 deg from it, the camera's pitch.
    assert!((tilt_deg(&table.normal_world, &-Vector3::y()) - 33.1).abs() < 3.0);
    let wall = regions.iter().max_by(|a, b| a.area_m2.total_cmp(&b.area_m2)).unwrap();
    assert!((tilt_deg(&wall.normal_world, &table.normal_world) - 90.0).abs() < 3.0, "the wall stands on the table's plane: {:?}", wall.normal_world);
    assert!((offset(wall) - 1.916).abs() < 0.02, "the wall {:.4} m from the camera", offset(wall));
}
