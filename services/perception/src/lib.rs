//! # cairn-perception: the environment model of the paper's section 3
//!
//! LIDAR sweeps become planar regions (the REA pipeline of Figures 4-5) and a foothold height
//! map. Pure library code, stage by stage:
//! - [`filter`]: range, mixed-point ("flying") and self filtering of a sweep;
//! - [`cell_map`]: the 2 cm cell map sweeps are integrated into, bounded in size;
//! - [`normals`]: a consensus normal per cell;
//! - [`segment`]: region growing into planar regions, incremental;
//! - [`polygon`]: one region's points to its concave hull and convex polygons;
//! - [`height_map`]: the height grid with a foothold score per cell;
//!
//! [`io`] reads point-cloud files (PCD, PLY, XYZ) and writes PCD; [`config`] reads the TOML.
#![warn(missing_docs)]

pub mod cell_map;
pub mod config;
pub mod filter;
pub mod height_map;
pub mod io;
pub mod normals;
pub mod polygon;
pub mod segment;
