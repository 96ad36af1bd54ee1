//! The named trials of the controller on terrain (issue 13's acceptance): each a course, a
//! [`Drive`] streamed through the planner and, for some, a push, walked in the lockstep loop on
//! a seed. `cairn trial`
//! runs them over seeds and prints their reports; the closed-loop tests run a few of them.
//!
//! A trial succeeds when the robot never went down, no part but a foot touched the terrain,
//! the base ended within [`END_TOLERANCE_M`] of where the plan's body reference ends and its
//! turn within [`YAW_TOLERANCE_RAD`] of the plan's; a walk to a goal also needs its true stance
//! centre to end within [`END_TOLERANCE_M`] of the course's goal (a partial plan, or none, is
//! walked to its end without reaching it).
//!
//! The `perceived-` trials walk to the goal on regions from the perception pipeline alone
//! ([`crate::perceive::LoopPerception`] on the simulator's LIDAR, placed with the controller's
//! estimate): no region of the course's geometry reaches the planner or the controller. The
//! sweeps of the 1.5 s stand before the walk are integrated (those of the stand-up are not: the
//! estimate's frame moves onto the course's at its end); the ground the robot stands on, never
//! in view, is a region through its estimated feet ([`LoopPerception::seed_stance`]). The
//! `localised-` trials place the sweeps with the true pose instead ([`Placement::TruePose`]).

use cairn_sim::course::{Course, CourseLoadError};

use crate::closed_loop::{controller_config, perception_config, sim_config, sim_config_with_lidar, ClosedLoop};
use crate::perceive::{LoopPerception, PerceiveError, Placement};
use crate::drive::{Drive, Footholds};
use shared_types::Gait;
use crate::steps::{StepsCourse, StepsProbe, StepsReport};
use crate::goal::{GoalGait, GoalWalker};
use crate::source::StepSource;
use crate::walk::{stand_up, walk, walk_with, WalkReport};
use cairn_planner::astar::AstarConfig;
use cairn_planner::follow::Goal;

/// Largest distance of the base's end from the plan's for a success, m.
pub const END_TOLERANCE_M: f64 = 0.5;

/// Largest turn error for a success, rad (10 deg).
pub const YAW_TOLERANCE_RAD: f64 = 0.1745;

/// How fast the fast trots speed up, m/s^2 (the 1.5 m/s trot in 3 s, where the slow trots'
/// 2 s ramp would ask 0.75 m/s^2).
pub const FAST_TROT_ACCELERATION_M_S2: f64 = 0.5;

/// A push on the base during a trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    /// When, s after the plan's start.
    pub at_s: f64,
    /// Force, world, N.
    pub force_world_n: [f64; 3],
    /// For how long, s.
    pub duration_s: f64,
}

/// A named trial.
#[derive(Debug, Clone, Copy)]
pub struct Trial {
    /// Its name (`cairn trial NAME`).
    pub name: &'static str,
    /// What it walks.
    pub about: &'static str,
    terrain: Terrain,
    walk: Walk,
    push: Option<Push>,
}

/// How a trial walks.
#[derive(Debug, Clone, Copy)]
enum Walk {
    /// A velocity command streamed through the X-Gait planner.
    Stream(fn() -> Drive),
    /// To the course's goal with the A* planner over the course's planar regions (terrain
    /// truth), in this gait.
    Goal(GoalGait),
    /// To the course's goal with the A* planner over the regions the perception pipeline makes
    /// of the simulator's LIDAR sweeps, in this gait, each sweep placed so.
    PerceivedGoal(GoalGait, Placement),
}

/// What a trial walks on.
#[derive(Debug, Clone, Copy)]
enum Terrain {
    /// A course.
    Course(fn() -> Result<Course, CourseLoadError>),
    /// The steps course ([`crate::steps`]): the plan walks until the hind feet are
    /// [`STEPS_PAST_M`] past the last riser, and the walk is probed for leg clearance.
    Steps(StepsCourse),
}

