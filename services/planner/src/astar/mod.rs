//! The A* footstep planner of the paper's section 4.2 (Algorithm 1), after IHMC's open-source
//! quadruped ("paw") planner.
//!
//! A graph node is one footstep on a 6 cm x-y lattice and a body yaw on a 36-cell yaw
//! lattice, with the quadrant that took it; its full stance, the other three feet, comes from
//! the route that reached it. Nodes are hashed and compared by the whole stance (the four
//! feet's cells, the yaw cell and the quadrant, as IHMC's paw planner does) or, with
//! `full_stance_nodes = false`, by the step alone (the paper's node: one stance per step), so
//! the graph keeps the best route to each. The next quadrant follows the X-Gait step order of
//! the phase ([`crate::xgait::XGaitTiming::next_step`]). `expand` places candidates at
//! configured x-y offsets around the X-Gait rectangle's vertex (the rectangle centred on the
//! stance, turned by each candidate yaw offset), `doProjection` is
//! [`crate::terrain_model::TerrainModel::project_inside`] (planar regions or the height map), `safeStep` is [`checks::safe_step`], and
//! the edge cost and the heuristic are in [`search`]. A lattice flood fill first checks that
//! single-foot steps within reach can connect the start to the goal at all ([`reach`]), so an
//! impossible goal fails at once instead of at the time limit.
//!
//! Modules: [`config`] (`[astar]`), [`stance`] (the stance, the body pose and the robot
//! geometry), [`checks`] (`safeStep`, [`checks::check_plan`]), [`reach`], [`search`]
//! (Algorithm 1), [`timing`] (the plan timed with X-Gait into [`shared_types::FootstepPlan`]
//! windows).

pub mod checks;
pub mod config;
pub mod reach;
pub mod search;
pub mod stance;
pub mod timing;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_terrain;

use std::time::Duration;

use nalgebra::{Vector2, Vector3};

pub use checks::{check_plan, safe_step, StepCheck, StepViolation};
pub use config::{AstarConfig, AstarConfigError};
pub use search::{AstarPlanner, AstarPlannerBuildError};
pub use stance::{Feet, StepModel, StepModelBuildError};
pub use timing::{footstep_window, StepWindow};

/// One planned step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep {
    /// The stepping quadrant (index: FL, FR, HL, HR).
    pub quadrant: usize,
    /// Touchdown, world, m.
    pub touchdown_world_m: Vector3<f64>,
    /// The surface's unit normal there, world.
    pub surface_normal_world: Vector3<f64>,
    /// The region stepped on.
    pub region_id: u32,
    /// The body yaw of the stance after the step, rad.
    pub body_yaw_rad: f64,
}

/// What a search did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SearchStats {
    /// Nodes expanded.
    pub expanded: usize,
    /// Candidates that passed every check and entered (or improved) the graph.
    pub generated: usize,
    /// Candidates rejected, by the check that failed ([`StepCheck::index`]).
    pub rejected_by_check: [usize; StepCheck::ALL.len()],
    /// Wall-clock time of the search.
    pub elapsed: Duration,
}

impl SearchStats {
    /// The check that rejected the most candidates, and how many; None when none was
    /// rejected.
    pub fn most_rejected(&self) -> Option<(StepCheck, usize)> {
        let (i, &n) = self.rejected_by_check.iter().enumerate().max_by_key(|(_, &n)| n)?;
        (n > 0).then_some((StepCheck::ALL[i], n))
    }
}

/// A plan: the steps in order (the last ones square the feet up to the rectangle at the
/// goal).
#[derive(Debug, Clone, PartialEq)]
pub struct AstarPlan {
    /// The steps.
    pub steps: Vec<PlannedStep>,
    /// True when the time limit ended the search: the steps lead to the node nearest the goal.
    pub partial: bool,
    /// The start stance as planned from (each foot projected onto its region).
    pub start_feet_world_m: Feet,
    /// The search's figures.
    pub stats: SearchStats,
}

/// A planning request: the current stance and body yaw, and the goal pose.
#[derive(Debug, Clone, PartialEq)]
pub struct AstarRequest {
    /// The four feet, world, m (FL, FR, HL, HR).
    pub feet_world_m: Feet,
    /// The body yaw, world, rad.
    pub body_yaw_rad: f64,
    /// The goal's stance centre, world x-y, m.
    pub goal_xy_world_m: Vector2<f64>,
    /// The goal's body yaw, world, rad.
    pub goal_yaw_rad: f64,
    /// The quadrant that steps first. Default: the first of the step order (hind left).
    pub first_quadrant: usize,
    /// Optional body-path waypoints before the goal, world x-y: the heuristic then follows the
    /// remaining distance along them (the paper's second heuristic).
    pub waypoints_world_m: Vec<Vector2<f64>>,
    /// A shorter search than `[astar] time_limit_s` (a replan while the robot walks), s;
    /// `None`: the config's.
    pub time_limit_s: Option<f64>,
}

impl AstarRequest {
    /// A request from `feet_world_m` and `body_yaw_rad` to the goal pose, hind left first and
    /// no waypoint.
    pub fn new(feet_world_m: Feet, body_yaw_rad: f64, goal_xy_world_m: Vector2<f64>, goal_yaw_rad: f64) -> Self {
        Self { feet_world_m, body_yaw_rad, goal_xy_world_m, goal_yaw_rad, first_quadrant: 2, waypoints_world_m: Vec::new(), time_limit_s: None }
    }
}

/// Why no plan was returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AstarPlanError {
    /// A number of the request is not finite, or the first quadrant is not 0..4.
    #[error("the request's {0} is not valid")]
    BadRequest(&'static str),
    /// A start foot is over no region (or too near an edge to be moved onto one), farther than
    /// `start_off_region_m` from every region, and over no known terrain (a start foot off the foothold surfaces keeps its x-y at the terrain's
    /// height there: on a height map, a cell scoring under the threshold).
    #[error("start foot {quadrant} is on no planar region")]
    StartNotOnRegion {
        /// The foot.
        quadrant: usize,
    },
    /// No chain of footholds within a step's reach connects the start to the goal vertex of
    /// this foot (a gap wider than the reach, or no region near the goal).
    #[error("no foothold chain within reach connects the start to the goal's foot {quadrant}")]
    GoalDisconnected {
        /// The goal vertex's foot.
        quadrant: usize,
    },
    /// Every expandable node was expanded without reaching the goal; `most_rejected` is the
    /// check that failed most often.
    #[error("goal unreachable: every node expanded, {most_rejected:?} rejected the most candidates")]
    GoalUnreachable {
        /// The most frequent rejection and its count.
        most_rejected: Option<(StepCheck, usize)>,
        /// The search's figures.
        stats: Box<SearchStats>,
    },
    /// The time limit passed before any step was found.
    #[error("time limit passed with no step planned ({most_rejected:?} rejected the most candidates)")]
    TimeLimitNoProgress {
        /// The most frequent rejection and its count.
        most_rejected: Option<(StepCheck, usize)>,
        /// The search's figures.
        stats: Box<SearchStats>,
    },
}
