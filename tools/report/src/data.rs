//! The samples a report and its plots need, taken out of a [`Recording`] once: typed, in file
//! order, each with its time on the run's tick clock ([`TickClock`]).
//!
//! A channel that is absent gives an empty series and is listed in [`RunData::missing`]; a
//! channel whose stored type or layout is not this build's is refused with a typed error (its
//! bytes would be read as the wrong fields); a message of the wrong size is skipped and
//! counted.

use cairn_recorder::Recording;
use shared_types::channels::{CONTROLLER_STATUS, ESTIMATOR_STATE, ESTOP, FOOTSTEP_PLAN, GROUND_TRUTH, JOINT_COMMAND, SUPERVISOR_HEALTH};
use shared_types::{ControllerStatus, EStop, EstimatorState, FootstepPlan, GroundTruth, Sample, SupervisorHealth, LEGS};

use crate::clock::TickClock;

/// A channel of the recording cannot be read as this build's type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DataError {
    /// The channel carries another type than the registry says.
    #[error("channel `{channel}` carries `{found}`, not `{expected}`")]
    WrongType {
        /// The channel.
        channel: String,
        /// Its type in the file.
        found: String,
        /// The registry's type.
        expected: &'static str,
    },
    /// The file stores another layout of the type (written by another build).
    #[error("channel `{channel}`: the recording's layout of `{type_name}` is not this build's; read it with the build that wrote it")]
    LayoutMismatch {
        /// The channel.
        channel: String,
        /// Its type.
        type_name: String,
    },
}

/// One sample with its times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped<T> {
    /// Time on the run's tick clock, s ([`TickClock`]).
    pub t_s: f64,
    /// The sample header's stamp, `CLOCK_MONOTONIC` ns.
    pub stamp_ns: u64,
    /// The sample.
    pub sample: T,
}

/// What the report keeps of a ground-truth sample (the full one carries joints and forces).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPoint {
    /// Simulated time, ns since the start of the simulation.
    pub sim_time_ns: u64,
    /// True base position, world frame, m.
    pub base_world_m: [f64; 3],
    /// Mean height of the four true feet, world frame, m.
    pub feet_mean_z_m: f64,
    /// The simulator's fall detector has fired.
    pub fallen: bool,
}

impl TruthPoint {
    fn of(g: &GroundTruth) -> Self {
        Self {
            sim_time_ns: g.sim_time_ns,
            base_world_m: g.world_pose_base.position_m,
            feet_mean_z_m: g.foot_pos_world_m.iter().map(|f| f[2]).sum::<f64>() / LEGS as f64,
            fallen: g.fallen != 0,
        }
    }
}

/// The typed series of one recording.
#[derive(Debug, Clone, Default)]
pub struct RunData {
    /// `controller/status`.
    pub status: Vec<Stamped<ControllerStatus>>,
    /// `controller/estimator_state`, less the samples without an estimate (base and feet all
    /// exactly zero).
    pub estimate: Vec<Stamped<EstimatorState>>,
    /// `sim/ground_truth` (empty on a robot).
    pub truth: Vec<Stamped<TruthPoint>>,
    /// `supervisor/health`.
    pub health: Vec<Stamped<Box<SupervisorHealth>>>,
    /// `supervisor/estop`.
    pub estop: Vec<Stamped<EStop>>,
    /// `planner/footstep_plan`.
    pub plans: Vec<Stamped<Box<FootstepPlan>>>,
    /// Messages on `controller/joint_command` (only counted).
    pub joint_commands: usize,
    /// Channels the report reads that the recording does not have.
    pub missing: Vec<&'static str>,
    /// Messages skipped because their size is not their type's.
    pub undecodable: usize,
    /// The clock every `t_s` is on.
    pub clock: TickClock,
}