/// How far past the steps' last riser a steps trial's hind feet end, m.
pub const STEPS_PAST_M: f64 = 0.35;

/// No trial has the name asked for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no trial is named `{0}` (`cairn trial --list` lists them)")]
pub struct TrialLookupError(pub String);

/// Why a trial could not be run.
#[derive(Debug, thiserror::Error)]
pub enum TrialRunError {
    /// Its course did not load.
    #[error("trial `{name}`: {source}")]
    Course {
        /// The trial.
        name: &'static str,
        /// Why.
        source: Box<CourseLoadError>,
    },
    /// Its course's terrain does not fit a planar-regions sample.
    #[error("trial `{name}`: {source}")]
    Regions {
        /// The trial.
        name: &'static str,
        /// Why.
        source: cairn_sim::course_regions::CourseRegionsError,
    },
    /// The perception pipeline refused its config.
    #[error("trial `{name}`: {source}")]
    Perception {
        /// The trial.
        name: &'static str,
        /// Why.
        source: PerceiveError,
    },
    /// The A* planner could not be built for the robot.
    #[error("trial `{name}`: {source}")]
    Planner {
        /// The trial.
        name: &'static str,
        /// Why.
        source: crate::goal::GoalWalkerBuildError,
    },
}

/// What a trial measured on one seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    /// The seed.
    pub seed: u64,
    /// The walk's figures.
    pub report: WalkReport,
    /// Whether it succeeded (see the module docs).
    pub success: bool,
    /// The steps trials' extra figures.
    pub steps: Option<StepsReport>,
    /// The goal trials' extra figures.
    pub goal: Option<GoalReport>,
}

/// What a walk to a goal measured beyond the walk's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalReport {
    /// Distance of the true stance centre (the mean of the true feet) at the end from the
    /// course's goal, m (x-y).
    pub goal_error_m: f64,
    /// Plans made (the first and every replan).
    pub plans: usize,
    /// Searches that found no plan.
    pub plan_failures: usize,
    /// Whether the last plan was partial.
    pub partial: bool,
    /// The perception's figures (the `perceived-` trials).
    pub perception: Option<PerceptionFigures>,
}

/// What the perception did in a `perceived-` trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerceptionFigures {
    /// Sweeps integrated.
    pub sweeps: usize,
    /// Sweeps refused.
    pub refused: usize,
    /// Wall time per sweep (`SweepReport::total_us`), median, us (this machine, this build).
    pub sweep_median_us: f64,
    /// Its largest, us.
    pub sweep_max_us: f64,
    /// The median of each stage (filter, integrate, normals, segment, polygons), us.
    pub stage_median_us: [f64; 5],
    /// Regions after the last sweep.
    pub regions: usize,
}

impl PerceptionFigures {
    fn of(p: &LoopPerception) -> Self {
        let mut t: Vec<f64> = p.reports.iter().map(|r| r.total_us()).collect();
        t.sort_by(f64::total_cmp);
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let stage_median_us = std::array::from_fn(|k| median(p.reports.iter().map(|r| r.stage_us[k]).collect()));
        Self { sweeps: p.reports.len(), refused: p.refused.len(), sweep_median_us: median(t.clone()), sweep_max_us: t.last().copied().unwrap_or(0.0), stage_median_us, regions: p.reports.last().map_or(0, |r| r.regions) }
    }
}

impl std::fmt::Display for GoalReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "goal off {:.3} m, {} plans, {} searches without a plan, last plan {}", self.goal_error_m, self.plans, self.plan_failures, if self.partial { "partial" } else { "complete" })?;
        if let Some(p) = &self.perception {
            let [a, b, c, d, e] = p.stage_median_us.map(|s| s * 1e-3);
            write!(f, "; perception: {} sweeps ({} refused), {} regions at the end, sweep median {:.1} ms max {:.1} ms (stage medians: filter {a:.1}, integrate {b:.1}, normals {c:.1}, segment {d:.1}, polygons {e:.1} ms)", p.sweeps, p.refused, p.regions, p.sweep_median_us * 1e-3, p.sweep_max_us * 1e-3)?;
        }
        Ok(())
    }
}

