//! What static LIDAR mounts see of the perception courses: for each course, mounts 0.8 m
//! above the terrain every metre along the course (the robot's LIDAR height), one static
//! sweep each (`cairn_sim::scan`), and per truth face larger than 10 x 10 cm the fraction in
//! line of sight (`visible_from`, 30 m) and the fraction with a LIDAR return within 5 cm
//! (horizontally, 3 cm vertically), from the first mount and from all. Also the time per
//! sweep and the flying points (returns over 5 cm from the terrain within 25 m).
//!
//! `cargo run -p cairn-lockstep --example perception_views [--spacing-m 1.0] [course ...]`

use std::time::Instant;

use cairn_lockstep::perception_eval::{evaluate_regions, returns_near, visible_from, world_points, EvalConfig, EvalReport};
use cairn_sim::config::LidarConfig;
use cairn_sim::scan::{mounts_along, TerrainScene};
use cairn_sim::{course_planar_regions, Course};
use nalgebra::Vector3;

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
        let hit_first = eval(&returns_near(&points[0]))?;
        let all_points: Vec<[f64; 3]> = points.concat();
        let hit_all = eval(&returns_near(&all_points))?;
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
