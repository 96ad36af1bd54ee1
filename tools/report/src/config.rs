//! The report's tunables (`[report]` of a TOML file) and the optional goal a run is judged
//! against.

use serde::{Deserialize, Serialize};

/// Thresholds of the run report.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// A touchdown whose |touchdown error| exceeds this is late (positive) or early
    /// (negative), s. Default 0.05: a tenth of LLAMA's 0.5 s trot cycle, and more than the
    /// 1 ms tick by far, so only real timing faults count.
    pub late_touchdown_threshold_s: f64,
    /// A touchdown's error is read this many ticks into its stance, counting the transition's
    /// (`crate::gait`). Default 5: the controller sets it in the tick it declares the landing,
    /// the transition's or the next, and keeps it for the whole stance; 5 ms is well inside
    /// the shortest stance.
    pub touchdown_error_window_ticks: usize,
    /// The base has collapsed when its height above the mean of its feet falls below this
    /// fraction of that height when it first balanced. Default 0.7: LLAMA stands 0.55 m above
    /// its feet and lies on its knees at 0.34 m (0.62; measured in the demo, where 0.5 missed
    /// it), while a step up a 0.15 m riser lowers the height over the mean foot by 0.075 m only
    /// (0.86).
    pub collapse_fraction: f64,
    /// Horizontal path length is summed over base positions this far apart in time, s, so the
    /// sway within a step does not add to the distance. Default 0.1 (a fifth of a trot step).
    pub path_sample_period_s: f64,
    /// An estimate and a ground-truth sample pair when their header stamps differ by at most
    /// this, s. Default 0.005: five 1 kHz ticks, far below what drift changes over.
    pub pairing_tolerance_s: f64,
    /// Processes whose restart fails a run (as the e-stop does). Default `motor-driver` and
    /// `controller`: the critical processes of deploy/launch/demo.toml.
    pub critical_processes: Vec<String>,
}

impl Default for ReportConfig {
    fn default() -> Self {
        Self {
            late_touchdown_threshold_s: 0.05,
            touchdown_error_window_ticks: 5,
            collapse_fraction: 0.7,
            path_sample_period_s: 0.1,
            pairing_tolerance_s: 0.005,
            critical_processes: vec!["motor-driver".to_string(), "controller".to_string()],
        }
    }
}

/// Why a [`ReportConfig`] or [`RunGoal`] was refused (the key named).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportConfigError {
    /// A value that must be a positive finite number is not.
    #[error("report.{0} must be a positive number")]
    NotPositive(&'static str),
    /// `collapse_fraction` is not in (0, 1).
    #[error("report.collapse_fraction must lie in (0, 1)")]
    CollapseFraction,
    /// A goal coordinate is not finite.
    #[error("goal.goal_xy_m must be two finite numbers")]
    GoalNotFinite,
}

fn positive(key: &'static str, v: f64) -> Result<(), ReportConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ReportConfigError::NotPositive(key))
    }
}

impl ReportConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), ReportConfigError> {
        positive("late_touchdown_threshold_s", self.late_touchdown_threshold_s)?;
        positive("path_sample_period_s", self.path_sample_period_s)?;
        positive("pairing_tolerance_s", self.pairing_tolerance_s)?;
        if self.touchdown_error_window_ticks == 0 {
            return Err(ReportConfigError::NotPositive("touchdown_error_window_ticks"));
        }
        if !(self.collapse_fraction > 0.0 && self.collapse_fraction < 1.0) {
            return Err(ReportConfigError::CollapseFraction);
        }
        Ok(())
    }
}

/// Where the run was meant to end, for [`Outcome`](crate::Outcome).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunGoal {
    /// Goal position, horizontal, in the frame of the position used (ground truth's world
    /// frame when recorded, else the estimator's), m.
    pub goal_xy_m: [f64; 2],
    /// Reached when the base is this close to the goal, horizontally, m.
    pub tolerance_m: f64,
    /// Longest the walk may take, from its first walking tick, s.
    pub timeout_s: f64,
}

impl RunGoal {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), ReportConfigError> {
        if !self.goal_xy_m.iter().all(|v| v.is_finite()) {
            return Err(ReportConfigError::GoalNotFinite);
        }
        positive("goal.tolerance_m", self.tolerance_m)?;
        positive("goal.timeout_s", self.timeout_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_valid_and_each_bad_key_is_named() {
        ReportConfig::default().validate().unwrap();
        let bad = ReportConfig { late_touchdown_threshold_s: f64::NAN, ..ReportConfig::default() };
        assert_eq!(bad.validate(), Err(ReportConfigError::NotPositive("late_touchdown_threshold_s")));
        let bad = ReportConfig { collapse_fraction: 1.0, ..ReportConfig::default() };
        assert_eq!(bad.validate(), Err(ReportConfigError::CollapseFraction));
        let bad = ReportConfig { touchdown_error_window_ticks: 0, ..ReportConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("touchdown_error_window_ticks"));
        let goal = RunGoal { goal_xy_m: [1.0, f64::INFINITY], tolerance_m: 0.2, timeout_s: 10.0 };
        assert_eq!(goal.validate(), Err(ReportConfigError::GoalNotFinite));
        let goal = RunGoal { goal_xy_m: [1.0, 0.0], tolerance_m: 0.0, timeout_s: 10.0 };
        assert_eq!(goal.validate(), Err(ReportConfigError::NotPositive("goal.tolerance_m")));
    }
}
