//! Walking the closed loop to a goal with the A* planner: [`GoalWalker`] plans from the
//! estimated stance over the loop's planar regions ([`ClosedLoop::regions`]), sends the
//! controller the plan's windows as the robot walks, and replans from the steps in progress
//! when the regions change or a foot drifts from its planned foothold
//! (`cairn_planner::follow`), as the planner process does with the map channel.
//!
//! The regions come from one of three places: the loop's as they are, the terrain truth
//! re-expressed in the estimator's frame once a second ([`GoalWalker::perceive`], a perfect
//! perception), or the perception pipeline fed the simulator's LIDAR sweeps
//! ([`GoalWalker::perception`], nothing of the course's geometry). A first search that finds
//! no plan (nothing mapped yet) is retried whenever the regions change, for
//! [`FIRST_PLAN_WAIT_S`] at most.

use cairn_planner::astar::{AstarConfig, AstarPlanError, AstarPlanner, AstarPlannerBuildError, StepModel, StepModelBuildError};
use cairn_planner::follow::{AstarFollower, FollowConfig, Goal};
use cairn_planner::regions::RegionMap;
use cairn_planner::stream::{PlanOutbox, StreamStep};
use cairn_planner::xgait::{preset_phase_rad, XGaitConfig};
use nalgebra::Vector2;
use shared_types::Gait;

use crate::closed_loop::ClosedLoop;
use crate::drive::UPDATE_PERIOD_S;
use crate::perceive::LoopPerception;
use crate::source::StepSource;

