//! `cairn plan --course NAME | --regions FILE.json [--start X,Y,YAW] [--goal X,Y,YAW] [--gait
//! trot|amble|pace] [--json] [--png OUT]`: plans footsteps offline with the A* planner and
//! prints them with their timing and the search's statistics.
//!
//! Owns the command: loading the regions (a course's terrain truth,
//! `cairn_sim::course_planar_regions`, or a saved map, `cairn_planner::regions_file`), the
//! start stance, the report and the picture ([`super::plan_draw`]). The planner
//! (`cairn_planner::astar`, its default `[astar]` settings but the time limit) is called in one
//! function, `run_astar`.
//!
//! **Start stance.** The robot stands in its nominal stance at the start pose: each foot at
//! its X-Gait rectangle vertex (`cairn_planner::xgait::XGaitRectangle` of the robot's nominal
//! feet) around the nominal feet's centre (LLAMA: 0.045 m ahead of the base), turned by the
//! start yaw, and projected down onto the highest region under it. Start and goal are base
//! poses; the planner's goal is the goal pose's stance centre the same way.
//!
//! **Defaults.** With `--course`, start and goal are the course's and the gait, swing and
//! double support its hints (else trot and the X-Gait defaults); `--seed N` plans on the
//! course's seeded variant. With `--regions`, `--start` and `--goal` are required.
//!
//! **Exit codes** (the workspace README's rule): 2 for bad input (an unknown course, a
//! malformed regions file, a start foot over no region, a malformed pose); 1 when the planner
//! returns no plan (the reason printed) or cannot run.

use std::path::PathBuf;

use cairn_planner::astar::timing::delay_between;
use cairn_planner::astar::{AstarConfig, AstarPlanError, AstarPlanner, AstarRequest, SearchStats, StepCheck, StepModel};
use cairn_planner::regions::RegionMap;
use cairn_planner::xgait::{preset_phase_rad, XGaitConfig, XGaitRectangle, XGaitTiming, LEGS};
use cairn_robots::config::Robot;
use nalgebra::{Rotation2, Vector2, Vector3};
use shared_types::{Gait, PlanarRegions};

#[path = "plan_output.rs"]
mod output;
pub use output::{PlanOutcome, PlanRow, PlanStats};

/// Arguments of `cairn plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// A named course (`stepping-stones`, ...) or a course file: plan on its terrain truth.
    #[arg(long, required_unless_present = "regions", conflicts_with = "regions")]
    pub course: Option<String>,
    /// A regions file (`cairn echo perception/planar_regions --save`): plan on that map.
    #[arg(long, value_name = "FILE.json")]
    pub regions: Option<PathBuf>,
    /// With `--course`: plan on the course's variant for this seed.
    #[arg(long, requires = "course")]
    pub seed: Option<u64>,
    /// Start pose of the base, world x, y (m) and yaw (rad); default the course's start.
    #[arg(long, value_name = "X,Y,YAW", allow_hyphen_values = true, value_parser = parse_pose)]
    pub start: Option<PoseArg>,
    /// Goal pose of the base, world x, y (m) and yaw (rad); default the course's goal.
    #[arg(long, value_name = "X,Y,YAW", allow_hyphen_values = true, value_parser = parse_pose)]
    pub goal: Option<PoseArg>,
    /// Gait preset (the X-Gait phase); default the course's hint, else trot.
    #[arg(long, value_enum)]
    pub gait: Option<GaitArg>,
    /// Print the plan as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Draw the regions and the plan to this PNG (also when no plan is found).
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// The A* search's time limit, s (default the planner's, `astar.time_limit_s`).
    #[arg(long)]
    pub time_limit_s: Option<f64>,
    /// The robot's config (its nominal stance gives the X-Gait rectangle).
    #[arg(long, value_name = "ROBOT.toml", default_value_os_t = cairn_sim::config::default_robot_config())]
    pub robot: PathBuf,
}

/// A planar pose from the command line: x, y (m), yaw (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseArg(pub [f64; 3]);

