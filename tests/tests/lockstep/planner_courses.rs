//! Issue 14's A* acceptance on the courses' own terrain truth (`cairn_sim::course_regions`),
//! each course and three of its seeded variants: the plan reaches the goal, every step lies at
//! least `astar.min_inside_m` inside its region and meets every `safeStep` limit
//! (`cairn_planner::astar::check_plan`). No simulation: planning only.

use cairn_lockstep::closed_loop::llama;
use cairn_planner::astar::{check_plan, AstarConfig, AstarPlanner, AstarRequest, StepModel};
use cairn_planner::regions::RegionMap;
use cairn_planner::xgait::{preset_phase_rad, XGaitConfig};
use cairn_sim::course::Course;
use cairn_sim::course_regions::course_planar_regions;
use nalgebra::{Rotation2, Vector2, Vector3};
use shared_types::Gait;

fn plans_to_the_goal(name: &str) {
    let robot = llama();
    let xgait = XGaitConfig { phase_rad: preset_phase_rad(Gait::Amble), swing_s: 0.4, double_support_s: 0.1, ..XGaitConfig::default() };
    let config = AstarConfig::default();
    let mut planner = AstarPlanner::new(config.clone(), &xgait, StepModel::of(&robot, &xgait).expect("model")).expect("planner");
    let centre_offset = cairn_robots::nominal::nominal_feet_base_m(&robot).iter().map(|f| f.xy()).sum::<Vector2<f64>>() / 4.0;
    for seed in 1..=3 {
        let course = Course::find(name).expect("the course loads").randomized(seed);
        let map = RegionMap::new(&course_planar_regions(&course).expect("terrain truth"));
        let centre_of = |xy: [f64; 2], yaw: f64| Vector2::from(xy) + Rotation2::new(yaw) * centre_offset;
        let (start, yaw) = (centre_of(course.start.xy_m, course.start.yaw_rad), course.start.yaw_rad);
        let feet: [Vector3<f64>; 4] = std::array::from_fn(|q| {
            let xy = planner.model_ref().vertex_world(start, yaw, q);
            map.project(xy).expect("the start stance is on the map").point_world_m
        });
        let goal = centre_of(course.goal.xy_m, course.goal.yaw_rad);
        let plan = planner.plan(&map, &AstarRequest::new(feet, yaw, goal, course.goal.yaw_rad)).unwrap_or_else(|e| panic!("{name}@{seed}: {e}"));
        eprintln!("{name}@{seed}: {} steps, {} expanded, {:?}", plan.steps.len(), plan.stats.expanded, plan.stats.elapsed);
        assert!(!plan.partial, "{name}@{seed}: the search reached the goal");
        let mut stance = plan.start_feet_world_m;
        for s in &plan.steps {
            stance[s.quadrant] = s.touchdown_world_m;
        }
        let last = stance.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / 4.0;
        // Arrival is the planner's own tolerance on the stance centre.
        assert!((last - goal).norm() <= config.goal_distance_tolerance_m + 1e-6, "{name}@{seed}: the last stance is {:.3} m from the goal", (last - goal).norm());
        for s in &plan.steps {
            let inside = map.project(s.touchdown_world_m.xy()).expect("every step on a region").distance_inside_m;
            assert!(inside >= config.min_inside_m - 1e-6, "{name}@{seed}: a step {inside:.4} m from its region's edge: {s:?}");
        }
        check_plan(&config, &map, planner.model_mut(), &plan.start_feet_world_m, yaw, &plan.steps).unwrap_or_else(|v| panic!("{name}@{seed}: {v:?}"));
    }
}

#[test]
fn astar_crosses_the_stepping_stones_on_their_terrain_truth() {
    plans_to_the_goal("stepping-stones");
}

#[test]
fn astar_climbs_the_gym_platform_on_its_terrain_truth() {
    plans_to_the_goal("gym-platform");
}

#[test]
fn astar_crosses_the_rock_field_on_its_terrain_truth() {
    plans_to_the_goal("rock-field");
}
