//! Algorithm 1: the search loop, `expand`, `calculateEdgeCost` and the heuristic, and the
//! final square-up at the goal.
//!
//! **Edge cost**: `distance_weight` x foot travel + `yaw_weight` x |yaw change| +
//! `height_weight` x |height change| + `step_cost` + `xgait_weight` x the moved foot's distance
//! from its X-Gait vertex. **Heuristic**: the stance centre's remaining distance `D` (straight
//! to the goal, or along the waypoints then to the goal) costs what steady walking on flat
//! ground at the longest step length would (four feet travel `D`, each landing 3/8 of a
//! step ahead of its vertex), plus `yaw_weight` x the yaw error, all times
//! `heuristic_inflation`. **Arrival**: the node's stance centre within the distance tolerance
//! and its yaw within the yaw tolerance; the plan then squares the feet up to the rectangle at
//! the goal pose (each such step kept only where it passes `safeStep`). The search ends as
//! soon as a generated node has arrived. **Time limit**: the
//! route to the node with the smallest heuristic, flagged partial.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap, HashSet};
use std::time::Instant;

use nalgebra::{Rotation2, Vector2};

use super::checks::{safe_step, StepCheck, StepMeasure};
use super::config::{AstarConfig, AstarConfigError};
use super::reach::disconnected_goal_vertex;
use super::stance::{centre_xy, wrap_angle, Feet, StepModel};
use super::{AstarPlan, AstarPlanError, AstarRequest, PlannedStep, SearchStats};
use crate::regions::Projection;
use crate::terrain_model::TerrainModel;
use crate::xgait::{is_left, XGaitConfig, XGaitConfigError, XGaitTiming, LEGS};

/// The paper's node identity: the step's lattice cell, the yaw cell and the quadrant; with
/// `full_stance_nodes`, also the other three feet's cells (IHMC's paw node).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct NodeKey {
    cell: (i64, i64),
    yaw_cell: i64,
    quadrant: u8,
    others: [(i64, i64); 3],
}

#[derive(Debug, Clone)]
struct Node {
    feet: Feet,
    yaw_rad: f64,
    yaw_cell: i64,
    /// The quadrant that stepped into this node.
    moved: usize,
    /// The step's projection (None for the start).
    step: Option<Projection>,
    parent: Option<usize>,
    g: f64,
    h: f64,
    closed: bool,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    f: f64,
    order: u64,
    node: usize,
}

impl PartialEq for Entry {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    /// The smallest `f` first (a max-heap of the reversed order), then the oldest.
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(o.order.cmp(&self.order))
    }
}

/// Why an [`AstarPlanner`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AstarPlannerBuildError {
    /// The `[astar]` section is invalid.
    #[error(transparent)]
    Config(#[from] AstarConfigError),
    /// The `[xgait]` section is invalid.
    #[error(transparent)]
    XGait(#[from] XGaitConfigError),
}

/// The A* footstep planner: its configuration, the X-Gait timing and the robot's step model.
#[derive(Debug, Clone)]
pub struct AstarPlanner {
    config: AstarConfig,
    timing: XGaitTiming,
    model: StepModel,
}

/// One search's working state.
struct Search<'a> {
    config: &'a AstarConfig,
    map: &'a dyn TerrainModel,
    request: &'a AstarRequest,
    nodes: Vec<Node>,
    index: HashMap<NodeKey, usize>,
    open: BinaryHeap<Entry>,
    order: u64,
    stats: SearchStats,
    /// A generated node that arrived at the goal.
    arrived: Option<usize>,
}

impl AstarPlanner {
    /// A planner with `config`, the phase and timing of `xgait` and `model`'s geometry.
    pub fn new(config: AstarConfig, xgait: &XGaitConfig, model: StepModel) -> Result<Self, AstarPlannerBuildError> {
        config.validate()?;
        xgait.validate()?;
        Ok(Self { config, timing: XGaitTiming::of(xgait), model })
    }

    /// The configuration.
    pub fn config(&self) -> &AstarConfig {
        &self.config
    }

