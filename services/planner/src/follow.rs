//! Walking an A* plan: the planned steps timed with X-Gait, handed to the controller as windows
//! while the robot walks, and replanned from the steps in progress when the map changes or the
//! robot drifts from the plan (the paper's future work, section 7).
//!
//! Owns the goal and the timed steps. [`AstarFollower::plan_to`] plans from the estimated
//! stance, the first step `start_delay_s` from now. [`AstarFollower::replan`] keeps every
//! step that lifts off within `replan_commit_s` (the robot walks on while the search runs),
//! plans on from the stance those steps leave (their touchdowns; a landed foot that drifted
//! from its touchdown where it stands) with the quadrant that is next in X-Gait order, in a
//! search that ends before the first new step, and times the new steps on from the last kept
//! one: the controller gets a plan that continues the current one.
//! [`AstarFollower::drifted`] says when a foot in contact stands further than
//! `replan_drift_m` from where the plan put it. The windows ([`AstarFollower::window`]) have
//! the [`StreamStep`] form of the streaming planner, so both share
//! [`crate::stream::plan_sample`] and [`crate::stream::needs_resend`].

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

use crate::astar::{AstarPlan, AstarPlanError, AstarPlanner, AstarRequest, PlannedStep};
use crate::astar::timing::delay_between;
use crate::terrain_model::TerrainModel;
use crate::stream::StreamStep;
use crate::xgait::LEGS;

/// How an A* plan is walked (`[follow]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FollowConfig {
    /// Delay from a goal to the first lift-off, s. Default 0.5 (as the streaming planner's).
    pub start_delay_s: f64,
    /// Replan when a foot in contact is this far from its planned foothold, m. Default 0.1:
    /// more than step adjustment moves a foot on a walk without pushes (5-6 cm measured), less
    /// than a stone's half width.
    pub replan_drift_m: f64,
    /// Steps ahead in each window (the sample holds 64). Default 64.
    pub window_steps: usize,
    /// A landed foot further than this from its planned foothold replans from where it is
    /// estimated (step adjustment moved it), a nearer one from its planned foothold (the
    /// estimate's noise would move the plan off a stone's margin), m. Default 0.02. Measured:
    /// every landed foot from its estimate, 1 of 5 stepping-stone walks crossed; every one from
    /// its plan, the gym-platform walk with a block revealed mid-walk fell (the adjusted feet
    /// made a stance no step could leave).
    pub trust_estimate_beyond_m: f64,
    /// A replan keeps every step lifting off within this of its start and plans on from them;
    /// its search may take `REPLAN_SEARCH_SHARE` of it (and no more than `[astar]
    /// time_limit_s`), so the new steps reach the controller before the first of them lifts
    /// off, s. Default 0.3. The robot walks on while the planner searches: planned from the
    /// steps started when the search began, a 5 s search (the time limit, on a map that does
    /// not reach the goal yet) sent the stepping-stone walk back to its first stance and every
    /// walk fell 1 m in. Measured through the process chain: with 1 s the gym-platform demo
    /// reached the goal 5 of 10 times (replans on refined block edges came a second late), with
    /// 0.3 s 19 of 20; the stepping stones crossed either way. 0: searches take none of the
    /// robot's time (a harness that holds the simulation while it plans), and a replan keeps
    /// only the steps already started.
    pub replan_commit_s: f64,
}

/// The share of `replan_commit_s` a replan's search may take.
pub const REPLAN_SEARCH_SHARE: f64 = 0.8;

impl Default for FollowConfig {
    fn default() -> Self {
        Self { start_delay_s: 0.5, replan_drift_m: 0.1, window_steps: shared_types::MAX_STEPS, trust_estimate_beyond_m: 0.02, replan_commit_s: 0.3 }
    }
}

/// Why a [`FollowConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FollowConfigError {
    /// A value is not a positive number (`trust_estimate_beyond_m` and `replan_commit_s`: not
    /// zero or positive).
    #[error("follow.{0} must be a positive number")]
    NotPositive(&'static str),
    /// The window cannot hold a step, or more than a plan sample holds.
    #[error("follow.window_steps must lie in 1..={max}")]
    WindowSteps {
        /// The largest window.
        max: usize,
    },
}

