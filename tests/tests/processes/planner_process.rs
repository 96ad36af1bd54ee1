//! The planner processes over real shared memory: `cairn-planner --planner xgait` streams a
//! window of X-Gait steps for a velocity command, `--planner astar` a plan to a goal over the
//! planar regions it reads, and with `terrain = "height_map"` the streamed steps land on the
//! height map it reads; each plan names its writer (the planner's pid, which the
//! controller checks against the supervisor's active planner).

use std::time::Duration;

use cairn_runtime::Runtime;
use cairn_tests::{poll, Scope};
use nalgebra::Vector3;
use shared_types::channels::{ESTIMATOR_STATE, FOOTSTEP_PLAN, GOAL_POSE, HEIGHT_MAP, PLANAR_REGIONS, VELOCITY_COMMAND};
use shared_types::{EstimatorState, FootstepPlan, Gait, GoalPose, HeightMap, PlanarRegions, HEIGHT_MAP_CELLS, NO_REGION};

/// LLAMA's nominal stance around the origin (feet 1.04 m by 0.55 m), on flat ground.
fn standing() -> EstimatorState {
    let mut e: EstimatorState = bytemuck::Zeroable::zeroed();
    e.world_pose_base.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
    e.world_pose_base.position_m = [-0.045, 0.0, 0.594];
    e.foot_pos_world_m = [[0.52, 0.275, 0.0], [0.52, -0.275, 0.0], [-0.52, 0.275, 0.0], [-0.52, -0.275, 0.0]];
    e.contact = [1; 4];
    e
}

/// A `cairn-planner --planner kind` on LLAMA with the default settings and the top-level keys
/// `extra` in a fresh deployment, a runtime of the test's in it, and the planner's pid.
fn start_planner(tag: &str, kind: &str, extra: &str) -> (Scope, Runtime, u32) {
    let mut scope = Scope::new(tag);
    let robot = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/llama/llama.toml");
    let config = scope.write("planner.toml", &format!("robot_config = {:?}\n{extra}", robot.display().to_string()));
    let mut cmd = scope.command("cairn-planner");
    cmd.args(["--planner", kind, "--config"]).arg(&config);
    let pid = scope.spawn(cmd);
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    (scope, rt, pid)
}

/// Publishes the stance (and `each` once per round) every 20 ms until a plan arrives, at most
/// 20 s; the plan.
fn first_plan(rt: &Runtime, mut each: impl FnMut()) -> Option<FootstepPlan> {
    let mut estimates = rt.publisher(&ESTIMATOR_STATE).unwrap();
    let plans = rt.subscriber(&FOOTSTEP_PLAN).unwrap();
    poll(Duration::from_secs(20), || {
        estimates.publish(|e| *e = standing()).unwrap();
        each();
        std::thread::sleep(Duration::from_millis(20));
        plans.latest().map(|p| *p)
    })
}

/// Publishes the stance and the map (`publish_map`) every 20 ms and, once the planner has had a
/// map, an amble goal 1.5 m ahead with the base `base_z` up; the first plan, within 20 s.
fn plan_to_goal(rt: &Runtime, base_z: f64, mut publish_map: impl FnMut()) -> Option<FootstepPlan> {
    let mut goals = rt.publisher(&GOAL_POSE).unwrap();
    let mut sent_goal = false;
    first_plan(rt, || {
        publish_map();
        if !sent_goal {
            std::thread::sleep(Duration::from_millis(300));
            goals
                .publish(|g: &mut GoalPose| {
                    g.position_world_m = [1.5, 0.0, base_z];
                    g.speed_m_s = 0.2;
                    g.gait = Gait::Amble as u8;
                })
                .unwrap();
            sent_goal = true;
        }
    })
}

#[test]
fn the_xgait_process_streams_a_window_for_a_velocity_command() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (_scope, rt, pid) = start_planner("planner-xgait", "xgait", "");
    let mut commands = rt.publisher(&VELOCITY_COMMAND).unwrap();
    let plan = first_plan(&rt, || {
        commands
            .publish(|c| {
                c.linear_body_m_s = [0.3, 0.0];
                c.gait = Gait::Trot as u8;
            })
            .unwrap();
    })
    .expect("a plan within 20 s");
    assert_eq!(cairn_runtime::writer_pid(plan.header.writer_id), pid, "the plan names its planner");
    assert_eq!(plan.len, 16, "IHMC's preview of 16 steps");
    let steps = &plan.steps[..plan.len as usize];
    assert!((steps[0].start_time_s - 0.5).abs() < 0.15, "the first lift-off half a second on: {}", steps[0].start_time_s);
    assert!(steps.windows(2).all(|w| w[1].start_time_s >= w[0].start_time_s), "ordered by lift-off");
    assert!(steps.iter().all(|s| s.region_id == NO_REGION && s.touchdown_world_m[2].abs() < 1e-6), "blind, on the ground plane");
    let last = steps.last().unwrap();
    assert!(last.touchdown_world_m[0] > 0.6, "the steps go forward: {:?}", last.touchdown_world_m);
}