    /// The X-Gait timing.
    pub fn timing(&self) -> &XGaitTiming {
        &self.timing
    }

    /// The step model.
    pub fn model_ref(&self) -> &StepModel {
        &self.model
    }

    /// The step model (for [`super::check_plan`]).
    pub fn model_mut(&mut self) -> &mut StepModel {
        &mut self.model
    }

    /// Plans from `request`'s stance to its goal over `map` (Algorithm 1, module docs).
    pub fn plan(&mut self, map: &dyn TerrainModel, request: &AstarRequest) -> Result<AstarPlan, AstarPlanError> {
        let started = Instant::now();
        let start_feet = self.start_feet(map, request)?;
        let goal_vertices: Vec<Vector2<f64>> = (0..LEGS).map(|q| self.model.vertex_world(request.goal_xy_world_m, request.goal_yaw_rad, q)).collect();
        let radius = self.config.goal_distance_tolerance_m + self.config.max_xgait_deviation_m + self.config.lattice_m;
        let start_xy: Vec<Vector2<f64>> = start_feet.iter().map(|f| f.xy()).collect();
        if let Some(quadrant) = disconnected_goal_vertex(&self.config, map, &start_xy, &goal_vertices, radius) {
            return Err(AstarPlanError::GoalDisconnected { quadrant });
        }
        let config = self.config.clone();
        let previous = (0..LEGS).find(|&p| self.timing.next_step(p).0 == request.first_quadrant).unwrap_or(request.first_quadrant);
        let mut search = Search { config: &config, map, request, nodes: Vec::new(), index: HashMap::new(), open: BinaryHeap::new(), order: 0, stats: SearchStats::default(), arrived: None };
        let yaw_cell = (request.body_yaw_rad / self.config.yaw_cell_rad()).round() as i64;
        let others = self.other_cells(&start_feet, previous);
        let _ = search.add(NodeKey { cell: self.cell_of(start_feet[previous].xy()), yaw_cell, quadrant: previous as u8, others }, Node { feet: start_feet, yaw_rad: request.body_yaw_rad, yaw_cell, moved: previous, step: None, parent: None, g: 0.0, h: 0.0, closed: false });
        let limit = std::time::Duration::from_secs_f64(request.time_limit_s.map_or(self.config.time_limit_s, |t| t.clamp(0.0, self.config.time_limit_s)));
        while let Some(entry) = search.open.pop() {
            // The clock is read every 16 expansions, the first after 16: a search always
            // expands that many.
            if search.stats.expanded > 0 && search.stats.expanded.is_multiple_of(16) && started.elapsed() > limit {
                return self.finish_partial(search, start_feet, started);
            }
            let node = &search.nodes[entry.node];
            if node.closed || entry.f > node.g + node.h + 1e-9 {
                continue;
            }
            if self.arrived(node, request) {
                let mut steps = search.route(entry.node);
                self.square_up(map, request, &search.nodes[entry.node], &mut steps);
                search.stats.elapsed = started.elapsed();
                return Ok(AstarPlan { steps, partial: false, start_feet_world_m: start_feet, stats: search.stats });
            }
            search.nodes[entry.node].closed = true;
            search.stats.expanded += 1;
            self.expand(&mut search, entry.node);
            // A child that arrived ends the search at once (weighted A* gains little from
            // waiting for it to reach the top of the queue).
            if let Some(at) = search.arrived {
                let mut steps = search.route(at);
                self.square_up(map, request, &search.nodes[at], &mut steps);
                search.stats.elapsed = started.elapsed();
                return Ok(AstarPlan { steps, partial: false, start_feet_world_m: start_feet, stats: search.stats });
            }
        }
        search.stats.elapsed = started.elapsed();
        Err(AstarPlanError::GoalUnreachable { most_rejected: search.stats.most_rejected(), stats: Box::new(search.stats) })
    }

