//! Flat-ground plans, timing and the planner's errors.

use std::path::Path;

use nalgebra::{Vector2, Vector3};

use super::stance::{centre_xy, wrap_angle};
use super::*;
use crate::regions::RegionMap;
use crate::terrain::{box_top, TerrainBuilder};
use crate::xgait::{XGaitConfig, XGaitTiming, LEGS};

pub(super) fn llama_model(xgait: &XGaitConfig) -> StepModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
    let robot = cairn_robots::config::load_robot(&path, None).expect("LLAMA loads");
    StepModel::of(&robot, xgait).expect("model builds")
}

pub(super) fn planner(config: AstarConfig) -> AstarPlanner {
    let xgait = XGaitConfig::default();
    AstarPlanner::new(config, &xgait, llama_model(&xgait)).expect("valid")
}

/// The feet at the X-Gait rectangle centred at `centre` turned by `yaw`, at height `z`.
pub(super) fn square_feet(p: &AstarPlanner, centre: Vector2<f64>, yaw: f64, z: f64) -> Feet {
    let r = p.model_ref().rectangle;
    std::array::from_fn(|q| {
        let v = centre + nalgebra::Rotation2::new(yaw) * r.vertex_body(q);
        Vector3::new(v.x, v.y, z)
    })
}

/// Plans and checks the plan with [`check_plan`]; the plan and the final stance.
pub(super) fn plan_checked(p: &mut AstarPlanner, map: &RegionMap, request: &AstarRequest) -> Result<(AstarPlan, Feet), AstarPlanError> {
    let plan = p.plan(map, request)?;
    let config = p.config().clone();
    let start = plan.start_feet_world_m;
    check_plan(&config, map, p.model_mut(), &start, request.body_yaw_rad, &plan.steps).unwrap_or_else(|e| panic!("plan fails its own checks: {e}"));
    let mut feet = start;
    for s in &plan.steps {
        feet[s.quadrant] = s.touchdown_world_m;
    }
    Ok((plan, feet))
}

fn flat() -> RegionMap {
    RegionMap::new(&TerrainBuilder::new().with(box_top(1, [1.0, 0.0, -0.05], [8.0, 6.0, 0.1], [0.0; 3])).build())
}

#[test]
fn flat_ground_reaches_a_goal_two_metres_ahead_and_squares_up() {
    let mut p = planner(AstarConfig::default());
    let map = flat();
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let request = AstarRequest::new(start, 0.0, Vector2::new(2.0, 0.0), 0.0);
    let (plan, feet) = plan_checked(&mut p, &map, &request).expect("a plan");
    assert!(!plan.partial);
    let c = centre_xy(&feet);
    assert!((c - Vector2::new(2.0, 0.0)).norm() < 0.08, "final centre {c}");
    let r = p.model_ref().rectangle;
    for (q, foot) in feet.iter().enumerate() {
        assert!((foot.xy() - (Vector2::new(2.0, 0.0) + r.vertex_body(q))).norm() < 0.05, "foot {q} squared up: {foot}");
    }
    // Steps follow the X-Gait order (trot: HL, FR, HR, FL).
    let order = p.timing().step_order();
    let first = order.iter().position(|&q| q == plan.steps[0].quadrant).expect("a quadrant");
    for (i, s) in plan.steps.iter().take(12).enumerate() {
        assert_eq!(s.quadrant, order[(first + i) % LEGS], "step {i}");
    }
    assert!(plan.steps.len() < 60, "{} steps for 2 m", plan.steps.len());
    eprintln!("flat 2 m: {} steps, {:?}", plan.steps.len(), plan.stats);
}

#[test]
fn flat_ground_reaches_a_goal_turned_ninety_degrees() {
    let mut p = planner(AstarConfig::default());
    let map = flat();
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let goal_yaw = std::f64::consts::FRAC_PI_2;
    let request = AstarRequest::new(start, 0.0, Vector2::new(0.5, 0.5), goal_yaw);
    let (plan, feet) = plan_checked(&mut p, &map, &request).expect("a plan");
    assert!(!plan.partial);
    let last = plan.steps.last().expect("steps");
    assert!(wrap_angle(last.body_yaw_rad - goal_yaw).abs() <= p.config().goal_yaw_tolerance() + 1e-9, "{}", last.body_yaw_rad);
    assert!((centre_xy(&feet) - Vector2::new(0.5, 0.5)).norm() < 0.08, "centre {:?} feet {:?} steps {:?}", centre_xy(&feet).as_slice(), feet.map(|f| [f.x, f.y]), plan.steps[plan.steps.len().saturating_sub(6)..].iter().map(|s| (s.quadrant, s.touchdown_world_m.x, s.touchdown_world_m.y, s.body_yaw_rad)).collect::<Vec<_>>());
    eprintln!("turn: {} steps, {:?}", plan.steps.len(), plan.stats);
}

#[test]
fn the_start_must_stand_on_or_next_to_a_region_and_the_request_be_finite() {
    let mut p = planner(AstarConfig::default());
    let map = flat();
    // The stance by the region's edge at y = -3, the front right foot past it by a few
    // centimetres (ground the map has not seen): it starts where it stands.
    let mut start = square_feet(&p, Vector2::new(0.0, -2.8), 0.0, 0.0);
    assert!(start[1].y < -3.0 - AstarConfig::default().max_wiggle_m && start[1].y > -3.0 - AstarConfig::default().start_off_region_m, "{:?}", start[1]);
    let plan = p.plan(&map, &AstarRequest::new(start, 0.0, Vector2::new(1.0, -2.8), 0.0)).expect("a plan from a foot next to the region");
    assert_eq!(plan.start_feet_world_m[1], start[1]);
    start[1].y = -5.0;
    let r = p.plan(&map, &AstarRequest::new(start, 0.0, Vector2::new(1.0, 0.0), 0.0));
    assert_eq!(r, Err(AstarPlanError::StartNotOnRegion { quadrant: 1 }));
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let r = p.plan(&map, &AstarRequest::new(start, f64::NAN, Vector2::new(1.0, 0.0), 0.0));
    assert_eq!(r, Err(AstarPlanError::BadRequest("body_yaw_rad")));
    assert!(matches!(p.plan(&RegionMap::empty(), &AstarRequest::new(start, 0.0, Vector2::new(1.0, 0.0), 0.0)), Err(AstarPlanError::StartNotOnRegion { quadrant: 0 })));
}

