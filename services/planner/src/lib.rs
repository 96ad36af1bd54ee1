//! # cairn-planner: the footstep planners of the paper's section 4
//!
//! Pure library code:
//! - [`xgait`]: the gait cycle's timing (eqs 1-2) and the stance rectangle;
//! - [`trot_timing`]: a trot's cycle and swing for its speed;
//! - [`stream`]: the streaming X-Gait planner, timed steps from a velocity command;
//! - [`regions`]: the planar regions as the planners query them (vertical projection,
//!   `doProjection`, with an inward shift from the edges; the terrain height field);
//! - [`regions_file`]: planar regions saved to and loaded from JSON, for planning offline;
//! - [`terrain`]: synthetic planar regions (box and ramp tops) for tests and benchmarks.
#![warn(missing_docs)]

pub mod regions;
pub mod regions_file;
pub mod stream;
pub mod terrain;
pub mod trot_timing;
pub mod xgait;