    fn start_feet(&self, map: &dyn TerrainModel, request: &AstarRequest) -> Result<Feet, AstarPlanError> {
        let finite = request.feet_world_m.iter().all(|f| f.iter().all(|v| v.is_finite()));
        if !finite {
            return Err(AstarPlanError::BadRequest("feet_world_m"));
        }
        let numbers = [("body_yaw_rad", request.body_yaw_rad), ("goal_yaw_rad", request.goal_yaw_rad), ("goal_xy_world_m", request.goal_xy_world_m.x + request.goal_xy_world_m.y)];
        if let Some((key, _)) = numbers.iter().find(|(_, v)| !v.is_finite()) {
            return Err(AstarPlanError::BadRequest(key));
        }
        if request.waypoints_world_m.iter().any(|w| !(w.x.is_finite() && w.y.is_finite())) {
            return Err(AstarPlanError::BadRequest("waypoints_world_m"));
        }
        if request.first_quadrant >= LEGS {
            return Err(AstarPlanError::BadRequest("first_quadrant"));
        }
        let mut feet = request.feet_world_m;
        for (quadrant, f) in feet.iter_mut().enumerate() {
            // A foot already stands where it stands: off every foothold surface (on a height
            // map, a cell scoring under the threshold) it keeps its x-y at the terrain's
            // height there. Over planar regions that fallback never applies (the height field
            // is the highest region containing the point, which the projection finds); a foot
            // near a region but on none stands on ground the map has not seen, and keeps its
            // own position.
            let p = map
                .project_inside(f.xy(), 0.0, self.config.max_wiggle_m)
                .map(|p| p.point_world_m)
                .or_else(|| map.height_at(f.xy()).map(|z| nalgebra::Vector3::new(f.x, f.y, z)))
                .or_else(|| map.project_inside(f.xy(), 0.0, self.config.start_off_region_m).map(|_| *f));
            *f = p.ok_or(AstarPlanError::StartNotOnRegion { quadrant })?;
        }
        Ok(feet)
    }

    /// The cells of the feet other than `q` when nodes are whole stances, else zeros.
    fn other_cells(&self, feet: &Feet, q: usize) -> [(i64, i64); 3] {
        let mut out = [(0, 0); 3];
        if self.config.full_stance_nodes {
            for (slot, k) in (0..LEGS).filter(|&k| k != q).enumerate() {
                out[slot] = self.cell_of(feet[k].xy());
            }
        }
        out
    }

    fn cell_of(&self, xy: Vector2<f64>) -> (i64, i64) {
        let c = xy / self.config.lattice_m;
        (c.x.round() as i64, c.y.round() as i64)
    }

    fn arrived(&self, node: &Node, request: &AstarRequest) -> bool {
        let d = (centre_xy(&node.feet) - request.goal_xy_world_m).norm();
        d <= self.config.goal_distance_tolerance_m && wrap_angle(node.yaw_rad - request.goal_yaw_rad).abs() <= self.config.goal_yaw_tolerance() + 1e-9
    }

    fn finish_partial(&self, mut search: Search<'_>, start_feet: Feet, started: Instant) -> Result<AstarPlan, AstarPlanError> {
        search.stats.elapsed = started.elapsed();
        let best = (0..search.nodes.len()).min_by(|&a, &b| search.nodes[a].h.total_cmp(&search.nodes[b].h)).unwrap_or(0);
        if best == 0 || search.nodes[best].h >= search.nodes[0].h {
            return Err(AstarPlanError::TimeLimitNoProgress { most_rejected: search.stats.most_rejected(), stats: Box::new(search.stats) });
        }
        Ok(AstarPlan { steps: search.route(best), partial: true, start_feet_world_m: start_feet, stats: search.stats })
    }

