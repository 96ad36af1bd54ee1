//! The deployment's health (the supervisor's last sample, and the e-stop) and whether the robot
//! fell.
//!
//! A fall is the simulator's fall detector (`GroundTruth::fallen`) firing after the controller
//! first balanced (the detector latches, and a robot that starts lying on its knees, as the demo
//! does, trips it during the stand-up: fired before, it says nothing and is ignored), or a
//! collapse of the base: its height above the mean of its feet (true when recorded, else
//! estimated) below `collapse_fraction` of that height over the first second it balanced.

use std::collections::BTreeMap;

use serde::Serialize;
use shared_types::{OperatorModeKind, ProcessState, SupervisorHealth, MAX_CHANNELS, MAX_PROCESSES};

use super::motion::PositionSource;
use crate::config::ReportConfig;
use crate::data::RunData;

/// One supervised process at the last health sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProcessFigures {
    /// Restarts since the supervisor started.
    pub restarts: u32,
    /// Deadline misses on the channels it must publish.
    pub deadline_misses: u64,
    /// Its state (`stopped`, `starting`, `running`, `backing_off`, `failed`).
    pub state: Option<ProcessState>,
}

/// The supervisor's view at the end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Health {
    /// Per process, from the last `supervisor/health` sample.
    pub processes: BTreeMap<String, ProcessFigures>,
    /// Deadline misses per watched channel, from the last health sample.
    pub channel_deadline_misses: BTreeMap<String, u64>,
    /// The e-stop was engaged at some point (health's `estop` or `supervisor/estop`).
    pub estop_engaged: bool,
    /// Tick time it was first seen engaged, s.
    pub estop_first_s: Option<f64>,
    /// Why, from the first engaged `supervisor/estop` sample.
    pub estop_reason: Option<String>,
    /// Critical processes (config `critical_processes`) that restarted.
    pub critical_restarts: Vec<String>,
    /// Tick time of the first health sample showing a critical restart, s.
    pub critical_restart_first_s: Option<f64>,
}

fn name(bytes: &[u8]) -> String {
    shared_types::text::as_str(bytes).unwrap_or("?").to_string()
}

fn critical_restarted(h: &SupervisorHealth, config: &ReportConfig) -> Vec<String> {
    let n = (h.process_len as usize).min(MAX_PROCESSES);
    h.processes[..n].iter().filter(|p| p.restarts > 0).map(|p| name(&p.name)).filter(|n| config.critical_processes.contains(n)).collect()
}

pub(crate) fn health(data: &RunData, config: &ReportConfig) -> Option<Health> {
    if data.health.is_empty() && data.estop.is_empty() {
        return None;
    }
    let mut out = Health {
        processes: BTreeMap::new(),
        channel_deadline_misses: BTreeMap::new(),
        estop_engaged: false,
        estop_first_s: None,
        estop_reason: None,
        critical_restarts: Vec::new(),
        critical_restart_first_s: None,
    };
    if let Some(last) = data.health.last() {
        let h = &last.sample;
        for p in &h.processes[..(h.process_len as usize).min(MAX_PROCESSES)] {
            out.processes.insert(name(&p.name), ProcessFigures { restarts: p.restarts, deadline_misses: p.deadline_misses, state: ProcessState::from_code(p.state) });
        }
        for c in &h.channels[..(h.channel_len as usize).min(MAX_CHANNELS)] {
            out.channel_deadline_misses.insert(name(&c.name), c.deadline_misses);
        }
        out.critical_restarts = critical_restarted(h, config);
    }
    out.critical_restart_first_s = data.health.iter().find(|h| !critical_restarted(&h.sample, config).is_empty()).map(|h| h.t_s);
    let from_health = data.health.iter().find(|h| h.sample.estop != 0).map(|h| h.t_s);
    let from_estop = data.estop.iter().find(|e| e.sample.engaged != 0);
    out.estop_reason = from_estop.map(|e| name(&e.sample.reason));
    out.estop_first_s = [from_health, from_estop.map(|e| e.t_s)].into_iter().flatten().min_by(f64::total_cmp);
    out.estop_engaged = out.estop_first_s.is_some();
    Some(out)
}

