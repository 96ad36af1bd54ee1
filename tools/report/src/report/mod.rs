//! The run report: one figure per question a reviewer of a walk asks, each `None` when the
//! recording lacks what it needs ([`RunData::missing`] says which channels were absent).
//!
//! Every time is on the tick clock ([`crate::clock`]); every position in the world frame of its
//! source (ground truth's for the true base, the estimator's for the estimate, DCM and CoM).

mod display;
mod health;
mod motion;
mod outcome;
mod steps;
mod timing;
mod tracking;

use std::collections::BTreeMap;

use cairn_recorder::{Recording, RecordingEnd};
use serde::Serialize;

use crate::config::{ReportConfig, ReportConfigError, RunGoal};
use crate::data::{DataError, RunData};

pub use health::{Fall, FallCause, Health, ProcessFigures};
pub use motion::{Motion, PositionSource};
pub use outcome::{FailureReason, Outcome};
pub use steps::Steps;
pub use timing::TickTiming;
pub use tracking::{DcmTracking, Drift};

/// Making a report failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// The config or goal is invalid.
    #[error(transparent)]
    Config(#[from] ReportConfigError),
    /// A channel cannot be read with this build's types.
    #[error(transparent)]
    Data(#[from] DataError),
}

/// How the file ended, and what it held.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingFigures {
    /// `complete`, `summary_damaged` (every message present) or `truncated` (a crash: the
    /// messages of complete chunks only; the figures cover what was read).
    pub end: &'static str,
    /// What the reader reported where it stopped, for a damaged or truncated file.
    pub end_reason: Option<String>,
    /// Complete chunks read.
    pub chunks: u64,
    /// Messages per channel.
    pub messages: BTreeMap<String, usize>,
    /// Channels the report reads that are absent.
    pub missing_channels: Vec<&'static str>,
    /// Messages skipped for a size that is not their type's.
    pub undecodable_messages: usize,
    /// Tick time from the first to the last controller status sample, s (wall time from the
    /// first to the last message without status).
    pub duration_s: f64,
    /// `ticks` (controller status sequence) or `wall` (no status recorded).
    pub clock: &'static str,
}

/// The report of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The file.
    pub recording: RecordingFigures,
    /// Distance and speed while walking; `None` when the controller never walked.
    pub motion: Option<Motion>,
    /// Touchdowns and their timing; `None` without controller status.
    pub steps: Option<Steps>,
    /// DCM reference minus estimate; `None` without balancing ticks.
    pub dcm_tracking: Option<DcmTracking>,
    /// The estimate against ground truth; `None` on a robot (no ground truth) or without
    /// estimates paired with it.
    pub drift: Option<Drift>,
    /// Tick compute and period, overruns and QP failures; `None` without controller status.
    pub tick: Option<TickTiming>,
    /// The supervisor's last health; `None` without supervisor health.
    pub health: Option<Health>,
    /// Whether the robot fell; `None` without ground truth, estimate or status.
    pub fall: Option<Fall>,
    /// Number of footstep plans recorded.
    pub plans: usize,
    /// Messages on `controller/joint_command`.
    pub joint_commands: usize,
    /// The run against its goal, when a goal was given.
    pub outcome: Option<Outcome>,
}

impl RunReport {
    /// The report of `rec` with `config`, judged against `goal` when given.
    pub fn from_recording(rec: &Recording, config: &ReportConfig, goal: Option<&RunGoal>) -> Result<Self, ReportError> {
        let data = RunData::from_recording(rec)?;
        Self::from_data(rec, &data, config, goal)
    }

    /// The report of `data` (read from `rec`).
    pub fn from_data(rec: &Recording, data: &RunData, config: &ReportConfig, goal: Option<&RunGoal>) -> Result<Self, ReportError> {
        config.validate()?;
        if let Some(g) = goal {
            g.validate()?;
        }
        let motion = motion::motion(data, config);
        let fall = health::fall(data, config);
        let health = health::health(data, config);
        let outcome = goal.map(|g| outcome::outcome(data, g, fall.as_ref(), health.as_ref()));
        Ok(Self {
            recording: recording_figures(rec, data),
            motion,
            steps: steps::steps(data, config),
            dcm_tracking: tracking::dcm(data),
            drift: tracking::drift(data, config),
            tick: timing::timing(data),
            health,
            fall,
            plans: data.plans.len(),
            joint_commands: data.joint_commands,
            outcome,
        })
    }
}

fn recording_figures(rec: &Recording, data: &RunData) -> RecordingFigures {
    let (end, end_reason) = match &rec.end {
        RecordingEnd::Complete => ("complete", None),
        RecordingEnd::SummaryDamaged { reason } => ("summary_damaged", Some(reason.clone())),
        RecordingEnd::Truncated { reason } => ("truncated", Some(reason.clone())),
    };
    let duration_s = match (data.status.first(), data.status.last()) {
        (Some(a), Some(b)) => b.t_s - a.t_s,
        _ => {
            let stamps = || rec.channels.values().flat_map(|c| c.messages.iter().map(|m| m.log_time_ns));
            match (stamps().min(), stamps().max()) {
                (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
                _ => 0.0,
            }
        }
    };
    RecordingFigures {
        end,
        end_reason,
        chunks: rec.chunks,
        messages: rec.counts(),
        missing_channels: data.missing.clone(),
        undecodable_messages: data.undecodable,
        duration_s,
        clock: if data.clock.is_ticks() { "ticks" } else { "wall" },
    }
}