fn straight(gait: Gait, cycle_s: f64, swing_s: f64, speed_m_s: f64) -> Drive {
    Drive::straight(gait, cycle_s, swing_s, speed_m_s)
}

fn named_flat_trot() -> Result<Course, CourseLoadError> {
    Course::find("flat-trot")
}

fn named_slope_trot() -> Result<Course, CourseLoadError> {
    Course::find("slope-trot")
}

/// The stepping stones (the course trial's gait: amble, 0.5 s swings). The paper crossed them
/// with step adjustment off; here it stays on, kept on each step's region (the controller's
/// `step_adjustment.constrain_to_region`): on a stone it has a few millimetres, on the end
/// platform room to catch the sway of the last steps. Measured on seeds 1-5: off, 2 of 5
/// walks fell 3.9-4.8 m in (the lateral DCM error grew to 0.3 m over the end platform); on,
/// 5 of 5 at 0.30 m/s.
fn named_stepping_stones() -> Result<Course, CourseLoadError> {
    Course::find("stepping-stones")
}

fn named_gym_platform() -> Result<Course, CourseLoadError> {
    Course::find("gym-platform")
}

/// The rock field (the gym platform's gait). Its sand (friction 0.6) reaches the controller as
/// the course's `hints.contact_friction` (0.55), as every course's hint does ([`Trial::run`]):
/// with the controller's default 0.7, 4 of 10 walks on the terrain truth reached the goal, the
/// others fell after stance feet slid on the sand and the searches from where they slid found no
/// plan; with 0.55, 10 of 10 (controller README).
fn named_rock_field() -> Result<Course, CourseLoadError> {
    Course::find("rock-field")
}

/// The blind rocks (paper section 6, Figure 23: a blind amble at 12 cm/s over 8-15 cm rocks).
fn named_blind_rocks() -> Result<Course, CourseLoadError> {
    Course::find("blind-rocks")
}

/// The blind rocks' walk: the course's hints (amble at 0.12 m/s, the slope amble's 1.2 s cycle
/// and 0.3 s swings) for the 4 m to its goal, `footholds` where the steps go.
fn blind_rocks_amble(footholds: Footholds) -> Drive {
    Drive { footholds, ..with_distance(straight(Gait::Amble, 1.2, 0.3, 0.12), 4.0) }
}

/// The gym platform's gait: amble, 0.4 s swings.
const AMBLE_0_4: GoalGait = GoalGait { gait: Gait::Amble, swing_s: 0.4, double_support_s: 0.1, step_adjustment: true };

/// The stepping stones' gait: amble, 0.5 s swings.
const AMBLE_0_5: GoalGait = GoalGait { gait: Gait::Amble, swing_s: 0.5, double_support_s: 0.1, step_adjustment: true };

fn flat() -> Result<Course, CourseLoadError> {
    Ok(Course::flat(1.0))
}

/// A ramp of `angle_deg` rising along +x from x = 1.5 m for `length_m`, then a plateau; the
/// robot starts at `start_x_m` facing `yaw_rad`.
fn ramp_course(name: &str, angle_deg: f64, length_m: f64, start_x_m: f64, yaw_rad: f64) -> Result<Course, CourseLoadError> {
    let top = length_m * angle_deg.to_radians().tan();
    let text = format!(
        "name = \"{name}\"\nground = {{ height_m = 0.0, friction = 0.8 }}\nstart = {{ xy_m = [{start_x_m}, 0.0], yaw_rad = {yaw_rad} }}\ngoal = {{ xy_m = [0.0, 0.0] }}\n\
         [[ramps]]\nbottom_center_m = [1.5, 0.0, 0.0]\nlength_m = {length_m}\nwidth_m = 3.0\nangle_deg = {angle_deg}\n\
         [[boxes]]\ncenter_m = [{}, 0.0, {}]\nsize_m = [4.0, 3.0, {top}]\n",
        1.5 + length_m + 2.0,
        0.5 * top
    );
    Course::from_toml_str(&text, name)
}

