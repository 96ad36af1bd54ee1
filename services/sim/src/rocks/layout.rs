//! Where a field's rocks go: each rock's footprint (the x-y convex hull of its points), and the
//! separation of two footprints, which the dart throwing of [`super::RockField::rocks`] keeps
//! at least `min_gap_m`.

use nalgebra::{Vector2, Vector3};

/// The x-y convex hull of `points`, counter-clockwise (Andrew's monotone chain); collinear
/// points dropped. Empty for no points.
pub(super) fn footprint(points: &[Vector3<f64>]) -> Vec<Vector2<f64>> {
    let mut p: Vec<Vector2<f64>> = points.iter().map(|v| v.xy()).collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a - o).perp(&(b - o));
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for q in iter {
            while hull.len() >= start + 2 && turn(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(*q);
        }
        // The last point of each chain starts the other.
        hull.pop();
    }
    hull
}

/// The largest gap between `a` and `b` (convex, counter-clockwise) along the outward normals
/// of their edges: a lower bound on their distance, negative when they overlap.
pub(super) fn separation_m(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> f64 {
    let along = |poly: &[Vector2<f64>], other: &[Vector2<f64>]| {
        (0..poly.len())
            .filter_map(|i| {
                let e = poly[(i + 1) % poly.len()] - poly[i];
                // Outward for a counter-clockwise polygon: the edge turned clockwise.
                let n = Vector2::new(e.y, -e.x).try_normalize(1e-12)?;
                let own = poly.iter().map(|p| n.dot(p)).fold(f64::NEG_INFINITY, f64::max);
                let theirs = other.iter().map(|p| n.dot(p)).fold(f64::INFINITY, f64::min);
                Some(theirs - own)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    along(a, b).max(along(b, a))
}

/// Whether `p` lies inside convex counter-clockwise `poly` (or on its edge).
#[cfg(test)]
pub(super) fn contains(poly: &[Vector2<f64>], p: Vector2<f64>) -> bool {
    (0..poly.len()).all(|i| (poly[(i + 1) % poly.len()] - poly[i]).perp(&(p - poly[i])) >= 0.0)
}
