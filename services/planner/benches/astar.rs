//! Times the A* footstep planner on synthetic stepping stones (the simulator's course) and on
//! the rock field (tilted concrete pieces 13-18 cm, a 15 cm curb, an 8 deg slope; goal 3.3 m
//! ahead), printing each search's expansions first; and one update of the streaming planner
//! (a 0.45 m/s trot, 16 steps previewed) blind and on the stepping stones' regions.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Rotation2, Vector2, Vector3};

use cairn_planner::astar::{AstarConfig, AstarPlanner, AstarRequest, Feet, StepModel};
use cairn_planner::regions::RegionMap;
use cairn_planner::terrain::{rock_field, stepping_stones_course};
use cairn_planner::xgait::XGaitConfig;

fn planner() -> AstarPlanner {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
    let robot = cairn_robots::config::load_robot(&path, None).expect("LLAMA loads");
    let xgait = XGaitConfig::default();
    let model = StepModel::of(&robot, &xgait).expect("model");
    AstarPlanner::new(AstarConfig::default(), &xgait, model).expect("valid")
}

fn square(p: &AstarPlanner, z: f64) -> Feet {
    let r = p.model_ref().rectangle;
    std::array::from_fn(|q| {
        let v = Rotation2::new(0.0) * r.vertex_body(q);
        Vector3::new(v.x, v.y, z)
    })
}

fn bench(c: &mut Criterion) {
    let mut p = planner();
    let cases = [("stepping_stones_4.93m", RegionMap::new(&stepping_stones_course().build()), 0.19, 4.93), ("rock_field_3.3m", RegionMap::new(&rock_field().build()), 0.0, 3.3)];
    for (name, map, z, goal_x) in &cases {
        let request = AstarRequest::new(square(&p, *z), 0.0, Vector2::new(*goal_x, 0.0), 0.0);
        let plan = p.plan(map, &request).expect("a plan");
        eprintln!("{name}: {} steps, partial {}, expanded {}, generated {}, {:?}", plan.steps.len(), plan.partial, plan.stats.expanded, plan.stats.generated, plan.stats.elapsed);
        c.bench_function(name, |b| b.iter(|| p.plan(map, &request).expect("a plan")));
    }
}

/// One streaming update 3 s into a trot (the window replanned from the last started step).
fn stream_update(c: &mut Criterion) {
    use cairn_planner::stream::{Blind, OnRegions, Stance, StreamCommand, StreamConfig, StreamPlanner};
    use cairn_planner::xgait::{XGaitRectangle, XGaitTiming};
    let config = StreamConfig::default();
    let rectangle = XGaitRectangle { length_m: 1.04, width_m: 0.55 };
    let feet: Feet = std::array::from_fn(|q| {
        let v = rectangle.vertex_body(q);
        Vector3::new(v.x, v.y, 0.19)
    });
    let stance = Stance { feet_world_m: feet, contacts: [true; 4], heading_rad: 0.0 };
    let command = StreamCommand { linear_body_m_s: Vector2::new(0.45, 0.0), yaw_rate_rad_s: 0.0 };
    let map = RegionMap::new(&stepping_stones_course().build());
    let fresh = || {
        let mut p = StreamPlanner::new(config, XGaitTiming::of(&XGaitConfig::default()), None, rectangle);
        p.update(0.0, command, &stance, &Blind);
        p
    };
    let mut blind = fresh();
    let mut t = 3.0;
    c.bench_function("stream_update_blind", |b| {
        b.iter(|| {
            t += 1e-6;
            blind.update(t, command, &stance, &Blind)
        })
    });
    let mut on_regions = fresh();
    let surface = OnRegions::new(&map, &config);
    c.bench_function("stream_update_on_regions", |b| {
        b.iter(|| {
            t += 1e-6;
            on_regions.update(t, command, &stance, &surface)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench, stream_update
}
criterion_main!(benches);
