//! Plans over stepping stones, gaps, steps, random terrains and IHMC's recorded stairs.

use nalgebra::Vector2;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

use super::stance::centre_xy;
use super::tests::{plan_checked, planner, square_feet};
use super::*;
use crate::regions::RegionMap;
use crate::terrain::{box_top, gym_steps, rock_field, stepping_stones, stepping_stones_course, TerrainBuilder};
use crate::xgait::LEGS;

#[test]
fn the_stepping_stones_course_is_crossed_with_every_foot_on_a_block() {
    let mut p = planner(AstarConfig::default());
    let map = RegionMap::new(&stepping_stones_course().build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.19);
    let request = AstarRequest::new(start, 0.0, Vector2::new(4.93, 0.0), 0.0);
    let (plan, feet) = plan_checked(&mut p, &map, &request).expect("a plan");
    assert!(!plan.partial, "{:?}", plan.stats);
    assert!((centre_xy(&feet) - Vector2::new(4.93, 0.0)).norm() < 0.15);
    let on_stones = plan.steps.iter().filter(|s| (10..26).contains(&s.region_id)).count();
    assert!(on_stones >= 16, "{on_stones} steps on the stones");
    eprintln!("stepping stones: {} steps, {:?}", plan.steps.len(), plan.stats);
}

#[test]
fn gaps_wider_than_the_reach_are_refused_at_once_with_the_reason() {
    let mut p = planner(AstarConfig::default());
    // 0.8 m gaps: stones every 0.99 m.
    let (terrain, end) = stepping_stones(0.99, 3);
    let map = RegionMap::new(&terrain.build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.19);
    let t0 = std::time::Instant::now();
    let r = p.plan(&map, &AstarRequest::new(start, 0.0, Vector2::new(end, 0.0), 0.0));
    assert!(matches!(r, Err(AstarPlanError::GoalDisconnected { .. })), "{r:?}");
    assert!(t0.elapsed().as_secs_f64() < p.config().time_limit_s);
    // The same stones 0.4 m apart are crossed.
    let (terrain, end) = stepping_stones(0.4, 6);
    let map = RegionMap::new(&terrain.build());
    let (plan, _) = plan_checked(&mut p, &map, &AstarRequest::new(start, 0.0, Vector2::new(end, 0.0), 0.0)).expect("a plan");
    assert!(!plan.partial);
}

#[test]
fn a_goal_behind_a_wall_of_failed_checks_names_the_check() {
    // A small platform and the goal's floor 0.1 m beyond it but 0.5 m lower: within reach in
    // x-y, so the flood fill passes, but every step down fails the height change (0.2 m here),
    // and the platform's few nodes are soon all expanded.
    let config = AstarConfig { max_step_height_change_m: 0.2, yaw_cells: 8, candidate_yaw_offsets_rad: vec![0.0], full_stance_nodes: false, ..Default::default() };
    let mut p = planner(config.clone());
    let t = TerrainBuilder::new().with(box_top(1, [0.0, 0.0, 0.25], [1.3, 0.8, 0.5], [0.0; 3])).with(box_top(2, [1.75, 0.0, -0.05], [2.0, 1.0, 0.1], [0.0; 3]));
    let map = RegionMap::new(&t.build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.5);
    let r = p.plan(&map, &AstarRequest::new(start, 0.0, Vector2::new(1.75, 0.0), 0.0));
    match r {
        Err(AstarPlanError::GoalUnreachable { most_rejected: Some((check, n)), stats }) => {
            assert!(n > 0 && stats.expanded > 0);
            assert_eq!(check, StepCheck::HeightChange, "{stats:?}");
            assert!(stats.rejected_by_check[StepCheck::HeightChange.index()] > 0, "{stats:?}");
            eprintln!("goal below a 0.5 m drop: {check:?} rejected {n}, {stats:?}");
        }
        other => panic!("expected GoalUnreachable, got {other:?}"),
    }
    // Whole-stance nodes are too many to exhaust: the time limit ends the search with the
    // route nearest the goal, flagged partial.
    let mut p = planner(AstarConfig { full_stance_nodes: true, time_limit_s: 0.3, ..config });
    let (plan, feet) = plan_checked(&mut p, &map, &AstarRequest::new(start, 0.0, Vector2::new(1.75, 0.0), 0.0)).expect("a partial plan");
    assert!(plan.partial && centre_xy(&feet).x > 0.05, "{:?}", plan.stats);
}

