//! Times the perception pipeline on one core on the simulator's own LIDAR sweeps of the gym
//! platform course (`cairn_sim::scan`, mounts 0.8 m up along the course):
//! - `first_sweep_20k`: one sweep (about 20 000 points) into an empty map, end to end;
//! - `full_sample_65k`: a full 65 536-point sample (the simulated LIDAR at three times its
//!   line rate, cut to the sample's capacity) into an empty map;
//! - `incremental_20k`: the next sweep into a map that has integrated the earlier ones (the
//!   steady state while the robot walks);
//! - `height_map`: the 128 x 128 height map read out of that map.
//!
//! Before each group, the per-stage times (median over the runs) are printed.

use std::time::Instant;

use cairn_perception::config::PerceptionConfig;
use cairn_perception::pipeline::{isometry_of, Perception, Sweep, SweepReport};
use cairn_sim::config::LidarConfig;
use cairn_sim::course::Course;
use cairn_sim::scan::{mounts_along, Sweep as SimSweep, TerrainScene};
use criterion::{criterion_group, criterion_main, Criterion};
use shared_types::HeightMap;

fn sweeps(scans_per_s: f64, count: usize) -> Vec<SimSweep> {
    let course = Course::find("gym-platform").expect("the course");
    let scene = TerrainScene::new(&course).expect("its terrain");
    let mounts = mounts_along(&scene, [0.0, 0.0], [2.0, 0.0], 0.8, 2.0 / (count.max(2) - 1) as f64).expect("mounts");
    let lidar = LidarConfig { scans_per_s, ..LidarConfig::default() };
    scene.scan(&lidar, &mounts[..count.min(mounts.len())], 1).expect("sweeps")
}

fn process(p: &mut Perception, s: &SimSweep) -> SweepReport {
    let pose = isometry_of(&s.world_pose_sensor).expect("a valid pose");
    p.process(&Sweep { points_sensor: &s.points_sensor, ordered: true, world_pose_sensor: pose, body: None, register: true }).expect("a valid sweep")
}

fn print_stages(name: &str, reports: &[SweepReport]) {
    let names = ["filter", "integrate", "normals", "segment", "polygons"];
    let median = |k: usize| {
        let mut v: Vec<f64> = reports.iter().map(|r| if k < 5 { r.stage_us[k] } else { r.total_us() }).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] / 1e3
    };
    let stages: Vec<String> = (0..5).map(|k| format!("{} {:.2}", names[k], median(k))).collect();
    let r = reports[0];
    eprintln!("{name}: {} points, {} kept, {} cells, {} refitted, {} regions; median ms: {}, total {:.2}", r.points_in, r.points_kept, r.map_cells, r.cells_updated, r.regions, stages.join(", "), median(5));
}

fn bench(c: &mut Criterion) {
    let config = PerceptionConfig::default();
    let fresh = || Perception::new(&config).expect("valid defaults");
    for (name, set) in [("first_sweep_20k", sweeps(40.0, 1)), ("full_sample_65k", sweeps(120.0, 1))] {
        let reports: Vec<SweepReport> = (0..5).map(|_| process(&mut fresh(), &set[0])).collect();
        print_stages(name, &reports);
        c.bench_function(name, |b| {
            b.iter_custom(|n| {
                let mut total = std::time::Duration::ZERO;
                for _ in 0..n {
                    let mut p = fresh();
                    let t = Instant::now();
                    process(&mut p, &set[0]);
                    total += t.elapsed();
                }
                total
            })
        });
    }
    // Six sweeps 0.4 m apart along the course; the map keeps integrating them in turn.
    let walk = sweeps(40.0, 6);
    let mut p = fresh();
    for s in &walk {
        process(&mut p, s);
    }
    let mut k = 0;
    let reports: Vec<SweepReport> = walk.iter().map(|s| process(&mut p, s)).collect();
    print_stages("incremental_20k", &reports);
    c.bench_function("incremental_20k", |b| {
        b.iter(|| {
            k = (k + 1) % walk.len();
            process(&mut p, &walk[k])
        })
    });
    let mut hm: Box<HeightMap> = bytemuck::zeroed_box();
    c.bench_function("height_map", |b| b.iter(|| p.write_height_map([1.0, 0.0], &mut hm)));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
