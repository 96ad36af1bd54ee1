//! The planners on a height map perception built from the simulated LIDAR: the gym-platform
//! course scanned from mounts along it (three sweeps from the start, then one every 0.5 m),
//! the sweeps through the pipeline, the height map written around the course's middle, and A*
//! planned over it to the course's goal (every step on a cell scoring at least 0.5, the plan
//! passing its own checks on the map, footholds on the 28 cm platform), and a trot streamed
//! over it (every step on a cell scoring at least 0.5, up onto the 14 cm pallet).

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

/// The gym-platform course perceived (module docs): the height-map sample, written around
/// x = 1.5 m.
fn perceived_gym_platform() -> (cairn_sim::Course, Box<HeightMap>) {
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
    (course, sample)
}

#[test]
fn astar_climbs_the_gym_platform_on_the_perceived_height_map() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (course, sample) = perceived_gym_platform();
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

#[test]
fn streamed_trot_steps_land_on_foothold_cells_of_the_perceived_height_map() {
    use cairn_planner::height_map::{HeightMapConfig, OnHeightMap};
    use cairn_planner::stream::{Stance, StreamCommand, StreamConfig, StreamPlanner, StreamStep};
    use cairn_planner::xgait::{XGaitRectangle, XGaitTiming, LEGS};
    let (_, sample) = perceived_gym_platform();
    let terrain = HeightMapTerrain::new(&sample, 0.5).expect("a usable height map");
    let rect = XGaitRectangle { length_m: 1.04, width_m: 0.55 };
    let timing = XGaitTiming { phase_rad: std::f64::consts::PI, swing_s: 0.35, double_support_s: 0.05 };
    let config = HeightMapConfig::default();
    let surface = OnHeightMap::new(&terrain, &config);
    let mut planner = StreamPlanner::new(StreamConfig::default(), timing, None, rect);
    let feet = std::array::from_fn(|q| Vector3::new(rect.vertex_body(q).x, rect.vertex_body(q).y, 0.0));
    let mut stance = Stance { feet_world_m: feet, contacts: [true; LEGS], heading_rad: 0.0 };
    let command = StreamCommand { linear_body_m_s: Vector2::new(0.3, 0.0), yaw_rate_rad_s: 0.0 };
    let (mut started, mut window): (Vec<StreamStep>, Vec<StreamStep>) = (Vec::new(), Vec::new());
    // 8 s at 0.3 m/s: onto the 8 cm blocks and the first 14 cm pallet.
    for i in 0..80 {
        let t = f64::from(i) * 0.1;
        let new: Vec<_> = window.iter().filter(|w| w.lift_off_s < t && !started.contains(w)).copied().collect();
        started.extend(new);
        for s in started.iter().filter(|s| s.touchdown_s <= t) {
            stance.feet_world_m[s.quadrant] = s.touchdown_world_m;
        }
        window = planner.update(t, command, &stance, &surface);
    }
    assert!(started.len() >= 30, "{} steps", started.len());
    for s in &started {
        let xy = s.touchdown_world_m.xy();
        assert!(score_at(&sample, xy) >= 0.5, "step at {xy:?} scores {}", score_at(&sample, xy));
    }
    let top = started.iter().map(|s| s.touchdown_world_m.z).fold(f64::NEG_INFINITY, f64::max);
    assert!(top > 0.12, "the steps climb the pallet: highest {top:.3} m");
}