fn parse_pose(text: &str) -> Result<PoseArg, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let values: Vec<f64> = parts.iter().filter_map(|p| p.parse().ok()).collect();
    if parts.len() != 3 || values.len() != 3 || !values.iter().all(|v| v.is_finite()) {
        return Err(format!("`{text}` is not X,Y,YAW (three finite numbers: m, m, rad)"));
    }
    Ok(PoseArg([values[0], values[1], values[2]]))
}

/// The gait presets.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitArg {
    /// Diagonal pairs, phase pi.
    Trot,
    /// Four-beat walk, phase pi/2.
    Amble,
    /// Lateral pairs, phase 0.
    Pace,
}

impl GaitArg {
    fn gait(self) -> Gait {
        match self {
            Self::Trot => Gait::Trot,
            Self::Amble => Gait::Amble,
            Self::Pace => Gait::Pace,
        }
    }

    fn from_hint(hint: &str) -> Option<Self> {
        match hint {
            "trot" => Some(Self::Trot),
            "amble" => Some(Self::Amble),
            "pace" => Some(Self::Pace),
            _ => None,
        }
    }

    /// The lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trot => "trot",
            Self::Amble => "amble",
            Self::Pace => "pace",
        }
    }
}

/// Bad input to `cairn plan` (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum PlanInputError {
    /// `--regions` without a start or goal.
    #[error("--regions needs --start X,Y,YAW and --goal X,Y,YAW")]
    PoseMissing,
    /// A start foot over no region.
    #[error("start foot {quadrant} at ({x:.3}, {y:.3}) is over no planar region: move --start onto the map")]
    StartFootOffMap {
        /// The foot (FL, FR, HL, HR).
        quadrant: &'static str,
        /// World x, m.
        x: f64,
        /// World y, m.
        y: f64,
    },
    /// The robot's nominal stance has not four feet.
    #[error("robot {path}: {feet} feet in the nominal stance, the planner needs 4")]
    Feet {
        /// The robot config.
        path: String,
        /// How many.
        feet: usize,
    },
    /// The X-Gait settings made from the course's hints are invalid.
    #[error(transparent)]
    XGait(#[from] cairn_planner::xgait::XGaitConfigError),
}

/// The planner returned no plan, or could not run (exit 1); the reason is the message.
#[derive(Debug, thiserror::Error)]
#[error("no plan: {reason}")]
pub struct NoPlanError {
    /// Why.
    pub reason: String,
    /// The search's figures, when it ran.
    pub stats: Option<PlanStats>,
}

/// Quadrant names by index.
pub const QUADRANT_NAMES: [&str; LEGS] = ["FL", "FR", "HL", "HR"];

/// What is planned from: the regions, the poses and the gait.
#[derive(Debug)]
pub struct PlanInput {
    /// Where the regions came from (the course, or the file).
    pub source: String,
    /// The regions, world frame.
    pub regions: Box<PlanarRegions>,
    /// Start pose x, y, yaw.
    pub start: [f64; 3],
    /// Goal pose x, y, yaw.
    pub goal: [f64; 3],
    /// The gait.
    pub gait: GaitArg,
    /// The gait cycle (phase from the gait, durations from the hints or the defaults).
    pub xgait: XGaitConfig,
}

/// Runs `cairn plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let input = load_input(&args)?;
    let robot = cairn_robots::config::load_robot(&args.robot, None)?;
    let nominal = cairn_robots::nominal::nominal_feet_base_m(&robot);
    let feet_body: [Vector2<f64>; LEGS] = nominal.iter().map(|f| f.xy()).collect::<Vec<_>>().try_into().map_err(|_| PlanInputError::Feet { path: args.robot.display().to_string(), feet: nominal.len() })?;
    let map = RegionMap::new(&input.regions);
    let start_feet = start_stance(&map, &input.xgait, &feet_body, input.start)?;
    let timing = XGaitTiming::of(&input.xgait);
    let mut astar = AstarConfig::default();
    if let Some(t) = args.time_limit_s {
        astar.time_limit_s = t;
    }
    astar.validate().map_err(|e| anyhow::anyhow!("--time-limit-s: {e}"))?;
    // The planner's goal is a stance centre: the goal base pose's, as the start's.
    let goal_centre = stance_centre(&feet_body, input.goal);
    let goal = [goal_centre.x, goal_centre.y, input.goal[2]];
    let result = run_astar(&map, &robot, &input.xgait, &astar, &start_feet, input.start[2], goal).map(|p| timed(p, &timing));
    if let Some(png) = &args.png {
        let steps: Vec<(u8, [f64; 3])> = result.as_ref().map(|o| o.steps.iter().map(|s| (s.quadrant as u8, s.touchdown_world_m)).collect()).unwrap_or_default();
        super::plan_draw::draw_plan_png(&input.regions, &steps, input.start, input.goal, png)?;
    }
    match result {
        Ok(outcome) => {
            output::print(&input, &start_feet, &outcome, args.json)?;
            Ok(())
        }
        Err(e) => {
            if args.json {
                output::print_failure_json(&input, &start_feet, &e)?;
            } else if let Some(stats) = &e.stats {
                print!("{}", output::stats_line(stats));
            }
            Err(e.into())
        }
    }
}

