//! # cairn-planner: the footstep planners of the paper's section 4
//!
//! Pure library code: [`xgait`] (the gait cycle's timing, eqs 1-2, and the stance rectangle),
//! [`trot_timing`] (a trot's cycle and swing for its speed) and [`stream`] (the streaming X-Gait
//! planner: timed steps from a velocity command).
#![warn(missing_docs)]

pub mod stream;
pub mod trot_timing;
pub mod xgait;