/// The channels read, for [`RunData::missing`].
pub const CHANNELS_READ: [&str; 7] = [
    CONTROLLER_STATUS.spec.name,
    ESTIMATOR_STATE.spec.name,
    GROUND_TRUTH.spec.name,
    SUPERVISOR_HEALTH.spec.name,
    ESTOP.spec.name,
    FOOTSTEP_PLAN.spec.name,
    JOINT_COMMAND.spec.name,
];

/// The samples of `channel` as `T`, each mapped by `keep` (so a large sample is not held twice),
/// with their header stamps; `Ok(None)` when absent.
fn samples<T: Sample, U>(rec: &Recording, channel: &'static str, undecodable: &mut usize, keep: impl Fn(&T) -> U) -> Result<Option<Vec<(u64, U)>>, DataError> {
    let Some(c) = rec.channels.get(channel) else { return Ok(None) };
    if c.type_name != T::TYPE_NAME {
        return Err(DataError::WrongType { channel: channel.to_string(), found: c.type_name.clone(), expected: T::TYPE_NAME });
    }
    if !c.layout_matches {
        return Err(DataError::LayoutMismatch { channel: channel.to_string(), type_name: c.type_name.clone() });
    }
    let size = std::mem::size_of::<T>();
    let mut out = Vec::with_capacity(c.messages.len());
    for m in &c.messages {
        if m.data.len() != size {
            *undecodable += 1;
            continue;
        }
        let s: T = bytemuck::pod_read_unaligned(&m.data);
        out.push((s.header().stamp_ns, keep(&s)));
    }
    Ok(Some(out))
}

/// Whether an estimator sample carries an estimate: without one (before the first IMU sample,
/// or while damped after an e-stop) the controller publishes the base and feet at exactly zero.
fn has_estimate(e: &EstimatorState) -> bool {
    e.world_pose_base.position_m != [0.0; 3] || e.foot_pos_world_m.iter().any(|f| *f != [0.0; 3])
}

/// `samples` placed on `clock`.
fn stamped<T>(clock: &TickClock, samples: Option<Vec<(u64, T)>>) -> Vec<Stamped<T>> {
    samples.unwrap_or_default().into_iter().map(|(stamp_ns, sample)| Stamped { t_s: clock.at(stamp_ns), stamp_ns, sample }).collect()
}

impl RunData {
    /// Reads the channels the report needs from `rec`.
    pub fn from_recording(rec: &Recording) -> Result<Self, DataError> {
        let mut d = RunData::default();
        let u = &mut d.undecodable;
        let status = samples(rec, CONTROLLER_STATUS.spec.name, u, |s: &ControllerStatus| *s)?;
        let estimate = samples(rec, ESTIMATOR_STATE.spec.name, u, |s: &EstimatorState| *s)?.map(|v| v.into_iter().filter(|(_, e)| has_estimate(e)).collect());
        let truth = samples(rec, GROUND_TRUTH.spec.name, u, TruthPoint::of)?;
        let health = samples(rec, SUPERVISOR_HEALTH.spec.name, u, |s: &SupervisorHealth| Box::new(*s))?;
        let estop = samples(rec, ESTOP.spec.name, u, |s: &EStop| *s)?;
        let plans = samples(rec, FOOTSTEP_PLAN.spec.name, u, |s: &FootstepPlan| Box::new(*s))?;
        let commands = rec.channels.get(JOINT_COMMAND.spec.name).map(|c| c.messages.len());
        d.missing = CHANNELS_READ.iter().copied().filter(|c| !rec.channels.contains_key(*c)).collect();
        d.joint_commands = commands.unwrap_or(0);
        let status = status.unwrap_or_default();
        let rate_hz = rec
            .channels
            .get(CONTROLLER_STATUS.spec.name)
            .and_then(|c| c.metadata.get("rate_hz"))
            .and_then(|r| r.parse::<f64>().ok())
            .filter(|r| r.is_finite() && *r > 0.0)
            .unwrap_or(CONTROLLER_STATUS.spec.rate_hz);
        let first_stamp = rec.channels.values().flat_map(|c| c.messages.iter().map(|m| m.publish_time_ns)).min();
        d.clock = TickClock::from_ticks(status.iter().map(|(_, s)| (s.header.stamp_ns, s.header.seq, s.header.writer_id)), 1.0 / rate_hz, first_stamp);
        let clock = &d.clock;
        d.status = stamped(clock, Some(status));
        d.estimate = stamped(clock, estimate);
        d.truth = stamped(clock, truth);
        d.health = stamped(clock, health);
        d.estop = stamped(clock, estop);
        d.plans = stamped(clock, plans);
        Ok(d)
    }