impl FollowConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), FollowConfigError> {
        for (key, v, zero_ok) in [("start_delay_s", self.start_delay_s, false), ("replan_drift_m", self.replan_drift_m, false), ("trust_estimate_beyond_m", self.trust_estimate_beyond_m, true), ("replan_commit_s", self.replan_commit_s, true)] {
            if !(v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0))) {
                return Err(FollowConfigError::NotPositive(key));
            }
        }
        if !(1..=shared_types::MAX_STEPS).contains(&self.window_steps) {
            return Err(FollowConfigError::WindowSteps { max: shared_types::MAX_STEPS });
        }
        Ok(())
    }
}

/// The goal of a walk: the stance centre's x-y and the body yaw, world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Stance centre, world x-y, m.
    pub xy_world_m: Vector2<f64>,
    /// Body yaw, world, rad.
    pub yaw_rad: f64,
}

/// An A* plan being walked (module docs).
#[derive(Debug)]
pub struct AstarFollower {
    config: FollowConfig,
    planner: AstarPlanner,
    goal: Option<Goal>,
    steps: Vec<StreamStep>,
    /// Body yaw after each step, parallel to `steps`.
    yaws: Vec<f64>,
    /// When the plan was last made: drift counts on feet that landed since.
    planned_s: f64,
}

impl AstarFollower {
    /// A follower planning with `planner`.
    pub fn new(config: FollowConfig, planner: AstarPlanner) -> Self {
        Self { config, planner, goal: None, steps: Vec::new(), yaws: Vec::new(), planned_s: f64::NEG_INFINITY }
    }

    /// The settings.
    pub fn config(&self) -> &FollowConfig {
        &self.config
    }

    /// The timed steps of the plan (started ones included).
    pub fn steps(&self) -> &[StreamStep] {
        &self.steps
    }

    /// The goal, if one was given.
    pub fn goal(&self) -> Option<Goal> {
        self.goal
    }

    /// Plans to `goal` from `feet_world_m` (body yaw `body_yaw_rad`) on `map`, the first step
    /// lifting off `start_delay_s` after `now_s`; replaces any plan.
    pub fn plan_to(&mut self, now_s: f64, goal: Goal, map: &dyn TerrainModel, feet_world_m: &[Vector3<f64>; LEGS], body_yaw_rad: f64) -> Result<AstarPlan, AstarPlanError> {
        self.goal = Some(goal);
        let first = self.planner.timing().step_order()[0];
        let plan = self.search(map, feet_world_m, body_yaw_rad, first, None)?;
        self.steps.clear();
        self.yaws.clear();
        self.append(&plan.steps, now_s + self.config.start_delay_s, first);
        self.planned_s = now_s;
        Ok(plan)
    }

    /// Takes over `steps` (absolute time), a plan another planner made to `goal` and the
    /// controller is walking, so that [`Self::replan`] continues it; the body yaw after each
    /// step is taken as `body_yaw_rad`, the robot's now. Replaces any plan.
    pub fn adopt(&mut self, goal: Goal, steps: &[StreamStep], body_yaw_rad: f64) {
        self.goal = Some(goal);
        self.steps.clear();
        self.steps.extend_from_slice(steps);
        self.yaws.clear();
        self.yaws.resize(steps.len(), body_yaw_rad);
        self.planned_s = f64::NEG_INFINITY;
    }

