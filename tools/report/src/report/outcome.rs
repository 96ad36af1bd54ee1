//! The run judged against a [`RunGoal`]: success when the base (true, else estimated) comes
//! within `tolerance_m` of the goal, horizontally, within `timeout_s` of the first walking tick
//! (the first status sample when it never walked), before any fall or process fault. Otherwise
//! a fall or a process fault (the e-stop engaged, or a critical process restarted), whichever
//! came first (an e-stop damps the robot, which then collapses: the fault is the cause); else no
//! footstep plan ever recorded; else a timeout (also when the recording ends before the timeout
//! without the goal reached).

use serde::Serialize;

use super::health::{Fall, Health};
use super::motion::{base_path, PositionSource};
use crate::config::RunGoal;
use crate::data::RunData;

/// Why a run failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum FailureReason {
    /// The robot fell.
    Fall {
        /// Tick time of the fall, s.
        at_s: Option<f64>,
    },
    /// The goal was not reached within the timeout (or before the recording ended).
    Timeout {
        /// Closest horizontal approach to the goal within the timeout, m; `None` without any
        /// base position.
        closest_m: Option<f64>,
    },
    /// No footstep plan was ever recorded.
    NoPlan,
    /// The e-stop engaged or a critical process restarted.
    ProcessFault {
        /// The e-stop engaged.
        estop: bool,
        /// Critical processes that restarted.
        restarted: Vec<String>,
        /// Tick time of the first fault seen, s.
        at_s: Option<f64>,
    },
}

/// The run against its goal.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "result")]
pub enum Outcome {
    /// The goal was reached.
    Success {
        /// From the first walking tick to reaching the goal, s.
        time_to_goal_s: f64,
        /// Whose position reached it.
        source: PositionSource,
    },
    /// It was not.
    Failure(FailureReason),
}

impl Outcome {
    /// Whether the run succeeded.
    pub fn is_success(&self) -> bool {
        matches!(self, Outcome::Success { .. })
    }
}

pub(crate) fn outcome(data: &RunData, goal: &RunGoal, fall: Option<&Fall>, health: Option<&Health>) -> Outcome {
    let start_s = data.walk_start_s();
    let deadline_s = start_s + goal.timeout_s;
    let path = base_path(data);
    let distance = |p: &[f64; 3]| (p[0] - goal.goal_xy_m[0]).hypot(p[1] - goal.goal_xy_m[1]);
    let within: Vec<(f64, f64)> = path.iter().flat_map(|(_, pts)| pts.iter()).filter(|(t, _)| *t >= start_s && *t <= deadline_s).map(|(t, p)| (*t, distance(p))).filter(|(_, d)| d.is_finite()).collect();
    let reached_s = within.iter().find(|(_, d)| *d <= goal.tolerance_m).map(|(t, _)| *t);
    let fall_s = fall.filter(|f| f.fallen).map(|f| f.at_s.unwrap_or(f64::NEG_INFINITY));
    let fault_s = health.and_then(|h| {
        let at = [h.estop_first_s, h.critical_restart_first_s].into_iter().flatten().min_by(f64::total_cmp);
        (h.estop_engaged || !h.critical_restarts.is_empty()).then(|| at.unwrap_or(f64::NEG_INFINITY))
    });
    if let (Some(t), Some((source, _))) = (reached_s, &path) {
        if fall_s.is_none_or(|f| t < f) && fault_s.is_none_or(|f| t < f) {
            return Outcome::Success { time_to_goal_s: t - start_s, source: *source };
        }
    }
    let fault_first = matches!((fault_s, fall_s), (Some(a), Some(b)) if a <= b);
    let reason = if fall_s.is_some() && !fault_first {
        FailureReason::Fall { at_s: fall.and_then(|f| f.at_s) }
    } else if let (Some(_), Some(h)) = (fault_s, health) {
        let at_s = [h.estop_first_s, h.critical_restart_first_s].into_iter().flatten().min_by(f64::total_cmp);
        FailureReason::ProcessFault { estop: h.estop_engaged, restarted: h.critical_restarts.clone(), at_s }
    } else if data.plans.is_empty() {
        FailureReason::NoPlan
    } else {
        FailureReason::Timeout { closest_m: within.iter().map(|(_, d)| *d).min_by(f64::total_cmp) }
    };
    Outcome::Failure(reason)
}
