//! Issue 14's closed loop: the planner's plans walked in the lockstep loop (`cairn_lockstep`)
//! on the paper's courses, with regions from the course geometry (terrain truth), and on the
//! gym platform from the perception pipeline on the simulated LIDAR, on one seed
//! (`CAIRN_TEST_SEED`, default 1; the sweep over seeds 1-5 is `cairn trial course-...` and
//! `cairn trial perceived-...`). Each
//! prints its report (`-- --nocapture`). The turn by a yaw-rate command is
//! `controller_terrain::a_plan_turning_ninety_degrees_in_place_turns_the_body_with_it`.

use cairn_lockstep::closed_loop::{controller_config, seed, sim_config, ClosedLoop};
use cairn_lockstep::goal::{GoalGait, GoalWalker};
use cairn_lockstep::trial::{trial, TrialOutcome};
use cairn_lockstep::walk::{stand_up, walk_with};
use cairn_planner::astar::AstarConfig;
use cairn_planner::follow::Goal;
use cairn_sim::course::{BoxElement, Course};
use cairn_sim::course_regions::course_planar_regions;
use shared_types::Gait;

fn run(name: &str) -> TrialOutcome {
    let o = trial(name).expect("a named trial").run(seed()).expect("the trial runs");
    eprintln!("{name} seed {}: {}", o.seed, o.report);
    o
}

fn speed(o: &TrialOutcome) -> f64 {
    o.report.distance_m / o.report.walk_time_s
}

/// Trial `name` succeeds, covers `distance_m` and is at least as fast as the paper's
/// `paper_m_s` on average.
fn walks_at_least_as_fast_as_the_paper(name: &str, distance_m: f64, paper_m_s: f64) {
    let o = run(name);
    assert!(o.success, "{}", o.report);
    assert!(o.report.distance_m > distance_m, "{}", o.report);
    assert!(speed(&o) >= paper_m_s, "{:.3} m/s (the paper: {paper_m_s} m/s)", speed(&o));
}

#[test]
fn the_gym_platform_is_climbed_with_astar_plans_faster_than_the_paper() {
    // The paper: 2.91 m in 31.2 s.
    walks_at_least_as_fast_as_the_paper("course-gym-platform", 2.8, 0.093);
}

#[test]
fn the_stepping_stones_are_crossed_with_astar_plans_faster_than_the_paper() {
    walks_at_least_as_fast_as_the_paper("course-stepping-stones", 4.8, 0.125);
}

#[test]
fn the_slope_course_is_trotted_blind_by_streaming_at_the_papers_speed() {
    walks_at_least_as_fast_as_the_paper("course-slope-trot", 6.8, 0.25);
}

#[test]
fn the_flat_course_is_trotted_by_streaming_at_45_cm_s() {
    walks_at_least_as_fast_as_the_paper("course-flat-trot", 9.8, 0.45);
}

#[test]
fn the_gym_platform_is_climbed_on_perceived_regions_only_faster_than_the_paper() {
    // The LIDAR on, every sweep through the perception pipeline placed with the controller's
    // estimate, A* on its regions (and the stance the robot stood on, from its feet): nothing
    // of the course's geometry reaches the planner or the controller.
    let o = run("perceived-gym-platform");
    let g = o.goal.expect("a goal trial reports its goal");
    let p = g.perception.expect("a perceived trial reports its perception");
    eprintln!("{g}");
    assert!(o.success && g.goal_error_m < 0.2, "{}; {g}", o.report);
    assert!(o.report.distance_m > 2.8 && speed(&o) >= 0.093, "{}", o.report);
    assert!(p.sweeps >= 8 && p.refused == 0 && g.plans >= 2, "every sweep of the walk perceived and planned on: {g}");
}

fn gait_xgait(g: &GoalGait) -> cairn_planner::xgait::XGaitConfig {
    cairn_planner::xgait::XGaitConfig { phase_rad: cairn_planner::xgait::preset_phase_rad(g.gait), swing_s: g.swing_s, double_support_s: g.double_support_s, ..Default::default() }
}

/// Whether world `(x, y)` lies in the footprint of the level box `b`.
fn over(b: &BoxElement, x: f64, y: f64) -> bool {
    (x - b.center_m[0]).abs() <= 0.5 * b.size_m[0] && (y - b.center_m[1]).abs() <= 0.5 * b.size_m[1]
}

#[test]
fn a_block_that_appears_in_the_map_mid_walk_is_replanned_onto_and_the_goal_still_reached() {
    // An 8 cm block across the first pallet layer of the gym platform: in the simulator from
    // the start, in the map only 2 s into the walk (as a perception would see it come into
    // view; the perception is the terrain truth in the estimator's frame, `GoalWalker::
    // perceive`).
    let mut course = Course::find("gym-platform").expect("the course loads");
    let unseen = course_planar_regions(&course).expect("terrain truth");
    let block = BoxElement { center_m: [2.35, 0.0, 0.18], size_m: [0.3, 1.6, 0.08], rpy_rad: [0.0; 3], friction: 0.8, randomized: false };
    course.boxes.push(block.clone());
    let seen = course_planar_regions(&course).expect("terrain truth");
    let mut l = ClosedLoop::new(&course, sim_config(seed()), controller_config());
    stand_up(&mut l);
    l.run_for(1.5, |_| {});
    l.regions = Some(cairn_lockstep::closed_loop::boxed_regions(&unseen));
    let gait = GoalGait { gait: Gait::Amble, swing_s: 0.4, double_support_s: 0.1, step_adjustment: true };
    let goal = Goal { xy_world_m: nalgebra::Vector2::from(course.goal.xy_m), yaw_rad: 0.0 };
    let mut walker = GoalWalker::new(&l, gait, AstarConfig::default(), goal).expect("a planner for LLAMA");
    // The test has teeth: planned on the map without the block, steps land in its footprint
    // at the pallet's height.
    let blind_plan = {
        let feet = l.controller.estimate().expect("standing").foot_position_world_m;
        let mut planner = cairn_planner::astar::AstarPlanner::new(AstarConfig::default(), &gait_xgait(&gait), cairn_planner::astar::StepModel::of(&l.robot, &gait_xgait(&gait)).expect("model")).expect("planner");
        planner.plan(&cairn_planner::regions::RegionMap::new(l.regions.as_deref().expect("map")), &cairn_planner::astar::AstarRequest::new(feet, 0.0, goal.xy_world_m, 0.0)).expect("a plan without the block")
    };
    assert!(blind_plan.steps.iter().any(|s| over(&block, s.touchdown_world_m.x, s.touchdown_world_m.y) && s.touchdown_world_m.z < 0.2), "the first plan steps where the block is");
    // The perception sees the terrain in the estimator's frame, once a second.
    walker.perceive = Some(unseen);
    walker.reveal = Some((2.0, seen));
    let report = walk_with(&mut l, &mut walker, |_, _| {});
    eprintln!("block revealed mid-walk: {report}; {} plans, partial {}, error {:?}", walker.plans, walker.partial, walker.error);
    assert!(walker.plans >= 2, "the new map was planned on ({} plans)", walker.plans);
    assert!(!report.fell && report.body_contact_ticks == 0, "{report}");
    assert!(report.end_error_m < 0.5 && report.distance_m > 2.8, "the goal is still reached: {report}");
    for s in walker.steps().iter().filter(|s| over(&block, s.touchdown_world_m.x, s.touchdown_world_m.y)) {
        assert!(s.touchdown_world_m.z > 0.2, "a step in the block's footprint lands on its top: {s:?}");
    }
}