/// Why a goal walker could not be built.
#[derive(Debug, thiserror::Error)]
pub enum GoalWalkerBuildError {
    /// The robot has no step model.
    #[error(transparent)]
    Model(#[from] StepModelBuildError),
    /// The planner refused its config.
    #[error(transparent)]
    Planner(#[from] AstarPlannerBuildError),
}

/// The gait of a goal walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalGait {
    /// The preset.
    pub gait: Gait,
    /// Swing, s.
    pub swing_s: f64,
    /// Double support at each end, s.
    pub double_support_s: f64,
    /// Whether the controller may adjust the steps (the paper's stepping stones: no).
    pub step_adjustment: bool,
}

/// An A* walk to a goal (module docs).
pub struct GoalWalker {
    follower: AstarFollower,
    gait: GoalGait,
    goal: Goal,
    outbox: PlanOutbox,
    next_update_s: f64,
    start_s: f64,
    start_body: Option<(Vector2<f64>, f64)>,
    regions_fingerprint: u64,
    /// When the first search ran (NaN before).
    first_search_s: f64,
    /// Plans made (the first and every replan).
    pub plans: usize,
    /// Expansions of the last search.
    pub last_expanded: usize,
    /// Whether the last plan was partial (the time limit ended it short of the goal).
    pub partial: bool,
    /// Why the last search found no plan, if it did not.
    pub error: Option<AstarPlanError>,
    /// Every search that found no plan: when (s, the loop's clock) and why.
    pub plan_errors: Vec<(f64, AstarPlanError)>,
    /// The terrain truth a perfect perception re-expresses in the controller's frame every
    /// [`PERCEPTION_PERIOD_S`] ([`ClosedLoop::perceived_regions`]); `None`: the loop's regions
    /// are used as they are.
    pub perceive: Option<Box<shared_types::PlanarRegions>>,
    next_perception_s: f64,
    /// A scripted change of the terrain truth: from this time (s after the first lift-off)
    /// the perception sees these regions instead (a block coming into view).
    pub reveal: Option<(f64, Box<shared_types::PlanarRegions>)>,
    /// The perception pipeline on the loop's LIDAR sweeps (the simulator's LIDAR on): stepped
    /// every period (a sweep is there for one period only), its regions become the loop's
    /// after every sweep it integrates. Set it, not [`GoalWalker::perceive`].
    pub perception: Option<LoopPerception>,
}

/// How long a walker whose first search found no plan keeps retrying on new regions before it
/// gives up (done, never walked), s after its first search: a few sweeps at 1 Hz.
pub const FIRST_PLAN_WAIT_S: f64 = 10.0;

/// How often the emulated perception publishes regions, s (the planar-regions channel's 1 Hz).
pub const PERCEPTION_PERIOD_S: f64 = 1.0;

/// A cheap fingerprint of the regions a loop holds (their bytes, FNV-1a).
fn fingerprint(l: &ClosedLoop) -> u64 {
    let Some(r) = l.regions.as_deref() else { return 0 };
    let n = (r.len as usize).min(r.regions.len());
    bytemuck::cast_slice::<_, u8>(&r.regions[..n]).iter().fold(0xcbf2_9ce4_8422_2325u64 ^ n as u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

impl GoalWalker {
    /// A walker to `goal` in `gait` for the loop's robot, planning with `astar`.
    pub fn new(l: &ClosedLoop, gait: GoalGait, astar: AstarConfig, goal: Goal) -> Result<Self, GoalWalkerBuildError> {
        let xgait = XGaitConfig { phase_rad: preset_phase_rad(gait.gait), swing_s: gait.swing_s, double_support_s: gait.double_support_s, ..XGaitConfig::default() };
        let model = StepModel::of(&l.robot, &xgait)?;
        let planner = AstarPlanner::new(astar, &xgait, model)?;
        // The loop waits for each search: it takes no simulated time, so a replan need keep
        // only the steps already started.
        let follower = AstarFollower::new(FollowConfig { replan_commit_s: 0.0, ..FollowConfig::default() }, planner);
        Ok(Self { follower, gait, goal, outbox: PlanOutbox::default(), next_update_s: l.now_s(), start_s: f64::NAN, start_body: None, regions_fingerprint: 0, plans: 0, last_expanded: 0, partial: false, error: None, plan_errors: Vec::new(), perceive: None, next_perception_s: l.now_s(), reveal: None, perception: None, first_search_s: f64::NAN })
    }

    /// Whether a walker that has no plan yet has stopped retrying by `now_s`.
    fn gave_up(&self, now_s: f64) -> bool {
        self.plans == 0 && now_s >= self.first_search_s + FIRST_PLAN_WAIT_S
    }

    /// The timed steps planned so far.
    pub fn steps(&self) -> &[StreamStep] {
        self.follower.steps()
    }

    fn plan(&mut self, l: &ClosedLoop, now_s: f64, first: bool) {
        let Some(est) = l.controller.estimate() else { return };
        let map = l.regions.as_deref().map(RegionMap::new).unwrap_or_else(RegionMap::empty);
        let yaw = est.base_orientation_world.euler_angles().2;
        let result = if first { self.follower.plan_to(now_s, self.goal, &map, &est.foot_position_world_m, yaw).map(Some) } else { self.follower.replan(now_s, &map, &est.foot_position_world_m, yaw) };
        match result {
            Ok(Some(plan)) => {
                self.plans += 1;
                self.last_expanded = plan.stats.expanded;
                self.partial = plan.partial;
                self.error = None;
            }
            Ok(None) => {}
            Err(e) => {
                self.plan_errors.push((now_s, e.clone()));
                self.error = Some(e);
            }
        }
    }
}

impl StepSource for GoalWalker {
    fn step(&mut self, l: &mut ClosedLoop) {
        if let Some(p) = &mut self.perception {
            if let Some(regions) = p.step(l) {
                l.regions = Some(regions);
            }
        }
        let now_s = l.now_s();
        if now_s + 1e-9 < self.next_update_s {
            return;
        }
        self.next_update_s += UPDATE_PERIOD_S;
        if self.reveal.as_ref().is_some_and(|(t, _)| now_s >= self.start_s + t) {
            if let Some((_, truth)) = self.reveal.take() {
                self.perceive = Some(truth);
                self.next_perception_s = now_s;
            }
        }
        if let Some(truth) = &self.perceive {
            if now_s + 1e-9 >= self.next_perception_s {
                self.next_perception_s += PERCEPTION_PERIOD_S;
                if let Some(r) = l.perceived_regions(truth) {
                    l.regions = Some(r);
                }
            }
        }
        let fp = fingerprint(l);
        if self.start_s.is_nan() {
            let Some(est) = l.controller.estimate() else { return };
            let centre = est.foot_position_world_m.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / 4.0;
            self.start_body = Some((centre, est.base_orientation_world.euler_angles().2));
            self.start_s = now_s + self.follower.config().start_delay_s;
            self.first_search_s = now_s;
            self.regions_fingerprint = fp;
            self.plan(l, now_s, true);
        } else if self.plans == 0 {
            // No plan yet: search again from the stance whenever the map changes.
            if fp != self.regions_fingerprint && !self.gave_up(now_s) {
                self.regions_fingerprint = fp;
                self.plan(l, now_s, true);
            }
        } else if !self.follower.finished(now_s) {
            let drifted = l.controller.estimate().is_some_and(|est| self.follower.drifted(now_s, &est.foot_position_world_m, l.out.status.contact.map(|c| c != 0)));
            if fp != self.regions_fingerprint || drifted {
                self.regions_fingerprint = fp;
                self.plan(l, now_s, false);
            }
        }
        let window = self.follower.window(now_s);
        if let Some(plan) = self.outbox.due(&window, now_s, self.follower.config().window_steps, 0, self.gait.gait as u8, self.gait.step_adjustment) {
            l.send_plan(&plan);
        }
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn done(&self, now_s: f64) -> bool {
        !self.start_s.is_nan() && (if self.plans == 0 { self.gave_up(now_s) } else { self.follower.finished(now_s) })
    }

    fn body_start(&self) -> Option<(Vector2<f64>, f64)> {
        self.start_body
    }

    /// The stance centre of the plan's last footholds, facing the goal's yaw.
    fn body_end(&self) -> Option<(Vector2<f64>, f64)> {
        let mut last = [None; 4];
        for s in self.follower.steps() {
            last[s.quadrant] = Some(s.touchdown_world_m.xy());
        }
        let feet: Option<Vec<_>> = last.into_iter().collect();
        feet.map(|f| (f.iter().sum::<Vector2<f64>>() / 4.0, self.goal.yaw_rad)).or(self.start_body)
    }
}
