//! # cairn-perception: the environment model of the paper's section 3
//!
//! LIDAR sweeps become planar regions (the REA pipeline of Figures 4-5) and a foothold height
//! map. Pure library code, stage by stage:
//! - [`filter`]: range, mixed-point ("flying") and self filtering of a sweep;
//! - [`localise`]: each sweep registered with the map, correcting the estimator's drift;
//! - [`cell_map`]: the 2 cm cell map sweeps are integrated into, bounded in size;
//! - [`normals`]: a consensus normal per cell;
//! - [`segment`]: region growing into planar regions, incremental;
//! - [`polygon`]: concave hulls and approximate convex decomposition of each region;
//! - [`height_map`]: the height grid with a foothold score per cell;
//! - [`pipeline`]: the stages chained, incremental from sweep to sweep;
//! - [`offline`]: a recorded cloud through the pipeline once, in chunks a sweep holds;
//! - [`stance`]: the stance the robot starts from, seeded from the estimated feet.
//!
//! The process in `main.rs` and [`run`] connect the pipeline to the channels, placing each
//! sweep with the estimator's pose at its stamp ([`pose_history`]); [`io`] reads point-cloud
//! files (PCD, PLY, XYZ) and writes PCD; [`config`] reads the TOML.
#![warn(missing_docs)]

pub mod cell_map;
pub mod config;
pub mod config_check;
pub mod filter;
pub mod height_map;
pub mod io;
pub mod localise;
pub mod normals;
pub mod offline;
pub mod pipeline;
pub mod polygon;
pub mod pose_history;
pub mod run;
pub mod segment;
pub mod stance;