fn slope8_up() -> Result<Course, CourseLoadError> {
    ramp_course("slope8-up", 8.0, 5.0, 0.9, 0.0)
}

fn slope8_down() -> Result<Course, CourseLoadError> {
    ramp_course("slope8-down", 8.0, 5.0, 7.1, std::f64::consts::PI)
}

fn slope15_up() -> Result<Course, CourseLoadError> {
    ramp_course("slope15-up", 15.0, 4.0, 0.9, 0.0)
}

const fn lateral(force_n: f64) -> Option<Push> {
    Some(Push { at_s: 3.0, force_world_n: [0.0, force_n, 0.0], duration_s: 0.1 })
}

const fn forward(force_n: f64) -> Option<Push> {
    Some(Push { at_s: 3.0, force_world_n: [force_n, 0.0, 0.0], duration_s: 0.1 })
}

/// Every trial, by name.
pub const TRIALS: &[Trial] = &[
    Trial { name: "flat-trot-0.45", about: "trot 10 m at 0.45 m/s on flat ground", terrain: Terrain::Course(flat), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.8, 0.35, 0.45), 10.0)), push: None },
    Trial { name: "flat-trot-0.8", about: "trot 10 m at 0.8 m/s on flat ground, timing for the speed", terrain: Terrain::Course(flat), walk: Walk::Stream(|| fast_trot(0.8, 10.0)), push: None },
    Trial { name: "flat-trot-1.0", about: "trot 10 m at 1.0 m/s on flat ground, timing for the speed", terrain: Terrain::Course(flat), walk: Walk::Stream(|| fast_trot(1.0, 10.0)), push: None },
    Trial { name: "flat-trot-1.2", about: "trot 20 m at 1.2 m/s on flat ground, timing for the speed", terrain: Terrain::Course(flat), walk: Walk::Stream(|| fast_trot(1.2, 20.0)), push: None },
    Trial { name: "flat-trot-1.35", about: "trot 20 m at 1.35 m/s on flat ground, timing for the speed", terrain: Terrain::Course(flat), walk: Walk::Stream(|| fast_trot(1.35, 20.0)), push: None },
    Trial { name: "flat-trot-1.5", about: "trot 20 m at 1.5 m/s on flat ground, timing for the speed", terrain: Terrain::Course(flat), walk: Walk::Stream(|| fast_trot(1.5, 20.0)), push: None },
    Trial { name: "slope8-up-0.25", about: "trot blind 3 m up an 8 deg slope at 0.25 m/s", terrain: Terrain::Course(slope8_up), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.8, 0.35, 0.25), 3.0)), push: None },
    Trial { name: "slope8-down-0.25", about: "trot blind 3 m down an 8 deg slope at 0.25 m/s", terrain: Terrain::Course(slope8_down), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.8, 0.35, 0.25), 3.0)), push: None },
    Trial { name: "slope8-up-0.5", about: "trot blind 3 m up an 8 deg slope at 0.5 m/s", terrain: Terrain::Course(slope8_up), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.8, 0.35, 0.5), 3.0)), push: None },
    Trial { name: "slope8-down-0.5", about: "trot blind 3 m down an 8 deg slope at 0.5 m/s", terrain: Terrain::Course(slope8_down), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.8, 0.35, 0.5), 3.0)), push: None },
    Trial { name: "slope15-amble-up", about: "amble 3 m up a 15 deg slope at 0.15 m/s", terrain: Terrain::Course(slope15_up), walk: Walk::Stream(|| with_distance(straight(Gait::Amble, 1.2, 0.3, 0.15), 3.0)), push: None },
    Trial { name: "steps-trot-0.15-a", about: "trot 0.15 m/s up 8 and 14 cm steps and down both, first riser 0.90 m ahead", terrain: steps(0.90), walk: Walk::Stream(steps_trot), push: None },
    Trial { name: "steps-trot-0.15-b", about: "trot 0.15 m/s up 8 and 14 cm steps and down both, first riser 0.94 m ahead", terrain: steps(0.94), walk: Walk::Stream(steps_trot), push: None },
    Trial { name: "steps-trot-0.15-c", about: "trot 0.15 m/s up 8 and 14 cm steps and down both, first riser 0.98 m ahead", terrain: steps(0.98), walk: Walk::Stream(steps_trot), push: None },
    Trial { name: "turn-90-in-place", about: "trot in place turning 90 deg left at 0.3 rad/s", terrain: Terrain::Course(flat), walk: Walk::Stream(turn_in_place), push: None },
    Trial { name: "circle-2m-0.3", about: "trot a full 2 m-radius circle to the left at 0.3 m/s", terrain: Terrain::Course(flat), walk: Walk::Stream(circle), push: None },
    Trial { name: "push-lateral-in-place-450", about: "trot in place, pushed sideways 450 N for 0.1 s", terrain: Terrain::Course(flat), walk: Walk::Stream(in_place), push: lateral(450.0) },
    Trial { name: "push-lateral-0.45-450", about: "trot at 0.45 m/s, pushed sideways 450 N for 0.1 s", terrain: Terrain::Course(flat), walk: Walk::Stream(pushed_trot), push: lateral(450.0) },
    Trial { name: "push-forward-0.45-600", about: "trot at 0.45 m/s, pushed forward 600 N for 0.1 s", terrain: Terrain::Course(flat), walk: Walk::Stream(pushed_trot), push: forward(600.0) },
    Trial { name: "course-flat-trot", about: "the flat-trot course: stream a 0.5 m/s trot to its goal 10 m ahead, blind (0.45 m/s on average with the speed-up and the stop)", terrain: Terrain::Course(named_flat_trot), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.8, 0.35, 0.5), 10.0)), push: None },
    Trial { name: "course-slope-trot", about: "the slope-trot course: stream a 0.28 m/s trot blind up the 8 deg incline to its goal 7 m ahead (t_sw 0.33 s, t_ds 0.1 s)", terrain: Terrain::Course(named_slope_trot), walk: Walk::Stream(|| with_distance(straight(Gait::Trot, 0.86, 0.33, 0.28), 7.0)), push: None },
    Trial { name: "course-stepping-stones", about: "the stepping-stones course: amble to its goal with A* plans, step adjustment kept on the stones", terrain: Terrain::Course(named_stepping_stones), walk: Walk::Goal(AMBLE_0_5), push: None },
    Trial { name: "course-gym-platform", about: "the gym-platform course: amble onto the 28 cm platform with A* plans", terrain: Terrain::Course(named_gym_platform), walk: Walk::Goal(AMBLE_0_4), push: None },
    Trial { name: "course-rock-field", about: "the rock-field course: amble over the rocks and the curb to its goal with A* plans", terrain: Terrain::Course(named_rock_field), walk: Walk::Goal(AMBLE_0_4), push: None },
    Trial { name: "course-blind-rocks", about: "the blind-rocks course: stream a 0.12 m/s amble blind over the rocks to its goal 4 m ahead", terrain: Terrain::Course(named_blind_rocks), walk: Walk::Stream(|| blind_rocks_amble(Footholds::Blind)), push: None },
    Trial { name: "regions-blind-rocks", about: "course-blind-rocks with the steps on the course's terrain truth (planar regions) instead of blind", terrain: Terrain::Course(named_blind_rocks), walk: Walk::Stream(|| blind_rocks_amble(Footholds::Regions)), push: None },
    Trial { name: "perceived-gym-platform", about: "the gym-platform course with A* plans on perceived regions only (LIDAR on)", terrain: Terrain::Course(named_gym_platform), walk: Walk::PerceivedGoal(AMBLE_0_4, Placement::Estimate), push: None },
    Trial { name: "perceived-rock-field", about: "the rock-field course with A* plans on perceived regions only (LIDAR on)", terrain: Terrain::Course(named_rock_field), walk: Walk::PerceivedGoal(AMBLE_0_4, Placement::Estimate), push: None },
    Trial { name: "perceived-stepping-stones", about: "the stepping-stones course with A* plans on perceived regions only (LIDAR on)", terrain: Terrain::Course(named_stepping_stones), walk: Walk::PerceivedGoal(AMBLE_0_5, Placement::Estimate), push: None },
    Trial { name: "localised-rock-field", about: "perceived-rock-field with each sweep placed with the true pose (a perfect localiser; not perception only)", terrain: Terrain::Course(named_rock_field), walk: Walk::PerceivedGoal(AMBLE_0_4, Placement::TruePose), push: None },
    Trial { name: "localised-stepping-stones", about: "perceived-stepping-stones with each sweep placed with the true pose (a perfect localiser; not perception only)", terrain: Terrain::Course(named_stepping_stones), walk: Walk::PerceivedGoal(AMBLE_0_5, Placement::TruePose), push: None },
    Trial { name: "push-backward-0.45-600", about: "trot at 0.45 m/s, pushed backward 600 N for 0.1 s", terrain: Terrain::Course(flat), walk: Walk::Stream(pushed_trot), push: forward(-600.0) },
];