#[test]
fn a_tiny_time_limit_returns_a_partial_plan_nearer_the_goal() {
    // 1 us: the search stops at its first clock reading, after 16 expansions, far short of a
    // goal 6 m away.
    let mut p = planner(AstarConfig { time_limit_s: 1e-6, ..Default::default() });
    let map = RegionMap::new(&TerrainBuilder::new().with(box_top(1, [3.0, 0.0, -0.05], [8.0, 2.0, 0.1], [0.0; 3])).build());
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let request = AstarRequest::new(start, 0.0, Vector2::new(6.0, 0.0), 0.0);
    let (plan, feet) = plan_checked(&mut p, &map, &request).expect("a partial plan");
    assert!(plan.partial);
    assert_eq!(plan.stats.expanded, 16);
    assert!(centre_xy(&feet).x > 0.1, "progress toward the goal: {}", centre_xy(&feet).x);
}

#[test]
fn waypoints_bend_the_route() {
    let mut p = planner(AstarConfig::default());
    let map = flat();
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let widest = |plan: &AstarPlan| plan.steps.iter().map(|s| s.touchdown_world_m.y).fold(f64::NEG_INFINITY, f64::max);
    let mut request = AstarRequest::new(start, 0.0, Vector2::new(2.0, 0.0), 0.0);
    let (straight, _) = plan_checked(&mut p, &map, &request).expect("a plan");
    request.waypoints_world_m = vec![Vector2::new(1.0, 0.8)];
    let (bent, _) = plan_checked(&mut p, &map, &request).expect("a plan");
    assert!(widest(&bent) > widest(&straight) + 0.1, "toward the waypoint: {} vs {}", widest(&bent), widest(&straight));
}

#[test]
fn the_plan_is_timed_in_step_order_with_the_xgait_delays() {
    let mut p = planner(AstarConfig::default());
    let map = flat();
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let plan = p.plan(&map, &AstarRequest::new(start, 0.0, Vector2::new(2.0, 0.0), 0.0)).expect("a plan");
    let timing = XGaitTiming { phase_rad: std::f64::consts::FRAC_PI_2, swing_s: 0.3, double_support_s: 0.1 };
    let w = footstep_window(&plan.steps, &timing, 0.5, 7, 1000, shared_types::Gait::Amble, false);
    assert_eq!(w.taken, plan.steps.len().min(shared_types::MAX_STEPS));
    assert_eq!((w.plan.plan_id, w.plan.start_ns, w.plan.len as usize), (7, 1000, w.taken));
    assert_eq!(w.plan.steps[0].start_time_s, 0.5);
    for k in 1..w.taken {
        let (a, b) = (&w.plan.steps[k - 1], &w.plan.steps[k]);
        let expected = timing::delay_between(&timing, a.quadrant as usize, b.quadrant as usize);
        assert!((b.start_time_s - a.start_time_s - expected).abs() < 1e-12);
        assert!((b.end_time_s - b.start_time_s - 0.3).abs() < 1e-12);
    }
    assert!(shared_types::Validate::validate(&w.plan).is_ok());
    let long: Vec<PlannedStep> = plan.steps.iter().cycle().take(70).copied().collect();
    let w = footstep_window(&long, &timing, 0.0, 1, 0, shared_types::Gait::Amble, true);
    assert_eq!(w.taken, shared_types::MAX_STEPS);
    assert!(w.next_lift_off_s > w.plan.steps[63].start_time_s);
}

#[test]
fn check_plan_finds_a_tampered_step() {
    let mut p = planner(AstarConfig::default());
    let map = flat();
    let start = square_feet(&p, Vector2::zeros(), 0.0, 0.0);
    let plan = p.plan(&map, &AstarRequest::new(start, 0.0, Vector2::new(2.0, 0.0), 0.0)).expect("a plan");
    let config = p.config().clone();
    let start = plan.start_feet_world_m;
    let mut long = plan.steps.clone();
    long[3].touchdown_world_m.x += 0.6;
    assert!(matches!(check_plan(&config, &map, p.model_mut(), &start, 0.0, &long), Err(StepViolation::Check { index: 3, .. })));
    let mut high = plan.steps.clone();
    high[2].touchdown_world_m.z += 0.05;
    assert_eq!(check_plan(&config, &map, p.model_mut(), &start, 0.0, &high), Err(StepViolation::NotOnRegion { index: 2 }));
    let mut off = plan.steps.clone();
    off[1].touchdown_world_m.y = 9.0;
    assert_eq!(check_plan(&config, &map, p.model_mut(), &start, 0.0, &off), Err(StepViolation::NotOnRegion { index: 1 }));
    let mut crossed = plan.steps.clone();
    crossed[0].touchdown_world_m = start[crate::xgait::opposite_side(crossed[0].quadrant)] + Vector3::new(0.02, 0.0, 0.0);
    assert!(matches!(check_plan(&config, &map, p.model_mut(), &start, 0.0, &crossed), Err(StepViolation::Check { index: 0, .. })));
}