    /// Replans on `map` from the steps lifting off by `now_s + replan_commit_s` (module
    /// docs); the feet that have landed stand at `feet_world_m`. Without a goal nothing is
    /// planned; when the search finds no plan the current one is kept and the error returned.
    pub fn replan(&mut self, now_s: f64, map: &dyn TerrainModel, feet_world_m: &[Vector3<f64>; LEGS], body_yaw_rad: f64) -> Result<Option<AstarPlan>, AstarPlanError> {
        let Some(_) = self.goal else { return Ok(None) };
        let commit_s = now_s + self.config.replan_commit_s;
        let kept = self.steps.iter().take_while(|s| s.lift_off_s < commit_s).count();
        // A foot not landed yet lands on its planned foothold; a landed one plans on from it
        // too unless it stands `trust_estimate_beyond_m` off it (the config's docs say why).
        let mut feet = *feet_world_m;
        for s in &self.steps[..kept] {
            let landed = s.touchdown_s <= now_s;
            if !landed || (feet_world_m[s.quadrant] - s.touchdown_world_m).xy().norm() <= self.config.trust_estimate_beyond_m {
                feet[s.quadrant] = s.touchdown_world_m;
            }
        }
        let yaw = self.yaws[..kept].last().copied().unwrap_or(body_yaw_rad);
        let timing = self.planner.timing();
        let (first, lift) = match self.steps[..kept].last() {
            Some(s) => {
                let (next, delay) = timing.next_step(s.quadrant);
                (next, (s.lift_off_s + delay).max(commit_s))
            }
            None => (timing.step_order()[0], commit_s.max(now_s + self.config.start_delay_s)),
        };
        self.planned_s = now_s;
        // A failed search leaves the plan being walked as it was.
        let limit_s = (self.config.replan_commit_s > 0.0).then_some(REPLAN_SEARCH_SHARE * self.config.replan_commit_s);
        let plan = self.search(map, &feet, yaw, first, limit_s)?;
        self.steps.truncate(kept);
        self.yaws.truncate(kept);
        self.append(&plan.steps, lift, first);
        Ok(Some(plan))
    }

    fn search(&mut self, map: &dyn TerrainModel, feet: &[Vector3<f64>; LEGS], yaw: f64, first: usize, time_limit_s: Option<f64>) -> Result<AstarPlan, AstarPlanError> {
        let goal = self.goal.ok_or(AstarPlanError::BadRequest("goal"))?;
        let mut request = AstarRequest::new(*feet, yaw, goal.xy_world_m, goal.yaw_rad);
        request.first_quadrant = first;
        request.time_limit_s = time_limit_s;
        self.planner.plan(map, &request)
    }

    /// Times `steps` from `first_lift_s` in X-Gait order and appends them.
    fn append(&mut self, steps: &[PlannedStep], first_lift_s: f64, first: usize) {
        let timing = *self.planner.timing();
        let mut lift = first_lift_s;
        let mut previous = None;
        for s in steps {
            if let Some(p) = previous {
                lift += delay_between(&timing, p, s.quadrant);
            } else if s.quadrant != first {
                lift += delay_between(&timing, first, s.quadrant);
            }
            previous = Some(s.quadrant);
            self.steps.push(StreamStep { quadrant: s.quadrant, lift_off_s: lift, touchdown_s: lift + timing.swing_s, touchdown_world_m: s.touchdown_world_m, normal_world: s.surface_normal_world, region_id: s.region_id });
            self.yaws.push(s.body_yaw_rad);
        }
    }

    /// Whether a foot in contact (`contacts`) that landed since the plan was made stands
    /// further than `replan_drift_m` from the foothold the plan put it on, at `now_s`.
    pub fn drifted(&self, now_s: f64, feet_world_m: &[Vector3<f64>; LEGS], contacts: [bool; LEGS]) -> bool {
        (0..LEGS).any(|q| {
            let landed = self.steps.iter().rev().find(|s| s.quadrant == q && s.touchdown_s <= now_s && s.touchdown_s > self.planned_s);
            let next_lift = self.steps.iter().find(|s| s.quadrant == q && s.touchdown_s > now_s).map_or(f64::INFINITY, |s| s.lift_off_s);
            contacts[q] && next_lift > now_s && landed.is_some_and(|s| (s.touchdown_world_m - feet_world_m[q]).xy().norm() > self.config.replan_drift_m)
        })
    }

    /// Delays every step lifting off at or after `from_s` by `by_s` (a search that took `by_s`
    /// of the robot's time: its steps were timed from when it began). Nothing for `by_s <= 0`.
    pub fn delay_from(&mut self, from_s: f64, by_s: f64) {
        if !(by_s > 0.0 && by_s.is_finite()) {
            return;
        }
        for s in self.steps.iter_mut().filter(|s| s.lift_off_s >= from_s) {
            s.lift_off_s += by_s;
            s.touchdown_s += by_s;
        }
    }