/// The steps course with its first riser `first_riser_x_m` ahead of the start: over a 12 cm
/// stride, first risers 4 cm apart put the footholds at three places relative to the risers.
const fn steps(first_riser_x_m: f64) -> Terrain {
    Terrain::Steps(StepsCourse { first_riser_x_m })
}

/// The flat trot's timing (0.8 s cycle, 0.35 s swings, 12 cm strides at 0.15 m/s). Measured on
/// seed 1: a 1.2 s cycle with 0.5 s swings went down sooner on all three courses (5.8-9.7 s
/// into the walk, on the 8 cm level, against 13.3 s on course a with this one).
fn steps_trot() -> Drive {
    Drive { footholds: Footholds::Regions, ..straight(Gait::Trot, 0.8, 0.35, 0.15) }
}

fn with_distance(mut p: Drive, distance_m: f64) -> Drive {
    p.distance_m = distance_m;
    p
}

/// A straight trot at `speed_m_s` for `distance_m`, its cycle and swing following the speed
/// (the planner's trot timing), reaching it at [`FAST_TROT_ACCELERATION_M_S2`] (never in under
/// the slow trots' 2 s).
fn fast_trot(speed_m_s: f64, distance_m: f64) -> Drive {
    let mut p = with_distance(straight(Gait::Trot, 0.8, 0.35, speed_m_s), distance_m);
    p.trot_timing = true;
    p.acceleration_m_s2 = FAST_TROT_ACCELERATION_M_S2.min(speed_m_s / 2.0);
    p
}

