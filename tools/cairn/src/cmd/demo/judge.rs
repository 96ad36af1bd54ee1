//! How a demo run ends, judged from what the deployment publishes: [`Judge`] is fed the
//! simulator's ground truth (the referee: the stack never reads it), the controller's mode,
//! the plans and the supervisor's e-stop, and says when the robot is ready to walk and how
//! the walk ended. Pure: no channel, no clock but simulated time.

use serde::{Deserialize, Serialize};

/// Why a run failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", content = "detail", rename_all = "kebab-case")]
pub enum Failure {
    /// The simulator's fall detector fired.
    Fall,
    /// The goal was not reached within the time allowed.
    Timeout,
    /// The planner published no plan within [`JudgeConfig::no_plan_s`] of the goal.
    NoPlan,
    /// The e-stop engaged or the robot never stood up.
    ProcessFault(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Fall => write!(f, "fall"),
            Self::Timeout => write!(f, "timeout"),
            Self::NoPlan => write!(f, "no plan"),
            Self::ProcessFault(why) => write!(f, "process fault: {why}"),
        }
    }
}

/// The judge's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JudgeConfig {
    /// The goal: where the true stance centre (the feet's mean) must end, world x-y, m.
    pub goal_xy_m: [f64; 2],
    /// How close to the goal counts as reached, m.
    pub tolerance_m: f64,
    /// How long the stance must stay within the tolerance, s of simulated time.
    pub settle_s: f64,
    /// The longest walk, s of simulated time from the walk's start.
    pub timeout_s: f64,
    /// How long after the goal the first plan may take, s (0: plans are not expected).
    pub no_plan_s: f64,
    /// How long the robot must have stood balanced before it walks, s.
    pub stand_s: f64,
    /// The longest wait for the robot to stand, s of simulated time from the first sample.
    pub stand_timeout_s: f64,
}

/// Defaults: the tolerance of the lockstep trials' goal walks is 0.5 m; a demo asks for less.
pub const GOAL_TOLERANCE_M: f64 = 0.3;

/// Where a run is.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Standing up, or waiting for the terrain.
    Preparing,
    /// Ready: the walk may start now.
    Ready,
    /// Walking.
    Walking,
    /// Ended.
    Done(Result<(), Failure>),
}

/// One look at the run (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Simulated time, s.
    pub sim_s: f64,
    /// The true stance centre, world x-y, m.
    pub stance_xy_m: [f64; 2],
    /// The simulator's fall flag.
    pub fallen: bool,
    /// The controller balances standing or walking (its mode is stand or walk).
    pub balanced: bool,
    /// The terrain the walk needs is there (a regions sample, when perception runs).
    pub terrain_ready: bool,
    /// Plans received so far.
    pub plans: u64,
    /// The e-stop is engaged.
    pub estop: bool,
}

/// The judge (module docs).
#[derive(Debug, Clone)]
pub struct Judge {
    config: JudgeConfig,
    first_s: Option<f64>,
    balanced_since_s: Option<f64>,
    walk_start_s: Option<f64>,
    within_since_s: Option<f64>,
    verdict: Verdict,
}

impl Judge {
    /// A judge with `config`.
    pub fn new(config: JudgeConfig) -> Self {
        Self { config, first_s: None, balanced_since_s: None, walk_start_s: None, within_since_s: None, verdict: Verdict::Preparing }
    }

    /// The walk starts now (the goal or the first velocity command was sent).
    pub fn start_walk(&mut self, sim_s: f64) {
        if self.walk_start_s.is_none() {
            self.walk_start_s = Some(sim_s);
            self.verdict = Verdict::Walking;
        }
    }

    /// Simulated time since the walk started, s.
    pub fn walk_s(&self, sim_s: f64) -> f64 {
        self.walk_start_s.map_or(0.0, |t| sim_s - t)
    }

    /// The distance from `xy` to the goal, m.
    pub fn to_goal_m(&self, xy: [f64; 2]) -> f64 {
        (xy[0] - self.config.goal_xy_m[0]).hypot(xy[1] - self.config.goal_xy_m[1])
    }

    /// Takes one observation; returns the verdict after it (an ended run stays ended).
    pub fn observe(&mut self, o: &Observation) -> &Verdict {
        if matches!(self.verdict, Verdict::Done(_)) {
            return &self.verdict;
        }
        let first = *self.first_s.get_or_insert(o.sim_s);
        let ended = if o.fallen {
            Some(Err(Failure::Fall))
        } else if o.estop {
            Some(Err(Failure::ProcessFault("the e-stop engaged".into())))
        } else {
            match self.walk_start_s {
                None => self.prepare(o, first),
                Some(start) => self.walk(o, start),
            }
        };
        if let Some(e) = ended {
            self.verdict = Verdict::Done(e);
        }
        &self.verdict
    }

    fn prepare(&mut self, o: &Observation, first: f64) -> Option<Result<(), Failure>> {
        let c = self.config;
        self.balanced_since_s = if o.balanced { Some(self.balanced_since_s.unwrap_or(o.sim_s)) } else { None };
        if self.balanced_since_s.is_some_and(|t| o.sim_s - t >= c.stand_s) && o.terrain_ready {
            self.verdict = Verdict::Ready;
        } else if o.sim_s - first > c.stand_timeout_s {
            let why = if o.balanced { "no terrain from the perception" } else { "the robot did not stand up" };
            return Some(Err(Failure::ProcessFault(format!("{why} within {:.0} s", c.stand_timeout_s))));
        }
        None
    }

