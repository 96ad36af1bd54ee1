//! # cairn-perception: the environment model of the paper's section 3
//!
//! LIDAR sweeps become planar regions (the REA pipeline of Figures 4-5: filter, integrate,
//! normals, segmentation, polygonisation) and a foothold height map.
//!
//! - [`polygon`]: polygonisation, one region's points to its concave hull and convex polygons.
#![warn(missing_docs)]

pub mod polygon;
