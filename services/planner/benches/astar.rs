//! Times the A* footstep planner on synthetic stepping stones (the simulator's course) and on
//! the rock field (tilted concrete pieces 13-18 cm, a 15 cm curb, an 8 deg slope; goal 3.3 m
//! ahead), printing each search's expansions first.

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

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
