//! The A* planner process's loop: plans to each new goal (`operator/goal`) from the estimated
//! stance over the newest terrain model (`terrain`: planar regions or the height map), hands
//! the controller the plan's windows as the robot walks, and replans from the steps in progress when a new terrain sample arrives or a foot
//! drifts from its foothold ([`crate::follow`]). A goal that has no plan is logged with the
//! reason and searched for again, from the stance, whenever a new terrain sample arrives;
//! meanwhile the robot finishes the steps already started and stands. Plan times count from
//! the estimator state's stamp, as the streaming planner's.

use std::path::Path;
use std::time::Duration;

use cairn_robots::config::load_robot;
use cairn_runtime::clock::monotonic_ns;
use cairn_runtime::process::{Shutdown, Systemd};
use cairn_runtime::{Publisher, Runtime, Subscriber, Wake};
use nalgebra::{Vector2, Vector3};
use shared_types::channels::{ESTIMATOR_STATE, FOOTSTEP_PLAN, GOAL_POSE};
use shared_types::{EstimatorState, FootstepPlan, GoalPose};
use tracing::{info, warn};

use crate::astar::{AstarPlan, AstarPlanError, AstarPlanner, StepModel};
use crate::config::PlannerConfig;
use crate::follow::{AstarFollower, Goal};
use crate::process::{base_yaw_rad, gait_of, PlannerRunError, Terrain, TerrainInput};
use crate::stream::{sample_steps, PlanOutbox};

/// What an A* run did, for the log.
#[derive(Debug, Clone, Copy, Default)]
pub struct AstarRunSummary {
    /// Goals received.
    pub goals: u64,
    /// Plans made (first plans and replans).
    pub plans: u64,
    /// Searches that found no plan.
    pub failures: u64,
    /// Windows published.
    pub windows: u64,
}

/// Loads `config_path`, joins the deployment and plans to goals until SIGTERM.
pub fn run_astar_process(config_path: &Path) -> Result<AstarRunSummary, PlannerRunError> {
    let config = PlannerConfig::load(config_path)?;
    let robot = load_robot(&config.robot_config, None)?;
    let model = StepModel::of(&robot, &config.xgait).map_err(|e| PlannerRunError::Astar(e.to_string()))?;
    let planner = AstarPlanner::new(config.astar.clone(), &config.xgait, model).map_err(|e| PlannerRunError::Astar(e.to_string()))?;
    let shutdown = Shutdown::install().map_err(PlannerRunError::Signals)?;
    let runtime = Runtime::from_env("planner-astar")?;
    let follower = AstarFollower::new(config.follow, planner);
    info!("astar planner ready: lattice {} m, time limit {} s", config.astar.lattice_m, config.astar.time_limit_s);
    run_astar(&runtime, &config, follower, &robot, &shutdown)
}

struct Channels {
    estimates: Subscriber<EstimatorState>,
    goals: Subscriber<GoalPose>,
    terrain_samples: TerrainInput,
    plans: Publisher<FootstepPlan>,
    /// The plan channel read back: the plan another planner sent, for a hot-swap's take-over.
    sent_plans: Subscriber<FootstepPlan>,
}