/// What showed the fall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FallCause {
    /// The simulator's fall detector fired.
    SimulatorDetector,
    /// The base collapsed onto its feet.
    BaseCollapse,
}

/// Whether the robot fell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fall {
    /// It fell.
    pub fallen: bool,
    /// What showed it first.
    pub cause: Option<FallCause>,
    /// Tick time of the fall, s.
    pub at_s: Option<f64>,
    /// Whose heights the collapse check used; `None` when it could not run (no balancing tick).
    pub height_source: Option<PositionSource>,
    /// Base height above its feet over the first balancing second (median), m.
    pub standing_height_m: Option<f64>,
    /// The simulator's detector had already fired when the controller first balanced, so it
    /// was not used.
    pub detector_fired_before_balancing: bool,
}

/// (tick time, base height above the mean of the feet) of the best source.
fn heights(data: &RunData) -> Option<(PositionSource, Vec<(f64, f64)>)> {
    if !data.truth.is_empty() {
        return Some((PositionSource::GroundTruth, data.truth.iter().map(|s| (s.t_s, s.sample.base_world_m[2] - s.sample.feet_mean_z_m)).collect()));
    }
    let est = data.estimate.iter().map(|s| {
        let feet = s.sample.foot_pos_world_m.iter().map(|f| f[2]).sum::<f64>() / 4.0;
        (s.t_s, s.sample.world_pose_base.position_m[2] - feet)
    });
    (!data.estimate.is_empty()).then(|| (PositionSource::Estimate, est.collect()))
}

/// The first collapse: (time, source, standing height), or the source and height without one.
fn collapse(data: &RunData, config: &ReportConfig) -> Option<(Option<f64>, PositionSource, f64)> {
    let balancing = [OperatorModeKind::Stand.code(), OperatorModeKind::Walk.code()];
    let t_bal = data.status.iter().find(|s| balancing.contains(&s.sample.mode))?.t_s;
    let (source, h) = heights(data)?;
    let mut first: Vec<f64> = h.iter().filter(|(t, v)| *t >= t_bal && *t <= t_bal + 1.0 && v.is_finite()).map(|(_, v)| *v).collect();
    first.sort_by(f64::total_cmp);
    let standing = *first.get(first.len() / 2)?;
    let at = h.iter().find(|(t, v)| *t >= t_bal && *v < config.collapse_fraction * standing).map(|(t, _)| *t);
    Some((at, source, standing))
}

pub(crate) fn fall(data: &RunData, config: &ReportConfig) -> Option<Fall> {
    if data.truth.is_empty() && data.estimate.is_empty() && data.status.is_empty() {
        return None;
    }
    let balancing = [OperatorModeKind::Stand.code(), OperatorModeKind::Walk.code()];
    let t_bal = data.status.iter().find(|s| balancing.contains(&s.sample.mode)).map(|s| s.t_s);
    let fired = data.truth.iter().find(|s| s.sample.fallen).map(|s| s.t_s);
    let early = matches!((fired, t_bal), (Some(f), Some(b)) if f < b);
    let detector = fired.filter(|_| !early);
    let c = collapse(data, config);
    let collapsed = c.and_then(|c| c.0);
    let (cause, at_s) = match (detector, collapsed) {
        (Some(d), Some(k)) if k < d => (Some(FallCause::BaseCollapse), Some(k)),
        (Some(d), _) => (Some(FallCause::SimulatorDetector), Some(d)),
        (None, Some(k)) => (Some(FallCause::BaseCollapse), Some(k)),
        (None, None) => (None, None),
    };
    Some(Fall { fallen: cause.is_some(), cause, at_s, height_source: c.map(|c| c.1), standing_height_m: c.map(|c| c.2), detector_fired_before_balancing: early })
}
