//! Steps: touchdowns from contact transitions ([`crate::gait`]), late and early ones against the
//! threshold, and the controller's step adjustments.

use serde::Serialize;
use shared_types::LEGS;

use crate::config::ReportConfig;
use crate::data::RunData;
use crate::gait::touchdowns;

/// Touchdowns and their timing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Steps {
    /// Touchdowns, all legs.
    pub touchdowns: u64,
    /// Touchdowns per leg, `Quadrant` order (FL, FR, HL, HR).
    pub touchdowns_per_leg: [u64; LEGS],
    /// Touchdowns with a timing error from the controller (the rest had none: unplanned).
    pub timed_touchdowns: u64,
    /// Touchdowns later than the threshold.
    pub late_touchdowns: u64,
    /// Touchdowns earlier than the threshold.
    pub early_touchdowns: u64,
    /// The threshold, s.
    pub threshold_s: f64,
    /// Largest |touchdown error|, s; `None` without timed touchdowns.
    pub max_abs_touchdown_error_s: Option<f64>,
    /// Step adjustments: the last count of each controller instance, summed (each counts
    /// from its start).
    pub step_adjustments: u64,
}

/// The sum over writers (controller instances) of the last value of a cumulative counter.
pub(crate) fn per_writer_total(data: &RunData, counter: impl Fn(&shared_types::ControllerStatus) -> u64) -> u64 {
    let mut last: Vec<(u64, u64)> = Vec::new();
    for s in &data.status {
        let w = s.sample.header.writer_id;
        match last.iter_mut().find(|(id, _)| *id == w) {
            Some(entry) => entry.1 = counter(&s.sample),
            None => last.push((w, counter(&s.sample))),
        }
    }
    last.iter().map(|(_, v)| v).sum()
}

pub(crate) fn steps(data: &RunData, config: &ReportConfig) -> Option<Steps> {
    if data.status.is_empty() {
        return None;
    }
    let all = touchdowns(&data.status, config.touchdown_error_window_ticks);
    let mut per_leg = [0u64; LEGS];
    for t in &all {
        per_leg[t.leg] += 1;
    }
    let errors: Vec<f64> = all.iter().filter_map(|t| t.error_s).collect();
    let threshold = config.late_touchdown_threshold_s;
    Some(Steps {
        touchdowns: all.len() as u64,
        touchdowns_per_leg: per_leg,
        timed_touchdowns: errors.len() as u64,
        late_touchdowns: errors.iter().filter(|&&e| e > threshold).count() as u64,
        early_touchdowns: errors.iter().filter(|&&e| e < -threshold).count() as u64,
        threshold_s: threshold,
        max_abs_touchdown_error_s: errors.iter().map(|e| e.abs()).fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.max(e)))),
        step_adjustments: per_writer_total(data, |s| s.step_adjustments),
    })
}