/// The regions, poses and gait of the arguments.
pub fn load_input(args: &PlanArgs) -> anyhow::Result<PlanInput> {
    let (source, regions, start, goal, hints) = match (&args.course, &args.regions) {
        (Some(name), _) => {
            let base = cairn_sim::Course::find(name)?;
            let course = match args.seed {
                Some(seed) => base.randomized(seed),
                None => base,
            };
            let regions = cairn_sim::course_planar_regions(&course)?;
            let pose = |p: &cairn_sim::course::PlanarPose| [p.xy_m[0], p.xy_m[1], p.yaw_rad];
            (course.name.clone(), regions, pose(&course.start), pose(&course.goal), Some(course.hints))
        }
        (None, Some(path)) => {
            let regions = cairn_planner::regions_file::load_json(path)?;
            (path.display().to_string(), regions, [f64::NAN; 3], [f64::NAN; 3], None)
        }
        (None, None) => anyhow::bail!("give --course NAME or --regions FILE.json"),
    };
    let start = args.start.map(|p| p.0).unwrap_or(start);
    let goal = args.goal.map(|p| p.0).unwrap_or(goal);
    if !start.iter().chain(&goal).all(|v| v.is_finite()) {
        return Err(PlanInputError::PoseMissing.into());
    }
    let gait = args.gait.or_else(|| hints.as_ref().and_then(|h| GaitArg::from_hint(&h.gait))).unwrap_or(GaitArg::Trot);
    let mut xgait = XGaitConfig { phase_rad: preset_phase_rad(gait.gait()), ..XGaitConfig::default() };
    if let Some(h) = &hints {
        // A hint of 0 means the planner's default (the course format).
        if h.swing_duration_s > 0.0 {
            xgait.swing_s = h.swing_duration_s;
        }
        if h.double_support_s > 0.0 {
            xgait.double_support_s = h.double_support_s;
        }
    }
    xgait.validate().map_err(PlanInputError::from)?;
    Ok(PlanInput { source, regions, start, goal, gait, xgait })
}

/// The centre of the nominal stance of a base at `pose` (x, y, yaw), world x-y: the nominal
/// feet's centroid (body x-y relative to the base, `feet_body`) turned by the yaw.
pub fn stance_centre(feet_body: &[Vector2<f64>; LEGS], pose: [f64; 3]) -> Vector2<f64> {
    let centre_body = feet_body.iter().sum::<Vector2<f64>>() / LEGS as f64;
    Vector2::new(pose[0], pose[1]) + Rotation2::new(pose[2]) * centre_body
}

/// The nominal stance at `start` (module docs), each foot projected onto the highest region
/// under it. `feet_body` are the robot's nominal feet, body x-y relative to the base.
pub fn start_stance(map: &RegionMap, xgait: &XGaitConfig, feet_body: &[Vector2<f64>; LEGS], start: [f64; 3]) -> Result<[Vector3<f64>; LEGS], PlanInputError> {
    let rectangle = XGaitRectangle::of(xgait, feet_body);
    let turn = Rotation2::new(start[2]);
    let centre = stance_centre(feet_body, start);
    let mut feet = [Vector3::zeros(); LEGS];
    for (q, foot) in feet.iter_mut().enumerate() {
        let xy = centre + turn * rectangle.vertex_body(q);
        let p = map.project(xy).ok_or(PlanInputError::StartFootOffMap { quadrant: QUADRANT_NAMES[q], x: xy.x, y: xy.y })?;
        *foot = p.point_world_m;
    }
    Ok(feet)
}

