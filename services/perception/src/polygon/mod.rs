//! Polygonisation, the last stage of the REA pipeline (paper section 3, Figure 5 step 5): the
//! points of one segmented planar region, in the region's plane frame, become its concave hull
//! and a few convex polygons sized for the `PlanarRegion` sample.
//!
//! What it does now, as IHMC's REA: the concave hull is the alpha shape of the points
//! ([`concave_hull`]: Delaunay triangles with every edge under `edge_length_m`, the largest
//! connected component, its boundary with holes); the outer boundary is simplified by
//! Douglas-Peucker, farthest deviation first, to at most `max_hull_vertices` ([`simplify()`]);
//! holes at least `concavity_depth_m` wide are simplified too and respected, narrower ones (a
//! gap in the scan a foot cannot fall into) are left to be covered; Lien and Amato's approximate convex
//! decomposition ([`convex_decomposition`]) then cuts the hull into convex polygons with
//! pockets under `concavity_depth_m`, fitted to the sample's limits. [`polygonise`] runs the
//! stages. The module owns only 2D geometry: projecting a region into its plane and filling the
//! sample belong to the pipeline.

mod config;
mod decompose;
mod geometry;
mod hull;
mod simplify;
#[cfg(test)]
mod tests;

pub use config::{PolygonConfig, PolygonConfigError};
pub use decompose::{convex_decomposition, Decomposition};
pub use geometry::{convex_hull, point_in_ring, signed_area};
pub use hull::{concave_hull, ConcaveHull, ConcaveHullError};
pub use simplify::simplify;

use geometry::{cross, P2};

/// One region polygonised.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygonised {
    /// Simplified concave hull, counter-clockwise, at most `max_hull_vertices` vertices, m.
    pub hull: Vec<[f64; 2]>,
    /// The holes respected by the decomposition, simplified, clockwise, m.
    pub holes: Vec<Vec<[f64; 2]>>,
    /// Convex polygons, counter-clockwise, largest first, within the limits, m.
    pub polygons: Vec<Vec<[f64; 2]>>,
    /// Convex pieces dropped (under the minimum area, beyond `max_polygons`, or left uncut).
    pub dropped_polygons: usize,
    /// Area of the alpha shape's kept component (outer boundary minus every hole), m^2.
    pub area_m2: f64,
}

/// Why a region could not be polygonised.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PolygoniseError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] PolygonConfigError),
    /// No concave hull: too few, non-finite, coincident, collinear or too sparse points.
    #[error(transparent)]
    Hull(#[from] ConcaveHullError),
    /// The simplified hull has fewer than 3 vertices: the region is a sliver thinner than the
    /// simplification tolerance.
    #[error("the simplified hull has fewer than 3 vertices (a sliver)")]
    DegenerateHull,
}

/// Concave hull and approximate convex decomposition of one region's points (plane frame, m).
pub fn polygonise(points_region_m: &[[f64; 2]], config: &PolygonConfig) -> Result<Polygonised, PolygoniseError> {
    config.validate()?;
    let alpha = concave_hull(points_region_m, config.edge_length_m)?;
    let hull = simplify(&alpha.outer, config.simplify_tolerance_m, config.max_hull_vertices);
    if hull.len() < 3 || signed_area(&hull) <= 0.0 {
        return Err(PolygoniseError::DegenerateHull);
    }
    let holes: Vec<Vec<P2>> = alpha
        .holes
        .iter()
        .filter(|h| min_width(h) >= config.concavity_depth_m)
        .map(|h| simplify(h, config.simplify_tolerance_m, config.max_hull_vertices))
        .filter(|h| h.len() >= 3 && signed_area(h) < 0.0)
        .collect();
    let d = convex_decomposition(&hull, &holes, config);
    Ok(Polygonised { hull, holes, polygons: d.polygons, dropped_polygons: d.dropped, area_m2: alpha.area_m2 })
}

/// Smallest width of a ring's convex hull (rotating calipers over its edges), m: how wide a
/// hole is across its narrowest direction.
fn min_width(ring: &[P2]) -> f64 {
    let h = convex_hull(ring);
    let n = h.len();
    if n < 3 {
        return 0.0;
    }
    (0..n)
        .map(|k| {
            let (a, b) = (h[k], h[(k + 1) % n]);
            let len = geometry::dist(a, b).max(f64::MIN_POSITIVE);
            h.iter().map(|&p| cross(geometry::sub(b, a), geometry::sub(p, a)) / len).fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}