fn in_place() -> Drive {
    let mut p = straight(Gait::Trot, 0.8, 0.35, 0.0);
    p.step_in_place = true;
    p.duration_s = 8.0;
    p
}

fn pushed_trot() -> Drive {
    let mut p = straight(Gait::Trot, 0.8, 0.35, 0.45);
    p.duration_s = 8.0;
    p
}

fn turn_in_place() -> Drive {
    let mut p = straight(Gait::Trot, 0.8, 0.35, 0.0);
    p.yaw_rate_rad_s = 0.3;
    p.turn_rad = std::f64::consts::FRAC_PI_2;
    p
}

fn circle() -> Drive {
    let radius_m = 2.0;
    let mut p = straight(Gait::Trot, 0.8, 0.35, 0.3);
    p.yaw_rate_rad_s = 0.3 / radius_m;
    p.distance_m = std::f64::consts::TAU * radius_m;
    p
}

/// The trial named `name`.
pub fn trial(name: &str) -> Result<&'static Trial, TrialLookupError> {
    TRIALS.iter().find(|t| t.name == name).ok_or_else(|| TrialLookupError(name.to_string()))
}

impl Trial {
    /// Runs the trial on `seed` with the shipped controller config.
    pub fn run(&self, seed: u64) -> Result<TrialOutcome, TrialRunError> {
        let course = match self.terrain {
            Terrain::Course(make) => make(),
            Terrain::Steps(s) => s.course(self.name),
        };
        let course = course.map_err(|source| TrialRunError::Course { name: self.name, source: Box::new(source) })?;
        let placement = match self.walk {
            Walk::PerceivedGoal(_, p) => Some(p),
            _ => None,
        };
        let perceived = placement.is_some();
        let mut controller = controller_config();
        if let Some(mu) = course.hints.contact_friction {
            controller.inverse_dynamics_qp.friction_coefficient = mu;
        }
        let mut l = ClosedLoop::new(&course, if perceived { sim_config_with_lidar(seed) } else { sim_config(seed) }, controller);
        stand_up(&mut l);
        let mut perception = if perceived { Some(LoopPerception::new(&perception_config()).map_err(|source| TrialRunError::Perception { name: self.name, source })?) } else { None };
        if let Some(p) = &mut perception {
            p.placement = placement.unwrap_or_default();
            // The ground under the standing robot is never in view (`perceive` says why).
            p.seed_stance(&l);
        }
        l.run_for(1.5, |l| {
            if let Some(regions) = perception.as_mut().and_then(|p| p.step(l)) {
                l.regions = Some(regions);
            }
        });
        let (report, steps, goal) = match self.walk {
            Walk::Stream(make) => {
                let (report, steps) = self.stream(&mut l, &course, make())?;
                (report, steps, None)
            }
            Walk::Goal(gait) | Walk::PerceivedGoal(gait, _) => {
                let (report, goal) = self.walk_to_goal(&mut l, &course, gait, perception)?;
                (report, None, Some(goal))
            }
        };
        let success = !report.fell && report.body_contact_ticks == 0 && report.end_error_m <= END_TOLERANCE_M && report.yaw_error_rad.abs() <= YAW_TOLERANCE_RAD && goal.is_none_or(|g| g.goal_error_m <= END_TOLERANCE_M);
        Ok(TrialOutcome { seed, report, success, steps, goal })
    }