/// Runs `follower` on the channels of `runtime` until `shutdown`.
pub fn run_astar(runtime: &Runtime, config: &PlannerConfig, mut follower: AstarFollower, robot: &cairn_robots::config::Robot, shutdown: &Shutdown) -> Result<AstarRunSummary, PlannerRunError> {
    let mut ch = Channels {
        estimates: runtime.subscriber_with(&ESTIMATOR_STATE, ESTIMATOR_STATE.spec.buffer, Wake::Poll)?,
        goals: runtime.subscriber_with(&GOAL_POSE, GOAL_POSE.spec.buffer, Wake::Poll)?,
        terrain_samples: TerrainInput::open(runtime, config)?,
        plans: runtime.publisher(&FOOTSTEP_PLAN)?,
        sent_plans: runtime.subscriber_with(&FOOTSTEP_PLAN, FOOTSTEP_PLAN.spec.buffer, Wake::Poll)?,
    };
    let own_writer = runtime.writer_id();
    let mut others_plan: Option<FootstepPlan> = None;
    let base_to_centre = stance_centre_offset(robot);
    let mut systemd = Systemd::from_env();
    systemd.ready();
    let period = Duration::from_secs_f64(1.0 / config.update_rate_hz);
    let (mut map, mut outbox, mut gait) = (Terrain::default(), PlanOutbox::default(), gait_of(&config.xgait));
    let mut summary = AstarRunSummary::default();
    let mut unplanned: Option<Goal> = None;
    while !shutdown.requested() {
        std::thread::sleep(period);
        // Every turn of the loop, estimates or not: waiting for a restarting controller is not
        // a hang (a search is bounded by `astar.time_limit_s`).
        systemd.keep_alive(monotonic_ns());
        // A planner started after this one (a hot-swap's replacement) gets the newest plan
        // from the channel's history, to take it over.
        if let Err(e) = ch.plans.update_connections() {
            warn!("plan channel: {e}");
        }
        while let Some(p) = ch.sent_plans.receive() {
            if p.header.writer_id != own_writer {
                others_plan = Some(*p);
            }
        }
        let Some(est) = ch.estimates.latest() else { continue };
        let est = *est;
        let now_s = est.header.stamp_ns as f64 * 1e-9;
        let new_map = ch.terrain_samples.poll();
        let map_changed = new_map.is_some();
        if let Some(m) = new_map {
            map = m;
        }
        let new_goal = ch.goals.latest().map(|g| {
            summary.goals += 1;
            gait = shared_types::Gait::from_code(g.gait).unwrap_or(gait);
            let centre = Vector2::new(g.position_world_m[0], g.position_world_m[1]) + nalgebra::Rotation2::new(g.yaw_world_rad) * base_to_centre;
            Goal { xy_world_m: centre, yaw_rad: g.yaw_world_rad }
        });
        if new_goal.is_some() {
            unplanned = new_goal;
        }
        let searched = search(&mut follower, &mut unplanned, new_goal.is_some(), map_changed, map.model(), &est, others_plan.as_ref());
        if !follower.steps().is_empty() {
            others_plan = None;
        }
        // The search took the robot's time too (a lockstep simulation runs on meanwhile). A
        // first plan, the robot standing, is timed from when the search began: its steps start
        // that much later, counted from the newest estimate. A replan's new steps follow the
        // steps it kept, which the search ended before.
        let (mut now_s, mut stamp_ns) = (now_s, est.header.stamp_ns);
        if let Some((Ok(Some(_)), fresh)) = &searched {
            if let Some(later) = ch.estimates.latest() {
                let later_s = later.header.stamp_ns as f64 * 1e-9;
                if *fresh {
                    follower.delay_from(now_s, later_s - now_s);
                }
                (now_s, stamp_ns) = (later_s, later.header.stamp_ns);
            }
        }
        let result = searched.map(|(r, _)| r);
        match result {
            Some(Ok(Some(plan))) => {
                summary.plans += 1;
                info!("planned {} steps ({} expanded, {:?}{})", plan.steps.len(), plan.stats.expanded, plan.stats.elapsed, if plan.partial { ", partial: the time limit ended it" } else { "" });
            }
            Some(Err(e)) => {
                summary.failures += 1;
                warn!("no plan: {e}");
            }
            _ => {}
        }
        let window = follower.window(now_s);
        if let Some(plan) = outbox.due(&window, now_s, config.follow.window_steps, stamp_ns, gait as u8, config.step_adjustment) {
            match ch.plans.publish(|p| *p = plan) {
                Ok(_) => summary.windows += 1,
                Err(e) => {
                    outbox.undelivered();
                    warn!("plan publish failed: {e}");
                }
            }
        }
    }
    systemd.stopping();
    info!("astar planner stopped: {summary:?}");
    Ok(summary)
}

/// Plans to `unplanned` (the newest goal, while it has no plan: the terrain ahead not seen yet)
/// when it is new or the terrain changed, else replans the plan being walked when the terrain
/// changed or a foot drifted from its foothold; `None` when nothing was searched, else the
/// result and whether it was a first plan (not a replan). A follower with no plan yet that is
/// handed `others_plan`, the plan another planner sent and the controller is walking (this
/// process replaces it in a hot-swap), takes it over and replans on from it instead.
fn search(follower: &mut AstarFollower, unplanned: &mut Option<Goal>, new_goal: bool, map_changed: bool, map: &dyn crate::terrain_model::TerrainModel, est: &EstimatorState, others_plan: Option<&FootstepPlan>) -> Option<(Result<Option<AstarPlan>, AstarPlanError>, bool)> {
    let now_s = est.header.stamp_ns as f64 * 1e-9;
    let feet = est.foot_pos_world_m.map(Vector3::from);
    let yaw = base_yaw_rad(est);
    // Another planner's plan still being walked, taken over by a follower with none of its own.
    let taken_over = others_plan.filter(|_| follower.steps().is_empty()).map(|p| (p.header.writer_id, sample_steps(p))).filter(|(_, s)| s.last().is_some_and(|s| s.touchdown_s > now_s));
    if let (Some(goal), Some((writer_id, steps))) = (*unplanned, taken_over) {
        info!("taking over the plan of planner pid {} ({} steps)", cairn_runtime::writer_pid(writer_id), steps.len());
        follower.adopt(goal, &steps, yaw);
        *unplanned = None;
        return Some((follower.replan(now_s, map, &feet, yaw), false));
    }
    if let Some(goal) = unplanned.filter(|_| new_goal || map_changed) {
        let r = follower.plan_to(now_s, goal, map, &feet, yaw);
        if r.is_ok() {
            *unplanned = None;
        }
        Some((r.map(Some), true))
    } else if !follower.finished(now_s) && (map_changed || follower.drifted(now_s, &feet, est.contact.map(|c| c != 0))) {
        Some((follower.replan(now_s, map, &feet, yaw), false))
    } else {
        None
    }
}

/// The stance centre relative to the base at the nominal stance, body x-y: a goal names the
/// base's pose, the planner the stance's.
fn stance_centre_offset(robot: &cairn_robots::config::Robot) -> Vector2<f64> {
    let feet = cairn_robots::nominal::nominal_feet_base_m(robot);
    feet.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / feet.len().max(1) as f64
}

