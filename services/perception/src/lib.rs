//! # cairn-perception: the environment model of the paper's section 3
//!
//! LIDAR sweeps become planar regions (the REA pipeline of Figures 4-5: filter, integrate,
//! normals, segmentation, polygonisation) and a foothold height map.
#![warn(missing_docs)]

/// Point-cloud files: PCD (ascii, binary, binary_compressed), PLY and XYZ read, PCD written.
pub mod io;