    /// Streams `drive` on `course` (regions from its terrain truth for steps on regions).
    fn stream(&self, l: &mut ClosedLoop, course: &Course, mut drive: Drive) -> Result<(WalkReport, Option<StepsReport>), TrialRunError> {
        let mut probe = None;
        if let Terrain::Steps(s) = self.terrain {
            drive.distance_m = s.distance_m(STEPS_PAST_M);
            probe = Some(StepsProbe::new(s));
        }
        if drive.footholds == Footholds::Regions {
            l.regions = Some(self.regions(course)?);
        }
        let push = self.push;
        let (streamer, report) = walk(l, drive, |l, t| {
            if let Some(p) = push.filter(|p| (t - p.at_s).abs() < 0.0005) {
                // A push the simulator refuses is a trial bug, not a robot failure.
                l.sim.push_base(p.force_world_n, p.duration_s).expect("the trial's push is valid");
            }
            if let Some(probe) = &mut probe {
                probe.observe(l, t);
            }
        });
        Ok((report, probe.map(|p| p.finish(streamer.started.iter().map(|s| s.touchdown_world_m.x)))))
    }

    /// Walks to the course's goal with A* plans: over the regions of `perception` when given
    /// (the loop's regions are its own), else over the course's terrain truth.
    fn walk_to_goal(&self, l: &mut ClosedLoop, course: &Course, gait: GoalGait, perception: Option<LoopPerception>) -> Result<(WalkReport, GoalReport), TrialRunError> {
        let goal = Goal { xy_world_m: nalgebra::Vector2::from(course.goal.xy_m), yaw_rad: course.goal.yaw_rad };
        let mut walker = GoalWalker::new(l, gait, AstarConfig::default(), goal).map_err(|source| TrialRunError::Planner { name: self.name, source })?;
        if perception.is_some() {
            walker.perception = perception;
        } else {
            let truth = self.regions(course)?;
            l.regions = Some(crate::closed_loop::boxed_regions(&truth));
            // The estimate drifts from the simulator's frame as the robot walks: the regions
            // are what a perception would see, in the estimator's frame, once a second.
            walker.perceive = Some(truth);
        }
        let report = walk_with(l, &mut walker, |_, _| {});
        for (t, e) in walker.plan_errors.iter().take(4) {
            eprintln!("{}: at {:.1} s into the walk the A* search found no plan: {e}", self.name, t - walker.start_s());
        }
        if let Some(p) = &walker.perception {
            for r in p.refused.iter().take(3) {
                eprintln!("{}: perception refused a sweep {r}", self.name);
            }
        }
        if walker.perception.is_some() {
            self.check_perceived(l, course, walker.perception.as_ref());
        }
        let feet = l.truth().foot_pos_world_m;
        let centre = feet.iter().fold([0.0; 2], |a, f| [a[0] + 0.25 * f[0], a[1] + 0.25 * f[1]]);
        let goal_error_m = (centre[0] - goal.xy_world_m.x).hypot(centre[1] - goal.xy_world_m.y);
        let goal = GoalReport { goal_error_m, plans: walker.plans, plan_failures: walker.plan_errors.len(), partial: walker.partial, perception: walker.perception.as_ref().map(PerceptionFigures::of) };
        Ok((report, goal))
    }