#[test]
fn the_astar_process_plans_to_a_goal_over_the_regions_it_reads() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (_scope, rt, pid) = start_planner("planner-astar", "astar", "");
    let mut regions = rt.publisher(&PLANAR_REGIONS).unwrap();
    let plan = plan_to_goal(&rt, 0.594, || {
        // A floor 6 m square: the map first, the goal once the planner has had a map.
        regions
            .publish(|r: &mut PlanarRegions| {
                r.len = 1;
                r.regions[0].id = 5;
                r.regions[0].world_pose_region.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
                r.regions[0].polygon_count = 1;
                r.regions[0].polygons[0].len = 4;
                r.regions[0].polygons[0].vertices_region_m[..4].copy_from_slice(&[[-3.0, -3.0], [3.0, -3.0], [3.0, 3.0], [-3.0, 3.0]]);
            })
            .unwrap();
    })
    .expect("a plan within 20 s");
    assert_eq!(cairn_runtime::writer_pid(plan.header.writer_id), pid);
    let steps = &plan.steps[..plan.len as usize];
    assert!(steps.len() >= 8, "{} steps", steps.len());
    assert!(steps.iter().all(|s| s.region_id == 5), "every step on the floor region");
    let centre = steps.iter().rev().take(4).map(|s| Vector3::from(s.touchdown_world_m)).sum::<Vector3<f64>>() / 4.0;
    assert!((centre.x - 1.545).abs() < 0.2 && centre.y.abs() < 0.15, "the last stance stands at the goal: {centre:?}");
}

/// A height map of a floor 5 cm up (the blind ground plane through the feet is at 0) with a
/// gap across it from x = 0.9 to 1.1 m where nothing was seen; every other cell scores 1.
fn floor_with_gap(m: &mut HeightMap) {
    let n = HEIGHT_MAP_CELLS;
    m.center_world_m = [0.0, 0.0];
    m.resolution_m = 0.04;
    for k in 0..n * n {
        let x = ((k % n) as f64 + 0.5 - n as f64 / 2.0) * 0.04;
        let gap = x > 0.9 && x < 1.1;
        m.known[k] = u8::from(!gap);
        m.height_world_m[k] = 0.05;
        m.foothold_score[k] = if gap { 0.0 } else { 1.0 };
    }
}

#[test]
fn the_xgait_process_streams_onto_the_height_map_when_asked() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (_scope, rt, pid) = start_planner("planner-xgait-hm", "xgait", "terrain = \"height_map\"\n");
    let mut maps = rt.publisher(&HEIGHT_MAP).unwrap();
    let mut commands = rt.publisher(&VELOCITY_COMMAND).unwrap();
    let mut rounds = 0;
    let plan = first_plan(&rt, || {
        maps.publish(floor_with_gap).unwrap();
        // The command once the planner has had a map.
        rounds += 1;
        if rounds > 15 {
            commands
                .publish(|c| {
                    c.linear_body_m_s = [0.3, 0.0];
                    c.gait = Gait::Trot as u8;
                })
                .unwrap();
        }
    })
    .expect("a plan within 20 s");
    assert_eq!(cairn_runtime::writer_pid(plan.header.writer_id), pid);
    let steps = &plan.steps[..plan.len as usize];
    assert_eq!(steps.len(), 16);
    assert!(steps.iter().all(|s| s.region_id == NO_REGION), "no region on a height map");
    assert!(steps.iter().all(|s| (s.touchdown_world_m[2] - 0.05).abs() < 1e-6), "every step on the map's floor: {:?}", steps.iter().map(|s| s.touchdown_world_m).collect::<Vec<_>>());
    let xs: Vec<f64> = steps.iter().map(|s| s.touchdown_world_m[0]).collect();
    assert!(xs.iter().all(|x| !(0.9..=1.1).contains(x)), "no step in the gap: {xs:?}");
    assert!(xs.iter().any(|&x| x > 1.1), "the window reaches beyond the gap: {xs:?}");
}

#[test]
fn the_astar_process_plans_across_the_height_map_when_asked() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (_scope, rt, pid) = start_planner("planner-astar-hm", "astar", "terrain = \"height_map\"\n");
    let mut maps = rt.publisher(&HEIGHT_MAP).unwrap();
    let plan = plan_to_goal(&rt, 0.644, || {
        maps.publish(floor_with_gap).unwrap();
    })
    .expect("a plan within 20 s");
    assert_eq!(cairn_runtime::writer_pid(plan.header.writer_id), pid);
    let steps = &plan.steps[..plan.len as usize];
    assert!(steps.len() >= 8, "{} steps", steps.len());
    assert!(steps.iter().all(|s| s.region_id == NO_REGION), "no region on a height map");
    assert!(steps.iter().all(|s| (s.touchdown_world_m[2] - 0.05).abs() < 1e-6), "every step on the map's floor");
    let xs: Vec<f64> = steps.iter().map(|s| s.touchdown_world_m[0]).collect();
    assert!(xs.iter().all(|x| !(0.9..=1.1).contains(x)), "no step in the gap: {xs:?}");
    assert!(xs.iter().any(|&x| x > 1.1), "the plan crosses the gap: {xs:?}");
}