    /// Children of `parent` (`expand`, `doProjection`, `safeStep`, `calculateEdgeCost`).
    fn expand(&mut self, search: &mut Search<'_>, parent: usize) {
        let config = search.config;
        let p = search.nodes[parent].clone();
        let q = self.timing.next_step(p.moved).0;
        let side = if is_left(q) { 1.0 } else { -1.0 };
        let centre = centre_xy(&p.feet);
        let mut yaw_offsets: Vec<i64> = config.candidate_yaw_offsets_rad.iter().map(|y| (y / config.yaw_cell_rad()).round() as i64).collect();
        yaw_offsets.sort_unstable();
        yaw_offsets.dedup();
        let mut tried = HashSet::new();
        let others = self.other_cells(&p.feet, q);
        for dyaw in yaw_offsets {
            let yaw_cell = p.yaw_cell + dyaw;
            let yaw = wrap_angle(yaw_cell as f64 * config.yaw_cell_rad());
            let key_yaw = yaw_cell.rem_euclid(i64::from(config.yaw_cells));
            let nominal = self.model.vertex_world(centre, yaw, q);
            let rot = Rotation2::new(yaw);
            for &dx in &config.candidate_x_offsets_m {
                for &dy in &config.candidate_y_offsets_m {
                    let cell = self.cell_of(nominal + rot * Vector2::new(dx, dy * side));
                    let key = NodeKey { cell, yaw_cell: key_yaw, quadrant: q as u8, others };
                    if !tried.insert(key) || search.index.get(&key).is_some_and(|&i| search.nodes[i].closed) {
                        continue;
                    }
                    let xy = Vector2::new(cell.0 as f64, cell.1 as f64) * config.lattice_m;
                    let Some(foothold) = search.map.project_inside(xy, config.projection_inside_m, config.max_wiggle_m) else {
                        search.stats.rejected_by_check[StepCheck::Projection.index()] += 1;
                        continue;
                    };
                    match safe_step(config, search.map, &mut self.model, &p.feet, p.yaw_rad, q, &foothold, yaw) {
                        Err(check) => search.stats.rejected_by_check[check.index()] += 1,
                        Ok(measure) => {
                            let mut feet = p.feet;
                            feet[q] = foothold.point_world_m;
                            let g = p.g + edge_cost(config, &measure);
                            let h = heuristic(config, search.request, &feet, yaw);
                            let child = Node { feet, yaw_rad: yaw, yaw_cell, moved: q, step: Some(foothold), parent: Some(parent), g, h, closed: false };
                            let arrived = self.arrived(&child, search.request);
                            if let Some(at) = search.add(key, child).filter(|_| arrived) {
                                search.arrived = Some(at);
                                return;
                            }
                        }
                    }
                }
            }
        }
    }

    /// Appends the steps that put each foot on its vertex of the rectangle at the goal pose
    /// (those within `square_up_tolerance_m` of it stay), in step order from the last one, for
    /// at most two rounds; a step failing `safeStep` or
    /// taking the centre out of the goal tolerance goes part of the way (3/4, 1/2, 1/4) or is
    /// left out.
    fn square_up(&mut self, map: &dyn TerrainModel, request: &AstarRequest, last: &Node, steps: &mut Vec<PlannedStep>) {
        let mut feet = last.feet;
        let mut yaw = last.yaw_rad;
        let mut q = last.moved;
        for _ in 0..2 * LEGS {
            q = self.timing.next_step(q).0;
            let target = self.model.vertex_world(request.goal_xy_world_m, request.goal_yaw_rad, q);
            if (feet[q].xy() - target).norm() < self.config.square_up_tolerance_m {
                continue;
            }
            for fraction in [1.0, 0.75, 0.5, 0.25] {
                let xy = feet[q].xy() + (target - feet[q].xy()) * fraction;
                let Some(p) = map.project_inside(xy, self.config.projection_inside_m, self.config.max_wiggle_m) else {
                    continue;
                };
                let mut moved = feet;
                moved[q] = p.point_world_m;
                // Squaring up must not take the stance away from the goal it reached.
                let away = (centre_xy(&moved) - request.goal_xy_world_m).norm() > self.config.goal_distance_tolerance_m.max((centre_xy(&feet) - request.goal_xy_world_m).norm());
                if !away && safe_step(&self.config, map, &mut self.model, &feet, yaw, q, &p, request.goal_yaw_rad).is_ok() {
                    feet[q] = p.point_world_m;
                    yaw = request.goal_yaw_rad;
                    steps.push(PlannedStep { quadrant: q, touchdown_world_m: p.point_world_m, surface_normal_world: p.normal_world, region_id: p.region_id, body_yaw_rad: yaw });
                    break;
                }
            }
        }
    }
}