    /// Prints how the walk's last perceived regions compare with the course's truth moved into
    /// the estimator's frame (issue 15's first item on the sweeps taken while walking): the
    /// faces the map's cells cover are judged.
    fn check_perceived(&self, l: &ClosedLoop, course: &Course, perception: Option<&LoopPerception>) {
        use crate::perception_eval::{evaluate_regions, returns_near, Criteria, EvalConfig};
        let (Some(p), Some(perceived), Ok(truth)) = (perception, l.regions.as_deref(), self.regions(course)) else { return };
        let Some(truth_est) = l.perceived_regions(&truth) else { return };
        let map = p.perception.map();
        let cells: Vec<[f64; 3]> = map.live_cells().map(|i| map.cell(i).mean_world_m.cast::<f64>().into()).collect();
        let walkable = crate::perceive::walkable_only(perceived, crate::perceive::WALKABLE_TILT_DEG);
        let failures = evaluate_regions(&walkable, &truth_est, &returns_near(&cells), &EvalConfig::default()).map(|r| {
            let judged = r.faces.iter().filter(|f| !f.ground && f.observed_area_m2 >= Criteria::default().min_observed_area_m2).count();
            (judged, r.failures(&Criteria::default()).unwrap_or_default())
        });
        match failures {
            Ok((judged, f)) => {
                let f: Vec<String> = f.into_iter().filter(|f| !f.contains("spurious")).collect();
                eprintln!("{}: the walk's regions against the truth in the estimator's frame: {judged} faces judged, {} failures{}{}", self.name, f.len(), if f.is_empty() { "" } else { ": " }, f.join("; "));
            }
            Err(e) => eprintln!("{}: the walk's regions could not be compared: {e}", self.name),
        }
    }

    fn regions(&self, course: &Course) -> Result<Box<shared_types::PlanarRegions>, TrialRunError> {
        cairn_sim::course_regions::course_planar_regions(course).map_err(|source| TrialRunError::Regions { name: self.name, source })
    }
}