/// One planned step before timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UntimedStep {
    /// Quadrant index (FL, FR, HL, HR).
    pub quadrant: usize,
    /// Touchdown, world, m.
    pub touchdown_world_m: [f64; 3],
    /// The region stepped on.
    pub region_id: u32,
}

/// What the planner returns: the steps in order, whether the time limit cut the search, and
/// its figures.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSteps {
    /// The steps.
    pub steps: Vec<UntimedStep>,
    /// True when the time limit ended the search.
    pub partial: bool,
    /// The search's figures.
    pub stats: PlanStats,
}

/// The planner's steps with their X-Gait times ([`step_times`]).
pub fn timed(planned: PlannerSteps, timing: &XGaitTiming) -> PlanOutcome {
    let quadrants: Vec<usize> = planned.steps.iter().map(|s| s.quadrant).collect();
    let steps = planned
        .steps
        .iter()
        .zip(step_times(&quadrants, timing))
        .map(|(s, (lift_off_s, touchdown_s))| PlanRow { quadrant: s.quadrant, lift_off_s, touchdown_s, touchdown_world_m: s.touchdown_world_m, region_id: s.region_id })
        .collect();
    PlanOutcome { steps, partial: planned.partial, stats: planned.stats }
}

/// Each step's lift-off and touchdown time, s from the first lift-off: X-Gait delays between
/// consecutive quadrants in step order (eqs 1-2, the planner's `delay_between`, as its
/// `footstep_window` times them), touchdown a swing after lift-off.
pub fn step_times(quadrants: &[usize], timing: &XGaitTiming) -> Vec<(f64, f64)> {
    let mut t = 0.0;
    let mut out = Vec::with_capacity(quadrants.len());
    for (i, &q) in quadrants.iter().enumerate() {
        if i > 0 {
            t += delay_between(timing, quadrants[i - 1], q);
        }
        out.push((t, t + timing.swing_s));
    }
    out
}

/// The A* planner's call: from the start stance to the goal stance centre and yaw on `map`,
/// with `config`.
/// A planner that cannot be built (the robot's model) or refuses the request is a failure of
/// the run with its reason, as is "no plan".
fn run_astar(map: &RegionMap, robot: &Robot, xgait: &XGaitConfig, config: &AstarConfig, start_feet: &[Vector3<f64>; LEGS], start_yaw_rad: f64, goal: [f64; 3]) -> Result<PlannerSteps, NoPlanError> {
    let cannot_run = |reason: String| NoPlanError { reason, stats: None };
    let model = StepModel::of(robot, xgait).map_err(|e| cannot_run(format!("the robot's step model: {e}")))?;
    let mut planner = AstarPlanner::new(config.clone(), xgait, model).map_err(|e| cannot_run(e.to_string()))?;
    let request = AstarRequest::new(*start_feet, start_yaw_rad, Vector2::new(goal[0], goal[1]), goal[2]);
    match planner.plan(map, &request) {
        Ok(plan) => Ok(PlannerSteps {
            steps: plan.steps.iter().map(|s| UntimedStep { quadrant: s.quadrant, touchdown_world_m: s.touchdown_world_m.into(), region_id: s.region_id }).collect(),
            partial: plan.partial,
            stats: stats_of(&plan.stats),
        }),
        Err(e) => {
            let stats = match &e {
                AstarPlanError::GoalUnreachable { stats, .. } | AstarPlanError::TimeLimitNoProgress { stats, .. } => Some(stats_of(stats)),
                _ => None,
            };
            Err(NoPlanError { reason: e.to_string(), stats })
        }
    }
}

fn stats_of(s: &SearchStats) -> PlanStats {
    let rejected = StepCheck::ALL.iter().zip(s.rejected_by_check).filter(|(_, n)| *n > 0).map(|(c, n)| (format!("{c:?}"), n)).collect();
    PlanStats { expanded: s.expanded, generated: s.generated, rejected, elapsed_s: s.elapsed.as_secs_f64() }
}

#[cfg(test)]
#[path = "plan_tests.rs"]
mod tests;
