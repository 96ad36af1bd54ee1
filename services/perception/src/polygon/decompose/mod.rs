//! Approximate convex decomposition (Lien and Amato 2006) of a region's simplified hull with
//! its holes, fitted to the `PlanarRegion` sample's limits.
//!
//! Holes are resolved first, as in the paper: each is bridged to the outer boundary by its
//! shortest clear segment ([`bridge`]), so that the polygon becomes one weakly simple ring in
//! which every hole vertex is a notch as deep as the hole lies inside the outer boundary; the
//! cuts ([`cut`]) then split the ring at its deepest notches until every piece's pockets are
//! shallower than the concavity depth, and each piece is given as its convex hull.
//!
//! Two departures from the paper, both for what its 0.1 m depth would let through: a hole's
//! notches, and notches within two depths of an earlier cut's end or in a pocket touching it,
//! are held to twice the simplification tolerance (the boundary's noise). Otherwise a piece's hull could reach 0.1 m
//! into a hole around its corners (the brief: no polygon covers a hole), and a concave corner
//! the alpha shape rounds into two notches, cut at one, would leave the other protruding a few
//! centimetres along a whole side of the other piece (on an L of 0.6 m arms, 100-300 cm^2
//! outside the L).
//!
//! Last the limits: each polygon loses, one at a time, the vertex whose removal loses the least
//! area until it has at most `max_polygon_vertices` (a convex polygon minus a vertex is convex
//! and inside it), pieces under `min_polygon_area_m2` are dropped, and the `max_polygons`
//! largest are kept.

mod bridge;
mod cut;

use super::config::PolygonConfig;
use super::geometry::{orient, signed_area, P2};

/// Cuts allowed per polygon per allowed output polygon: pieces beyond this many are left out
/// (a region that needs more cuts than eight per output polygon is noise, not terrain).
const CUTS_PER_POLYGON: usize = 8;

/// Deepest a strictly held notch (a hole's, or one near a cut) may lie in its pocket, in
/// simplification tolerances: a hull edge along a simplified side may pass its vertices by the
/// tolerance at each end.
const STRICT_DEPTH_PER_TOLERANCE: f64 = 2.0;

/// The convex polygons of one region.
#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    /// Convex polygons, counter-clockwise, largest first, each within the vertex limit.
    pub polygons: Vec<Vec<P2>>,
    /// Pieces dropped: under the minimum area, beyond `max_polygons`, or left uncut (no
    /// diagonal found at a deep notch, or the cut budget spent).
    pub dropped: usize,
    /// Holes that found no bridge to the boundary and so were not respected (rounding on rings
    /// that touch; zero in every case tested).
    pub unbridged_holes: usize,
}

/// The approximate convex decomposition of `outer` (counter-clockwise) with `holes` (clockwise),
/// every hole respected up to the concavity depth.
pub fn convex_decomposition(outer: &[P2], holes: &[Vec<P2>], config: &PolygonConfig) -> Decomposition {
    if outer.len() < 3 || outer.iter().flatten().any(|c| !c.is_finite()) {
        return Decomposition { polygons: Vec::new(), dropped: 0, unbridged_holes: 0 };
    }
    let (ring, unbridged_holes) = bridge::bridge_holes(outer, holes);
    let mut hole_points: Vec<P2> = holes.iter().flatten().copied().collect();
    hole_points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let limits = cut::Limits {
        depth_m: config.concavity_depth_m,
        strict_m: (STRICT_DEPTH_PER_TOLERANCE * config.simplify_tolerance_m).min(config.concavity_depth_m),
        hole_points,
    };
    let pieces = cut::decompose(ring, &limits, CUTS_PER_POLYGON * config.max_polygons);
    let mut polygons: Vec<(f64, Vec<P2>)> =
        pieces.hulls.into_iter().map(|h| reduce_vertices(h, config.max_polygon_vertices)).map(|h| (signed_area(&h), h)).collect();
    let found = polygons.len() + pieces.unresolved;
    polygons.retain(|(a, _)| *a >= config.min_polygon_area_m2 && *a > 0.0);
    polygons.sort_by(|a, b| b.0.total_cmp(&a.0));
    polygons.truncate(config.max_polygons);
    let polygons: Vec<Vec<P2>> = polygons.into_iter().map(|(_, h)| h).collect();
    Decomposition { dropped: found - polygons.len(), polygons, unbridged_holes }
}

/// A convex polygon reduced to at most `max` vertices, each time removing the vertex whose
/// triangle with its neighbours is smallest (the least area lost).
fn reduce_vertices(mut poly: Vec<P2>, max: usize) -> Vec<P2> {
    let max = max.max(3);
    while poly.len() > max {
        let n = poly.len();
        let loss = |i: usize| orient(poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]).abs();
        let Some(i) = (0..n).min_by(|&a, &b| loss(a).total_cmp(&loss(b))) else { break };
        poly.remove(i);
    }
    poly
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_reduction_keeps_a_convex_subset() {
        // A 40-gon approximating the unit circle, reduced to 16: inside it, area close.
        let circle: Vec<P2> = (0..40).map(|k| (k as f64) * std::f64::consts::TAU / 40.0).map(|t| [t.cos(), t.sin()]).collect();
        let r = reduce_vertices(circle.clone(), 16);
        assert_eq!(r.len(), 16);
        assert!(r.iter().all(|p| circle.contains(p)));
        let n = r.len();
        assert!((0..n).all(|i| orient(r[i], r[(i + 1) % n], r[(i + 2) % n]) > 0.0));
        assert!(signed_area(&r) > 0.95 * signed_area(&circle) && signed_area(&r) < signed_area(&circle));
    }

    #[test]
    fn a_hole_splits_a_square_and_stays_uncovered() {
        let outer = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        let hole = vec![[0.8, 0.8], [0.8, 1.2], [1.2, 1.2], [1.2, 0.8]];
        let d = convex_decomposition(&outer, &[hole], &PolygonConfig::default());
        assert!(d.polygons.len() >= 2);
        assert_eq!(d.unbridged_holes, 0);
        let total: f64 = d.polygons.iter().map(|p| signed_area(p)).sum();
        assert!(total > 0.9 * 3.84, "{total}");
        for p in &d.polygons {
            assert!(!super::super::geometry::point_in_ring([1.0, 1.0], p));
            assert!(!super::super::geometry::point_in_ring([0.85, 1.15], p));
        }
    }

    #[test]
    fn limits_drop_small_and_surplus_pieces() {
        // A comb of 6 teeth, 0.3 m deep, each 0.1 m wide: with room for 3 polygons, 3+ dropped.
        let mut outer = vec![[0.0, 0.0], [1.3, 0.0], [1.3, 0.4]];
        for k in (0..6).rev() {
            let x = 0.1 + k as f64 * 0.2;
            outer.extend([[x + 0.1, 0.4], [x + 0.1, 0.7], [x, 0.7], [x, 0.4]]);
        }
        outer.push([0.0, 0.4]);
        let config = PolygonConfig { max_polygons: 3, ..PolygonConfig::default() };
        let d = convex_decomposition(&outer, &[], &config);
        assert_eq!(d.polygons.len(), 3);
        assert!(d.dropped >= 3, "{}", d.dropped);
        let areas: Vec<f64> = d.polygons.iter().map(|p| signed_area(p)).collect();
        assert!(areas.windows(2).all(|w| w[0] >= w[1]));
    }
}