    fn walk(&mut self, o: &Observation, start: f64) -> Option<Result<(), Failure>> {
        let c = self.config;
        let t = o.sim_s - start;
        if self.to_goal_m(o.stance_xy_m) <= c.tolerance_m {
            let since = *self.within_since_s.get_or_insert(o.sim_s);
            if o.sim_s - since >= c.settle_s {
                return Some(Ok(()));
            }
        } else {
            self.within_since_s = None;
        }
        if c.no_plan_s > 0.0 && o.plans == 0 && t > c.no_plan_s {
            Some(Err(Failure::NoPlan))
        } else if t > c.timeout_s {
            Some(Err(Failure::Timeout))
        } else {
            None
        }
    }
}

/// A planar pose: x, y, m, and yaw, rad.
pub type Planar = ([f64; 2], f64);

/// `xy_world` moved into the estimator's frame, given the base's true pose and its estimate at
/// the same instant: how an operator standing by the robot names a goal in the robot's map.
pub fn into_estimate_frame(xy_world: [f64; 2], truth: Planar, estimate: Planar) -> [f64; 2] {
    let (dx, dy) = (xy_world[0] - truth.0[0], xy_world[1] - truth.0[1]);
    let (s, c) = (estimate.1 - truth.1).sin_cos();
    [estimate.0[0] + c * dx - s * dy, estimate.0[1] + s * dx + c * dy]
}

/// The yaw of a quaternion stored x, y, z, w, rad.
pub fn yaw_of(q_xyzw: [f64; 4]) -> f64 {
    let [x, y, z, w] = q_xyzw;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_goal_keeps_its_place_relative_to_the_robot_in_the_estimators_frame() {
        // The robot truly at (1, 0) facing +x; the estimator believes (0, 2) facing +y.
        let g = into_estimate_frame([3.0, 1.0], ([1.0, 0.0], 0.0), ([0.0, 2.0], std::f64::consts::FRAC_PI_2));
        assert!((g[0] - -1.0).abs() < 1e-12 && (g[1] - 4.0).abs() < 1e-12, "{g:?}");
        assert_eq!(into_estimate_frame([3.0, 1.0], ([1.0, 0.0], 0.3), ([1.0, 0.0], 0.3)), [3.0, 1.0]);
        let half = std::f64::consts::FRAC_1_SQRT_2;
        assert!((yaw_of([0.0, 0.0, half, half]) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    const CONFIG: JudgeConfig = JudgeConfig { goal_xy_m: [2.0, 0.0], tolerance_m: 0.3, settle_s: 1.0, timeout_s: 20.0, no_plan_s: 5.0, stand_s: 1.0, stand_timeout_s: 30.0 };

    fn at(sim_s: f64, x: f64) -> Observation {
        Observation { sim_s, stance_xy_m: [x, 0.0], fallen: false, balanced: true, terrain_ready: true, plans: 1, estop: false }
    }

    fn walking(j: &mut Judge) {
        assert_eq!(j.observe(&at(0.0, 0.0)), &Verdict::Preparing, "not yet stood long enough");
        assert_eq!(j.observe(&at(1.0, 0.0)), &Verdict::Ready);
        j.start_walk(1.0);
    }

    #[test]
    fn a_walk_that_stays_at_the_goal_succeeds_once_settled() {
        let mut j = Judge::new(CONFIG);
        walking(&mut j);
        assert_eq!(j.observe(&at(5.0, 1.8)), &Verdict::Walking, "within the tolerance, not settled");
        assert_eq!(j.observe(&at(5.5, 1.5)), &Verdict::Walking, "left the tolerance: the settling starts again");
        assert_eq!(j.observe(&at(6.0, 1.9)), &Verdict::Walking);
        assert_eq!(j.observe(&at(7.0, 2.0)), &Verdict::Done(Ok(())));
        assert_eq!(j.observe(&Observation { fallen: true, ..at(8.0, 2.0) }), &Verdict::Done(Ok(())), "an ended run stays ended");
    }

    #[test]
    fn falls_timeouts_missing_plans_and_faults_end_the_walk() {
        let mut j = Judge::new(CONFIG);
        walking(&mut j);
        assert_eq!(j.observe(&Observation { fallen: true, ..at(3.0, 1.0) }), &Verdict::Done(Err(Failure::Fall)));
        let mut j = Judge::new(CONFIG);
        walking(&mut j);
        assert_eq!(j.observe(&at(21.5, 1.0)), &Verdict::Done(Err(Failure::Timeout)));
        let mut j = Judge::new(CONFIG);
        walking(&mut j);
        assert_eq!(j.observe(&Observation { plans: 0, ..at(4.0, 0.0) }), &Verdict::Walking, "plans may take a while");
        assert_eq!(j.observe(&Observation { plans: 0, ..at(6.5, 0.0) }), &Verdict::Done(Err(Failure::NoPlan)));
        let mut j = Judge::new(CONFIG);
        walking(&mut j);
        assert!(matches!(j.observe(&Observation { estop: true, ..at(2.0, 0.0) }), Verdict::Done(Err(Failure::ProcessFault(_)))));
    }

    #[test]
    fn a_robot_that_never_stands_or_never_sees_fails_before_walking() {
        let mut j = Judge::new(CONFIG);
        j.observe(&Observation { balanced: false, ..at(0.0, 0.0) });
        let v = j.observe(&Observation { balanced: false, ..at(31.0, 0.0) }).clone();
        assert!(matches!(&v, Verdict::Done(Err(Failure::ProcessFault(w))) if w.contains("stand")), "{v:?}");
        let mut j = Judge::new(CONFIG);
        j.observe(&Observation { terrain_ready: false, ..at(0.0, 0.0) });
        let v = j.observe(&Observation { terrain_ready: false, ..at(31.0, 0.0) }).clone();
        assert!(matches!(&v, Verdict::Done(Err(Failure::ProcessFault(w))) if w.contains("terrain")), "{v:?}");
    }
}