/// Every leg's smallest capsule gap to the terrain over every stance of `plan`, sampled
/// every 2 mm (the controller tests' resolution).
fn smallest_leg_gap(p: &mut AstarPlanner, map: &RegionMap, plan: &AstarPlan) -> (f64, usize) {
    let terrain = |x: f64, y: f64| map.height_at(Vector2::new(x, y)).unwrap_or(f64::NEG_INFINITY);
    let mut feet = plan.start_feet_world_m;
    let mut worst = (f64::INFINITY, 0);
    for (i, s) in plan.steps.iter().enumerate() {
        feet[s.quadrant] = s.touchdown_world_m;
        let (base, orientation) = p.model_ref().body_pose(&feet, s.body_yaw_rad);
        for (k, foot) in feet.iter().enumerate() {
            let gap = p.model_mut().legs.foothold_gap_m(k, foot, &base, &orientation, &terrain, 0.002, 0.1).expect("reachable");
            if gap < worst.0 {
                worst = (gap, i);
            }
        }
    }
    worst
}

#[test]
fn steps_up_of_14_and_28_cm_keep_every_shin_and_thigh_clear_of_the_risers() {
    let mut p = planner(AstarConfig::default());
    let map = RegionMap::new(&gym_steps().build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    // The course's goal, 2.91 m ahead: front feet on the top (0.28 m), hind feet on the first
    // pallet (0.14 m); the 1.0 m top cannot hold LLAMA's 1.04 m stance.
    let request = AstarRequest::new(start, 0.0, Vector2::new(2.91, 0.0), 0.0);
    let (plan, feet) = plan_checked(&mut p, &map, &request).expect("a plan");
    assert!(!plan.partial);
    assert!(feet[..2].iter().all(|f| (f.z - 0.28).abs() < 1e-6) && feet[2..].iter().all(|f| (f.z - 0.14).abs() < 1e-6), "{feet:?}");
    let (gap, at) = smallest_leg_gap(&mut p, &map, &plan);
    assert!(gap > 0.0, "leg gap {gap} at step {at}");
    // No foothold on the low side hugs a riser.
    for s in &plan.steps {
        for riser in [1.7, 2.7] {
            assert!(!(s.touchdown_world_m.x < riser && riser - s.touchdown_world_m.x < 0.03), "foothold {} before the riser at {riser}", s.touchdown_world_m);
        }
    }
    eprintln!("gym steps: {} steps, smallest leg gap {gap:.3} m, {:?}", plan.steps.len(), plan.stats);
}

#[test]
fn a_hind_foothold_at_the_foot_of_a_14_cm_riser() {
    let mut p = planner(AstarConfig::default());
    let map = RegionMap::new(&gym_steps().build());
    let config = p.config().clone();
    let terrain = |x: f64, y: f64| map.height_at(Vector2::new(x, y)).unwrap_or(f64::NEG_INFINITY);
    // The hind left foot `d` before the riser at x = 1.7, square under its hip, front feet up
    // on the pallet: the stance as it touches down, and with the body 0.15 m further on.
    let template = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let stance = |d: f64, ahead: f64| {
        let mut feet = template.map(|f| f + nalgebra::Vector3::new(1.7 - d + 0.52 + ahead, 0.0, 0.0));
        feet[2].x = 1.7 - d;
        for f in feet.iter_mut().take(2) {
            f.z = 0.14;
        }
        feet
    };
    let mut gap = |d: f64, ahead: f64| {
        let feet = stance(d, ahead);
        let (base, o) = p.model_ref().body_pose(&feet, 0.0);
        p.model_mut().legs.foothold_gap_m(2, &feet[2], &base, &o, &terrain, 0.002, 0.1).expect("reachable")
    };
    let figures: Vec<(f64, f64, f64)> = [0.01, 0.015, 0.02, 0.04, 0.15].iter().map(|&d| (d, gap(d, 0.0), gap(d, 0.15))).collect();
    eprintln!("hind left before a 14 cm riser (distance, leg gap at touchdown, 0.15 m on): {figures:?}");
    // The riser rule keeps the foot itself (a 0.025 m sphere) off the riser.
    let feet = stance(0.015, 0.0);
    let foothold = map.project(Vector2::new(1.7 - 0.015, 0.275)).expect("floor");
    let r = safe_step(&config, &map, p.model_mut(), &feet, 0.0, 2, &foothold, 0.0);
    assert!(matches!(r, Err(StepCheck::Riser | StepCheck::EdgeMargin)), "{r:?}");
}

#[test]
fn the_ihmc_simple_stairs_are_climbed_where_the_robot_fits() {
    use crate::ihmc_regions::load_ihmc_dir;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ihmc/20171215_220208_SimpleStairs");
    let scene = load_ihmc_dir(&dir).expect("loads");
    let map = RegionMap::new(&scene.regions);
    let mut p = planner(AstarConfig::default());
    // The scene's start (-0.05, 0.12) leaves LLAMA's hind feet off the 0.4 m of floor before
    // the first step: start 0.4 m further on, hind feet on the floor, front on the second step.
    let centre = Vector2::new(0.35, 0.121);
    let mut start = square_feet(&p, centre, 0.0, 0.0);
    for f in start.iter_mut() {
        f.z = map.height_at(f.xy()).expect("on a tread");
    }
    // The highest stance that fits LLAMA's 1.04 m X-Gait rectangle: hind feet on the third
    // tread, front feet on the top.
    let request = AstarRequest::new(start, 0.0, Vector2::new(1.55, 0.039), 0.0);
    let (plan, feet) = plan_checked(&mut p, &map, &request).expect("a plan");
    assert!(!plan.partial, "{:?}", plan.stats);
    assert!((centre_xy(&feet) - request.goal_xy_world_m).norm() <= p.config().goal_distance_tolerance_m + 1e-9, "{feet:?}");
    assert!(feet[0].z > 0.45 && feet[1].z > 0.45, "front feet on the top: {feet:?}");
    let (gap, at) = smallest_leg_gap(&mut p, &map, &plan);
    eprintln!("IHMC stairs: {} steps, smallest leg gap {gap:.3} m at step {at}, {:?}", plan.steps.len(), plan.stats);
    assert!(gap > 0.0, "legs clear of the treads' edges: {gap} at step {at}");
}

#[test]
fn the_ihmc_stairs_scene_goal_is_reached_within_its_tolerance() {
    use crate::ihmc_regions::load_ihmc_dir;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ihmc/20171215_220208_SimpleStairs");
    let scene = load_ihmc_dir(&dir).expect("loads");
    let map = RegionMap::new(&scene.regions);
    let mut p = planner(AstarConfig::default());
    let mut start = square_feet(&p, Vector2::new(0.35, 0.121), 0.0, 0.0);
    for f in start.iter_mut() {
        f.z = map.height_at(f.xy()).expect("on a tread");
    }
    // The scene's goal (1.98, 0.04) is on the 0.4 m deep top tread: LLAMA's front vertices
    // (2.5) are past the top (2.2), so a stance within the 0.15 m tolerance has its front
    // feet at the top's far edge and its hind feet on the fourth tread, 0.54-0.72 m behind
    // (the paper's step nodes, which keep one stance per step, found none in 5 s).
    let goal = scene.goal_world_m.expect("goal");
    let (plan, feet) = plan_checked(&mut p, &map, &AstarRequest::new(start, 0.0, goal.xy(), 0.0)).expect("a plan");
    assert!(!plan.partial, "{:?}", plan.stats);
    assert!((centre_xy(&feet) - goal.xy()).norm() <= p.config().goal_distance_tolerance_m + 1e-9, "{feet:?}");
    assert!(feet[..2].iter().all(|f| (f.z - 0.5).abs() < 1e-6) && feet[2..].iter().all(|f| (f.z - 0.4).abs() < 1e-6), "{feet:?}");
    let (gap, at) = smallest_leg_gap(&mut p, &map, &plan);
    eprintln!("IHMC stairs, scene goal: {} steps, smallest leg gap {gap:.3} m at step {at}, {:?}", plan.steps.len(), plan.stats);
    assert!(gap > 0.0);
}

#[test]
fn the_rock_field_curb_and_slope_are_crossed_to_the_goal_3_3_m_ahead() {
    let mut p = planner(AstarConfig::default());
    let map = RegionMap::new(&rock_field().build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let (plan, feet) = plan_checked(&mut p, &map, &AstarRequest::new(start, 0.0, Vector2::new(3.3, 0.0), 0.0)).expect("a plan");
    assert!(!plan.partial, "{:?}", plan.stats);
    assert!(feet[0].z > 0.15 && feet[2].z > 0.149, "front feet on the slope, hind on the curb or slope: {feet:?}");
    let (gap, at) = smallest_leg_gap(&mut p, &map, &plan);
    eprintln!("rock field: {} steps, smallest leg gap {gap:.3} m at step {at}, {:?}", plan.steps.len(), plan.stats);
    assert!(gap > 0.0);
}

#[test]
fn stepping_down_a_14_cm_pallet_keeps_the_shins_off_the_edge() {
    // The far side of the gym course: from the pallet top (0.14 m) down to the floor, where a
    // foot just past the drop has its shin over the edge (the leg rule's own tests).
    let mut p = planner(AstarConfig::default());
    let t = TerrainBuilder::new().with(box_top(1, [0.0, 0.0, 0.07], [2.0, 1.6, 0.14], [0.0; 3])).with(box_top(2, [2.5, 0.0, -0.05], [3.0, 2.0, 0.1], [0.0; 3]));
    let map = RegionMap::new(&t.build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.14);
    let (plan, feet) = plan_checked(&mut p, &map, &AstarRequest::new(start, 0.0, Vector2::new(2.2, 0.0), 0.0)).expect("a plan");
    assert!(!plan.partial);
    assert!(feet.iter().all(|f| f.z.abs() < 1e-6), "all down: {feet:?}");
    let (gap, at) = smallest_leg_gap(&mut p, &map, &plan);
    let nearest = plan.steps.iter().filter(|s| s.touchdown_world_m.z.abs() < 1e-6).map(|s| s.touchdown_world_m.x - 1.0).fold(f64::INFINITY, f64::min);
    eprintln!("step down 14 cm: {} steps, smallest leg gap {gap:.3} m at step {at}, nearest floor foothold {nearest:.3} m past the edge, {:?}", plan.steps.len(), plan.stats);
    assert!(gap > 0.0);
}

/// A random terrain: floor strips across the path with gaps of up to 0.25 m, and blocks
/// 4-18 cm high, turned up to 0.4 rad, on them.
fn random_terrain() -> impl Strategy<Value = TerrainBuilder> {
    let strips = prop::collection::vec((0.3f64..0.9, 0.0f64..0.25), 4..7);
    let blocks = prop::collection::vec((0.9f64..3.2, -0.7f64..0.7, 0.15f64..0.5, 0.15f64..0.5, 0.04f64..0.18, -0.4f64..0.4), 0..8);
    (strips, blocks).prop_map(|(strips, blocks)| {
        let mut t = TerrainBuilder::new().with(box_top(1, [0.0, 0.0, -0.05], [1.6, 2.0, 0.1], [0.0; 3]));
        let mut x = 0.8;
        for (k, (length, gap)) in strips.iter().enumerate() {
            x += gap;
            t.push(box_top(100 + k as u32, [x + 0.5 * length, 0.0, -0.05], [*length, 2.0, 0.1], [0.0; 3]));
            x += length;
        }
        for (k, (bx, by, sx, sy, h, yaw)) in blocks.iter().enumerate() {
            t.push(box_top(200 + k as u32, [*bx, *by, 0.5 * h], [*sx, *sy, *h], [0.0, 0.0, *yaw]));
        }
        t
    })
}

#[test]
fn every_plan_over_random_terrain_meets_every_check() {
    let config = Config { cases: 16, rng_seed: RngSeed::Fixed(0x5eed_a57a), failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new(config);
    let planner = std::cell::RefCell::new(planner(AstarConfig { time_limit_s: 1.0, ..Default::default() }));
    let outcomes = std::cell::Cell::new([0usize; 3]);
    let count = |k: usize| {
        let mut o = outcomes.get();
        o[k] += 1;
        outcomes.set(o);
    };
    runner
        .run(&random_terrain(), |terrain| {
            let mut p = planner.borrow_mut();
            let map = RegionMap::new(&terrain.build());
            let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
            let request = AstarRequest::new(start, 0.0, Vector2::new(2.6, 0.0), 0.0);
            match p.plan(&map, &request) {
                Ok(plan) => {
                    count(usize::from(plan.partial));
                    let config = p.config().clone();
                    let r = check_plan(&config, &map, p.model_mut(), &plan.start_feet_world_m, 0.0, &plan.steps);
                    prop_assert!(r.is_ok(), "{r:?}");
                    // Independently of check_plan: margins, reach, height change, foot spacing.
                    let mut feet = plan.start_feet_world_m;
                    for s in &plan.steps {
                        let inside = map.project(s.touchdown_world_m.xy()).map(|q| q.distance_inside_m);
                        prop_assert!(inside.is_some_and(|d| d >= config.min_inside_m - 1e-9), "{inside:?}");
                        prop_assert!(s.quadrant < LEGS);
                        let from = feet[s.quadrant];
                        prop_assert!((s.touchdown_world_m.xy() - from.xy()).norm() <= config.max_step_reach_m + 1e-9);
                        prop_assert!((s.touchdown_world_m.z - from.z).abs() <= config.max_step_height_change_m + 1e-9);
                        feet[s.quadrant] = s.touchdown_world_m;
                        for a in 0..LEGS {
                            for b in a + 1..LEGS {
                                prop_assert!((feet[a].xy() - feet[b].xy()).norm() >= config.min_foot_clearance_m - 1e-9);
                            }
                        }
                    }
                }
                Err(_) => count(2),
            }
            Ok(())
        })
        .expect("every plan passes");
    let outcomes = outcomes.get();
    eprintln!("random terrains: {} complete, {} partial, {} refused", outcomes[0], outcomes[1], outcomes[2]);
    assert!(outcomes[0] >= 4, "most random terrains are crossed: {outcomes:?}");
}