    /// The first status sample in walking mode, if the controller ever walked.
    pub fn first_walking(&self) -> Option<&Stamped<ControllerStatus>> {
        self.status.iter().find(|s| s.sample.mode == shared_types::OperatorModeKind::Walk.code())
    }

    /// Time of the first walking tick, s; else of the first status sample; else 0.
    pub fn walk_start_s(&self) -> f64 {
        self.first_walking().or(self.status.first()).map_or(0.0, |s| s.t_s)
    }

    /// Time drift is measured from: the first walking tick, else the first balancing one (before
    /// the stand-up ends the estimate may not be set), else the first status sample; else 0.
    pub fn drift_start_s(&self) -> f64 {
        let balancing = [shared_types::OperatorModeKind::Stand.code(), shared_types::OperatorModeKind::Walk.code()];
        self.first_walking().or_else(|| self.status.iter().find(|s| balancing.contains(&s.sample.mode))).or(self.status.first()).map_or(0.0, |s| s.t_s)
    }

    /// (tick time, estimated base, true base) of each estimate from [`Self::drift_start_s`] paired with the ground-truth sample nearest its header stamp,
    /// when within `tolerance_s`; in estimate order.
    pub fn pairs(&self, tolerance_s: f64) -> Vec<(f64, [f64; 3], [f64; 3])> {
        let mut truth: Vec<(u64, [f64; 3])> = self.truth.iter().map(|s| (s.stamp_ns, s.sample.base_world_m)).collect();
        truth.sort_by_key(|t| t.0);
        let tolerance_ns = (tolerance_s * 1e9) as u64;
        let start_s = self.drift_start_s();
        let mut out = Vec::new();
        for e in self.estimate.iter().filter(|e| e.t_s >= start_s) {
            let i = truth.partition_point(|t| t.0 < e.stamp_ns);
            let nearest = [i.checked_sub(1), Some(i)].into_iter().flatten().filter_map(|j| truth.get(j)).min_by_key(|t| t.0.abs_diff(e.stamp_ns));
            if let Some(&(_, p)) = nearest.filter(|t| t.0.abs_diff(e.stamp_ns) <= tolerance_ns) {
                out.push((e.t_s, e.sample.world_pose_base.position_m, p));
            }
        }
        out
    }

    /// Estimate minus truth at the first pair ([`Self::pairs`]): what moves a true position into
    /// the estimator's frame as it was when the walk started (translation only).
    pub fn truth_to_estimate_offset(&self, tolerance_s: f64) -> Option<[f64; 3]> {
        let (_, e, t) = *self.pairs(tolerance_s).first()?;
        let d: [f64; 3] = std::array::from_fn(|k| e[k] - t[k]);
        d.iter().all(|v| v.is_finite()).then_some(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_with_base_and_feet_at_exactly_zero_has_no_estimate() {
        let mut e: EstimatorState = bytemuck::Zeroable::zeroed();
        assert!(!has_estimate(&e));
        e.foot_pos_world_m[2][0] = 1e-9;
        assert!(has_estimate(&e));
        e.foot_pos_world_m[2][0] = 0.0;
        e.world_pose_base.position_m[2] = 0.55;
        assert!(has_estimate(&e));
    }
}
