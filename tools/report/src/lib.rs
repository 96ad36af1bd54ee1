//! # cairn-report: what a run did, from its MCAP recording
//!
//! [`RunReport`] turns a recording into the figures a reviewer of a walk asks for (distance and
//! speed, steps and their timing, DCM tracking, estimator drift, tick timing, health, falls) and,
//! given a [`RunGoal`], an [`Outcome`]. It serialises to JSON (`report.json`) and displays as an
//! aligned table. [`write_plots`] draws the LLAMA paper's kinds of figures as PNGs: the top view
//! of footholds and DCM (paper Figures 14, 15, 19), the gait timing (Figures 16, 18) and DCM, CoM
//! and base height against time (Figure 20).
//!
//! Reading: [`read`] reads a file without the per-sample JSON the recorder's reader can add;
//! [`RunData`] takes the typed series out once; a truncated recording is read as far as its
//! complete chunks go and the report says so. Absent channels give absent figures (`None`),
//! never a panic. Times are on the tick clock ([`clock`]): controller ticks, which are simulated
//! time in lockstep and wall time on the robot. See README.md for each figure's clock and frame.
//!
//! Modules: [`config`] (thresholds, goal), [`clock`], [`data`] (typed series), [`gait`]
//! (touchdowns, stances), [`report`] (figures, outcome, table), [`plot`] (PNGs); `stats` holds
//! the percentiles. Dependencies run one way: `plot` and `report` use `gait`, `data`, `clock`.
#![warn(missing_docs)]

pub mod clock;
pub mod config;
pub mod data;
pub mod gait;
pub mod plot;
pub mod report;
mod stats;

use std::path::Path;

pub use cairn_recorder::{Recording, RecordingReadError};
pub use config::{ReportConfig, ReportConfigError, RunGoal};
pub use data::{DataError, RunData};
pub use plot::{write_plots, PlotError};
pub use report::{FailureReason, Outcome, ReportError, RunReport};
pub use stats::Spread;

/// Reads the recording at `path` for a report: raw samples, no JSON decoding (which would cost
/// about a kilobyte per sample).
pub fn read(path: &Path) -> Result<Recording, RecordingReadError> {
    cairn_recorder::read_recording_with(path, cairn_recorder::ReadOptions { decode: false })
}
