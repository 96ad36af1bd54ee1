//! The planners on a height map perception built from the simulated LIDAR: the gym-platform
//! course scanned from mounts along it (three sweeps from the start, then one every 0.5 m),
//! the sweeps through the pipeline, the height map written around the course's middle, and A*
//! planned over it to the course's goal: every step on a cell scoring at least 0.5, the plan
//! passing its own checks on the map, the last footholds on the 28 cm platform.

use cairn_perception::config::PerceptionConfig;
use cairn_planner::astar::{check_plan, AstarConfig, AstarPlanner, AstarRequest, StepModel};
use cairn_planner::height_map::HeightMapTerrain;
use cairn_planner::xgait::XGaitConfig;
use cairn_sim::scan::{mounts_along, TerrainScene};
use nalgebra::{Vector2, Vector3};
use shared_types::{HeightMap, HEIGHT_MAP_CELLS};

use super::perceive_sweeps;

/// The sample's score at `xy` (0 off the grid or unknown).
fn score_at(m: &HeightMap, xy: Vector2<f64>) -> f32 {
    // As the terrain finds a cell: from the grid's low corner.
    let n = HEIGHT_MAP_CELLS as f64;
    let c = (xy - (Vector2::from(m.center_world_m) - Vector2::repeat(m.resolution_m * n / 2.0))) / m.resolution_m;
    if !(c.x >= 0.0 && c.y >= 0.0 && c.x < n && c.y < n) {
        return 0.0;
    }
    let k = c.y as usize * HEIGHT_MAP_CELLS + c.x as usize;
    if m.known[k] == 0 { 0.0 } else { m.foothold_score[k] }
}

#[test]
fn astar_climbs_the_gym_platform_on_the_perceived_height_map() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let course = cairn_sim::Course::from_file(&root.join("services/sim/courses/gym-platform.toml")).expect("course");
    let scene = TerrainScene::new(&course).expect("scene");
    let mut mounts = mounts_along(&scene, course.start.xy_m, course.goal.xy_m, 0.8, 0.5).expect("mounts");
    // The robot stands at the start for a few sweeps before it walks, as in measure_course:
    // with one sweep there, the floor under the hind feet scores under 0.5 (sparse lines
    // leave unknown cells, and each is an edge).
    let first = mounts[0];
    mounts.splice(0..0, std::iter::repeat_n(first, super::STANDING_SWEEPS - 1));
    let sweeps = scene.scan(&cairn_sim::config::LidarConfig::default(), &mounts, 1).expect("sweeps");
    let config = PerceptionConfig::default();
    let (perception, _) = perceive_sweeps(&config, &sweeps).expect("perceived");
    let mut sample: Box<HeightMap> = bytemuck::zeroed_box();
    perception.write_height_map([1.5, 0.0], &mut sample);
    let terrain = HeightMapTerrain::new(&sample, 0.5).expect("a usable height map");

    let robot = cairn_robots::config::load_robot(&root.join("robots/llama/llama.toml"), None).expect("LLAMA");
    let xgait = XGaitConfig { phase_rad: std::f64::consts::FRAC_PI_2, swing_s: 0.4, double_support_s: 0.1, ..Default::default() };
    let mut planner = AstarPlanner::new(AstarConfig::default(), &xgait, StepModel::of(&robot, &xgait).expect("model")).expect("planner");
    let rect = planner.model_ref().rectangle;
    let feet = std::array::from_fn(|q| {
        let v = rect.vertex_body(q);
        Vector3::new(v.x, v.y, 0.0)
    });
    let goal = Vector2::from(course.goal.xy_m);
    let plan = planner.plan(&terrain, &AstarRequest::new(feet, 0.0, goal, 0.0)).expect("a plan over the perceived height map");
    let c = planner.config().clone();
    check_plan(&c, &terrain, planner.model_mut(), &plan.start_feet_world_m, 0.0, &plan.steps).expect("the plan passes its checks on the map");
    for s in &plan.steps {
        let xy = s.touchdown_world_m.xy();
        assert!(score_at(&sample, xy) >= 0.5, "step at {xy:?} scores {}", score_at(&sample, xy));
    }
    let top = plan.steps.iter().map(|s| s.touchdown_world_m.z).fold(f64::NEG_INFINITY, f64::max);
    eprintln!("gym-platform on the height map: {} steps, {} expanded, {:?}, partial {}, highest foothold {top:.3} m", plan.steps.len(), plan.stats.expanded, plan.stats.elapsed, plan.partial);
    assert!(!plan.partial);
    assert!(top > 0.25, "the plan climbs onto the 28 cm platform: highest foothold {top:.3} m");
}