    /// Whether every step has landed by `now_s`.
    pub fn finished(&self, now_s: f64) -> bool {
        self.steps.last().is_none_or(|s| s.touchdown_s <= now_s)
    }

    /// The steps in progress at `now_s` and the next `window_steps` (as the streaming planner's
    /// window).
    pub fn window(&self, now_s: f64) -> Vec<StreamStep> {
        let in_progress = self.steps.iter().filter(|s| s.lift_off_s < now_s && s.touchdown_s > now_s);
        let ahead = self.steps.iter().filter(|s| s.lift_off_s >= now_s).take(self.config.window_steps);
        in_progress.chain(ahead).copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::astar::{AstarConfig, StepModel};
    use crate::terrain::TerrainBuilder;
    use crate::regions::RegionMap;
    use crate::xgait::XGaitConfig;

    fn follower() -> AstarFollower {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
        let robot = cairn_robots::config::load_robot(&path, None).expect("llama loads");
        let xgait = XGaitConfig { phase_rad: std::f64::consts::FRAC_PI_2, swing_s: 0.4, double_support_s: 0.1, ..Default::default() };
        let model = StepModel::of(&robot, &xgait).expect("model");
        AstarFollower::new(FollowConfig::default(), AstarPlanner::new(AstarConfig::default(), &xgait, model).expect("planner"))
    }

    fn floor() -> RegionMap {
        RegionMap::new(&TerrainBuilder::new().with(crate::terrain::box_top(0, [0.0, 0.0, -0.05], [20.0, 20.0, 0.1], [0.0; 3])).build())
    }

    fn stance() -> [Vector3<f64>; LEGS] {
        [Vector3::new(0.52, 0.275, 0.0), Vector3::new(0.52, -0.275, 0.0), Vector3::new(-0.52, 0.275, 0.0), Vector3::new(-0.52, -0.275, 0.0)]
    }

    #[test]
    fn a_plan_is_timed_in_x_gait_order_and_a_replan_continues_it() {
        let mut f = follower();
        let map = floor();
        let plan = f.plan_to(10.0, Goal { xy_world_m: Vector2::new(2.0, 0.0), yaw_rad: 0.0 }, &map, &stance(), 0.0).expect("a plan on flat ground");
        assert!(!plan.partial && f.steps().len() == plan.steps.len());
        let s = f.steps();
        assert!((s[0].lift_off_s - 10.5).abs() < 1e-12);
        // Amble: a quarter cycle (0.25 s) between lift-offs; in the final square-up a foot
        // already on its vertex keeps its slot empty.
        let gaps: Vec<f64> = s.windows(2).map(|w| (w[1].lift_off_s - w[0].lift_off_s) / 0.25).collect();
        let lift_offs = s.iter().map(|s| s.lift_off_s).collect::<Vec<_>>();
        assert!(gaps.iter().all(|g| g.round() >= 1.0 && (g - g.round()).abs() < 1e-9), "{lift_offs:?}");
        assert!(gaps[..gaps.len() - LEGS].iter().all(|g| (g - 1.0).abs() < 1e-9), "{lift_offs:?}");
        // The robot walks on while the search runs: the steps lifting off within
        // `replan_commit_s` are kept, and the replan goes on from where they leave the feet
        // (the estimate given is the stance before any of them, as a search that began then).
        let commit_s = 11.3 + f.config().replan_commit_s;
        let before: Vec<_> = s.iter().filter(|s| s.lift_off_s < commit_s).copied().collect();
        assert!(before.iter().any(|s| s.lift_off_s >= 11.3), "steps not started yet are kept too");
        f.replan(11.3, &map, &stance(), 0.0).expect("replans");
        let after = f.steps();
        assert_eq!(&after[..before.len()], &before[..], "kept steps are kept as they were");
        assert!(after[before.len()..].iter().all(|s| s.lift_off_s >= commit_s), "new steps lift off after the commit");
        for q in 0..LEGS {
            let kept = before.iter().rev().find(|s| s.quadrant == q).map_or(stance()[q].x, |s| s.touchdown_world_m.x);
            let new = after[before.len()..].iter().find(|s| s.quadrant == q).expect("every foot steps again");
            assert!(new.touchdown_world_m.x >= kept - 1e-9, "foot {q} goes on from {kept}, not back to {}", new.touchdown_world_m.x);
        }
        let next = after[before.len()];
        assert!((next.lift_off_s - before.last().unwrap().lift_off_s - 0.25).abs() < 1e-9, "the new steps continue the clock");
        assert_eq!(next.quadrant, f.planner.timing().next_step(before.last().unwrap().quadrant).0);
        assert!((after.last().unwrap().touchdown_world_m.x - plan.steps.last().unwrap().touchdown_world_m.x).abs() < 0.1, "still to the goal");
        assert!(f.window(11.3).iter().all(|w| w.touchdown_s > 11.3));
    }

    #[test]
    fn a_plan_taken_over_from_another_planner_is_continued_from_its_kept_steps() {
        let (map, goal) = (floor(), Goal { xy_world_m: Vector2::new(2.0, 0.0), yaw_rad: 0.0 });
        let mut a = follower();
        a.plan_to(10.0, goal, &map, &stance(), 0.0).expect("a plans");
        let sent = crate::stream::plan_sample(a.steps(), 1, 9_000_000_000, 0, true);
        let mut b = follower();
        b.adopt(goal, &crate::stream::sample_steps(&sent), 0.0);
        let same = |x: &StreamStep, y: &StreamStep| x.quadrant == y.quadrant && (x.lift_off_s - y.lift_off_s).abs() < 1e-9 && (x.touchdown_s - y.touchdown_s).abs() < 1e-9 && (x.touchdown_world_m - y.touchdown_world_m).norm() < 1e-9;
        assert!(b.steps().len() == a.steps().len() && b.steps().iter().zip(a.steps()).all(|(x, y)| same(x, y)), "the sample's steps, as sent");
        let now = a.steps()[2].lift_off_s + 0.01;
        b.replan(now, &map, &stance(), 0.0).expect("b continues the plan").expect("b has the goal");
        let kept = a.steps().iter().take_while(|s| s.lift_off_s < now + b.config().replan_commit_s).count();
        assert!(kept >= 3 && b.steps()[..kept].iter().zip(a.steps()).all(|(x, y)| same(x, y)), "the steps under way are kept");
        assert!(b.steps().len() > kept && b.steps()[kept].lift_off_s >= now + b.config().replan_commit_s - 1e-9, "new steps follow them");
    }

    #[test]
    fn without_a_commit_a_replan_keeps_only_the_started_steps() {
        let mut f = follower();
        f.config.replan_commit_s = 0.0;
        let map = floor();
        f.plan_to(10.0, Goal { xy_world_m: Vector2::new(2.0, 0.0), yaw_rad: 0.0 }, &map, &stance(), 0.0).expect("plan");
        let started = f.steps().iter().filter(|s| s.lift_off_s < 11.3).count();
        let feet = f.steps()[..started].iter().fold(stance(), |mut feet, s| {
            feet[s.quadrant] = s.touchdown_world_m;
            feet
        });
        f.replan(11.3, &map, &feet, 0.0).expect("replans");
        let next = f.steps()[started];
        assert!(next.lift_off_s >= 11.3 && next.lift_off_s < 11.3 + 0.25 + 1e-9, "the first new step lifts off next: {}", next.lift_off_s);
        assert_eq!(FollowConfig { replan_commit_s: -1.0, ..Default::default() }.validate(), Err(FollowConfigError::NotPositive("replan_commit_s")));
    }

    #[test]
    fn a_foot_off_its_foothold_is_drift() {
        let mut f = follower();
        f.plan_to(0.0, Goal { xy_world_m: Vector2::new(1.0, 0.0), yaw_rad: 0.0 }, &floor(), &stance(), 0.0).expect("plan");
        let first = f.steps()[0];
        let t = first.touchdown_s + 0.01;
        let mut feet = stance();
        feet[first.quadrant] = first.touchdown_world_m;
        assert!(!f.drifted(t, &feet, [true; LEGS]));
        feet[first.quadrant].x += 0.15;
        assert!(f.drifted(t, &feet, [true; LEGS]));
        assert!(!f.drifted(t, &feet, { let mut c = [true; LEGS]; c[first.quadrant] = false; c }), "a foot in the air is not drift");
    }
}
