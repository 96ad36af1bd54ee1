//! # cairn-planner: the footstep planners of the paper's section 4
//!
//! Pure library code: [`xgait`] (the gait cycle's timing, eqs 1-2, and the stance rectangle);
//! [`regions_file`] (planar regions saved to and loaded from JSON, for planning offline).
#![warn(missing_docs)]

pub mod regions_file;
pub mod xgait;
