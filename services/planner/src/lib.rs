//! # cairn-planner: the footstep planners of the paper's section 4
//!
//! Pure library code:
//! - [`xgait`]: the gait cycle's timing (eqs 1-2) and the stance rectangle;
//! - [`trot_timing`]: a trot's cycle and swing for its speed;
//! - [`stream`]: the streaming X-Gait planner, timed steps from a velocity command;
//! - [`regions`]: the planar regions as the planners query them (vertical projection,
//!   `doProjection`, with an inward shift from the edges; the terrain height field);
//! - [`height_map`]: perception's foothold height map as the planners query it, and the
//!   streaming planner's step surface on it;
//! - [`terrain_model`]: what the planners ask of a terrain model, implemented by both;
//! - [`regions_file`]: planar regions saved to and loaded from JSON, for planning offline;
//! - [`astar`]: the A* footstep planner of section 4.2 (Algorithm 1) over either terrain model;
//! - [`follow`]: an A* plan timed, windowed and replanned while the robot walks it;
//! - [`ihmc_regions`]: a loader for IHMC's recorded planar-region scenes;
//! - [`terrain`]: synthetic planar regions (box and ramp tops) for tests and benchmarks.
//!
//! The process in `main.rs`, [`run`] (streaming) and [`run_astar`] only connect a planner to
//! the channels and the clock ([`process`]: what the two share);
//! [`config`] reads its TOML.
#![warn(missing_docs)]

pub mod astar;
pub mod config;
pub mod follow;
pub mod height_map;
pub mod ihmc_regions;
pub mod process;
pub mod regions;
pub mod regions_file;
pub mod run;
pub mod run_astar;
pub mod stream;
pub mod terrain;
pub mod terrain_model;
pub mod trot_timing;
pub mod xgait;
