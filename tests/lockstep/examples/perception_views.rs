//! What static LIDAR mounts see of the perception courses: for each course, mounts 0.8 m
//! above the terrain every metre along the course (the robot's LIDAR height), one static
//! sweep each (`cairn_sim::scan`), and per truth face larger than 10 x 10 cm the fraction in
//! line of sight (`visible_from`, 30 m) and the fraction with a LIDAR return within 5 cm
//! (horizontally, 3 cm vertically), from the first mount and from all. Also the time per
//! sweep and the flying points (returns over 5 cm from the terrain within 25 m).
//!
//! `cargo run -p cairn-lockstep --example perception_views [--spacing-m 1.0] [course ...]`

use std::collections::HashMap;
use std::time::Instant;

use cairn_lockstep::perception_eval::{evaluate_regions, visible_from, EvalConfig, EvalReport};
use cairn_sim::config::LidarConfig;
use cairn_sim::scan::{mounts_along, Sweep, TerrainScene};
use cairn_sim::{course_planar_regions, Course};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// A return this close (horizontally) to a face sample counts as hitting it, m.
const HIT_RADIUS_M: f64 = 0.05;
/// And this close vertically, m.
const HIT_HEIGHT_M: f64 = 0.03;

fn world_points(s: &Sweep) -> Vec<[f64; 3]> {
    let [x, y, z, w] = s.world_pose_sensor.orientation_xyzw;
    let pose = Isometry3::from_parts(Translation3::from(Vector3::from(s.world_pose_sensor.position_m)), UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)));
    s.points_sensor.iter().map(|p| (pose * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).coords.into()).collect()
}

/// Whether a return lies near a point: the points binned on a grid of the hit radius.
fn hits(points: &[[f64; 3]]) -> impl Fn([f64; 3]) -> bool {
    let key = |x: f64, y: f64| ((x / HIT_RADIUS_M).floor() as i64, (y / HIT_RADIUS_M).floor() as i64);
    let mut bins: HashMap<(i64, i64), Vec<[f64; 3]>> = HashMap::new();
    for p in points {
        bins.entry(key(p[0], p[1])).or_default().push(*p);
    }
    move |q: [f64; 3]| {
        let (i, j) = key(q[0], q[1]);
        (i - 1..=i + 1).any(|a| {
            (j - 1..=j + 1).any(|b| bins.get(&(a, b)).is_some_and(|v| v.iter().any(|p| (p[0] - q[0]).hypot(p[1] - q[1]) <= HIT_RADIUS_M && (p[2] - q[2]).abs() <= HIT_HEIGHT_M)))
        })
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut spacing_m = 1.0;
    if let Some(i) = args.iter().position(|a| a == "--spacing-m") {
        spacing_m = args.get(i + 1).and_then(|v| v.parse().ok()).ok_or("--spacing-m needs a number")?;
        args.drain(i..i + 2);
    }
    let names = if args.is_empty() { ["gym-platform", "stepping-stones", "rock-field", "slope-trot"].map(String::from).to_vec() } else { args };
    let lidar = LidarConfig::default();
    for name in &names {
        let course = Course::find(name)?;
        let scene = TerrainScene::new(&course)?;
        let [_, _, x_max, _] = course.extent_xy();
        let mounts = mounts_along(&scene, course.start.xy_m, [x_max.max(course.goal.xy_m[0]), course.start.xy_m[1]], 0.8, spacing_m)?;
        let t0 = Instant::now();
        let sweeps = scene.scan(&lidar, &mounts, 1)?;
        let per_sweep_ms = t0.elapsed().as_secs_f64() * 1e3 / sweeps.len().max(1) as f64;
        let points: Vec<Vec<[f64; 3]>> = sweeps.iter().map(world_points).collect();
        let flying: usize = points
            .iter()
            .zip(&mounts)
            .map(|(ps, m)| ps.iter().filter(|p| (Vector3::from(**p) - Vector3::from(m.translation.to_array())).norm() < 25.0 && scene.distance_to_terrain_m(**p, 1.0).is_none_or(|d| d > 0.05)).count())
            .sum();
        let n_points: Vec<usize> = sweeps.iter().map(|s| s.points_sensor.len()).collect();
        println!("== {name}: {} mounts at x = {:?} (0.8 m up, every {spacing_m} m), {per_sweep_ms:.1} ms per sweep, points {n_points:?}, flying {flying}", mounts.len(), mounts.iter().map(|m| format!("{:.1}", m.translation.x)).collect::<Vec<_>>());
        let truth = course_planar_regions(&course)?;
        let eval = |observed: &dyn Fn([f64; 3]) -> bool| evaluate_regions(&truth, &truth, observed, &EvalConfig::default());
        let sensors: Vec<[f64; 3]> = mounts.iter().map(|m| m.translation.to_array()).collect();
        let los_first = eval(&visible_from(&course, &sensors[..1], 30.0)?)?;
        let los_all = eval(&visible_from(&course, &sensors, 30.0)?)?;
        let hit_first = eval(&hits(&points[0]))?;
        let all_points: Vec<[f64; 3]> = points.concat();
        let hit_all = eval(&hits(&all_points))?;
        print_table(&[&los_first, &los_all, &hit_first, &hit_all]);
    }
    Ok(())
}

fn print_table(reports: &[&EvalReport; 4]) {
    println!("{:>6} {:>8} {:>9} {:>9} {:>9} {:>9}", "face", "area_m2", "los_1st%", "los_all%", "hit_1st%", "hit_all%");
    for (k, f) in reports[0].faces.iter().enumerate() {
        let name = if f.ground { format!("g{}", f.id) } else { f.id.to_string() };
        let pct: Vec<String> = reports.iter().map(|r| format!("{:.0}", r.faces[k].observed_fraction() * 100.0)).collect();
        println!("{name:>6} {:>8.3} {:>9} {:>9} {:>9} {:>9}", f.area_m2, pct[0], pct[1], pct[2], pct[3]);
    }
}