impl Search<'_> {
    /// Adds `node` under `key`, or improves the open node there; counts it as generated.
    /// Its index, or None when a node as good was there.
    fn add(&mut self, key: NodeKey, mut node: Node) -> Option<usize> {
        if node.parent.is_none() {
            node.h = heuristic(self.config, self.request, &node.feet, node.yaw_rad);
        }
        let f = node.g + node.h;
        let at = match self.index.get(&key) {
            Some(&i) if self.nodes[i].closed || self.nodes[i].g <= node.g => return None,
            Some(&i) => {
                self.nodes[i] = node;
                i
            }
            None => {
                self.nodes.push(node);
                self.index.insert(key, self.nodes.len() - 1);
                self.nodes.len() - 1
            }
        };
        if at > 0 {
            self.stats.generated += 1;
        }
        self.order += 1;
        self.open.push(Entry { f, order: self.order, node: at });
        Some(at)
    }

    /// The steps from the start to node `at`.
    fn route(&self, mut at: usize) -> Vec<PlannedStep> {
        let mut steps = Vec::new();
        while let (Some(parent), Some(p)) = (self.nodes[at].parent, self.nodes[at].step) {
            let n = &self.nodes[at];
            steps.push(PlannedStep { quadrant: n.moved, touchdown_world_m: p.point_world_m, surface_normal_world: p.normal_world, region_id: p.region_id, body_yaw_rad: n.yaw_rad });
            at = parent;
        }
        steps.reverse();
        steps
    }
}

/// `calculateEdgeCost` (module docs).
fn edge_cost(config: &AstarConfig, m: &StepMeasure) -> f64 {
    config.distance_weight * m.distance_m + config.yaw_weight * m.yaw_change_rad.abs() + config.height_weight * m.height_change_m.abs() + config.step_cost + config.xgait_weight * m.xgait_deviation_m
}

/// The heuristic (module docs).
fn heuristic(config: &AstarConfig, request: &AstarRequest, feet: &Feet, yaw_rad: f64) -> f64 {
    let d = remaining_distance(centre_xy(feet), &request.waypoints_world_m, request.goal_xy_world_m);
    // Steady walking on flat ground at the longest step `s`: four steps of `s` move the
    // centre `s`, each foot landing 3 s / 8 ahead of its vertex.
    let per_metre = LEGS as f64 * (config.distance_weight + 0.375 * config.xgait_weight + config.step_cost / config.max_step_length_m.max(1e-3));
    config.heuristic_inflation * (per_metre * d + config.yaw_weight * wrap_angle(request.goal_yaw_rad - yaw_rad).abs())
}

/// The distance from `p` along the path `waypoints` then `goal`, from the path's point
/// nearest `p`, m.
fn remaining_distance(p: Vector2<f64>, waypoints: &[Vector2<f64>], goal: Vector2<f64>) -> f64 {
    if waypoints.is_empty() {
        return (goal - p).norm();
    }
    let path: Vec<Vector2<f64>> = waypoints.iter().copied().chain(std::iter::once(goal)).collect();
    let mut after = vec![0.0; path.len()];
    for i in (0..path.len() - 1).rev() {
        after[i] = after[i + 1] + (path[i + 1] - path[i]).norm();
    }
    let mut best = (path[0] - p).norm() + after[0];
    for i in 0..path.len() - 1 {
        let (a, b) = (path[i], path[i + 1]);
        let e = b - a;
        let t = if e.norm_squared() > 0.0 { ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
        let on = a + e * t;
        best = best.min((on - p).norm() + (b - on).norm() + after[i + 1]);
    }
    best
}
