//! The planar geometry the polygonisation stages share: orientation, areas, the convex hull,
//! segment tests and the local-interior test of a polygon vertex. Polygons are rings of
//! `[x, y]` in metres without a repeated closing vertex.

/// A point of the region's plane frame, m.
pub type P2 = [f64; 2];

/// Lengths below this (m) count as zero in the orientation tests: far below the 2 cm point
/// spacing, far above the rounding of coordinates of metres.
pub(crate) const EPS_M: f64 = 1e-9;

pub(crate) fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

pub(crate) fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub(crate) fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

pub(crate) fn dist(a: P2, b: P2) -> f64 {
    let d = sub(a, b);
    d[0].hypot(d[1])
}

/// Twice the signed area of triangle `a b c`: positive when counter-clockwise.
pub(crate) fn orient(a: P2, b: P2, c: P2) -> f64 {
    cross(sub(b, a), sub(c, a))
}

/// Signed area of a ring, m^2: positive when counter-clockwise.
pub fn signed_area(ring: &[P2]) -> f64 {
    let n = ring.len();
    if n < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..n {
        s += cross(ring[i], ring[(i + 1) % n]);
    }
    0.5 * s
}

/// The convex hull, counter-clockwise, without collinear vertices (Andrew's monotone chain).
/// Fewer than 3 vertices when the points are collinear or fewer than 3.
pub fn convex_hull(points: &[P2]) -> Vec<P2> {
    let mut pts: Vec<P2> = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<P2> = Vec::with_capacity(pts.len() + 1);
    chain(&mut hull, pts.iter().copied());
    chain(&mut hull, pts.iter().rev().copied());
    hull
}

/// One monotone chain of Andrew's hull, appended to `hull` without its last point (the next
/// chain starts there).
fn chain(hull: &mut Vec<P2>, points: impl Iterator<Item = P2>) {
    let start = hull.len();
    for p in points {
        while hull.len() >= start + 2 && orient(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
}

/// Distance from `p` to segment `a b`, m.
pub(crate) fn dist_to_segment(p: P2, a: P2, b: P2) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 { (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1]])
}

/// Whether closed segments `a b` and `c d` share a point (touching counts).
pub(crate) fn segments_intersect(a: P2, b: P2, c: P2, d: P2) -> bool {
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    let eps = EPS_M * EPS_M;
    if ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps)) {
        return true;
    }
    (d1.abs() <= eps && on_segment(a, c, d))
        || (d2.abs() <= eps && on_segment(b, c, d))
        || (d3.abs() <= eps && on_segment(c, a, b))
        || (d4.abs() <= eps && on_segment(d, a, b))
}

/// Whether `p` (known collinear with `a b`) lies within the segment's bounding box.
fn on_segment(p: P2, a: P2, b: P2) -> bool {
    p[0] >= a[0].min(b[0]) - EPS_M && p[0] <= a[0].max(b[0]) + EPS_M && p[1] >= a[1].min(b[1]) - EPS_M && p[1] <= a[1].max(b[1]) + EPS_M
}

/// Whether direction `d` leaves vertex `v` (neighbours `prev`, `next`, the region on the left
/// of `prev -> v -> next`) strictly into the region: the test that a diagonal starts inside.
pub(crate) fn locally_inside(prev: P2, v: P2, next: P2, d: P2) -> bool {
    let e_next = sub(next, v);
    let e_prev = sub(prev, v);
    if cross(e_next, e_prev) >= 0.0 {
        // Convex (or straight) corner: the interior is the cone from `e_next` CCW to `e_prev`.
        cross(e_next, d) > 0.0 && cross(d, e_prev) > 0.0
    } else {
        // Reflex corner: the exterior is the convex cone from `e_prev` CCW to `e_next`.
        !(cross(e_prev, d) >= 0.0 && cross(d, e_next) >= 0.0)
    }
}

/// Whether vertex `v` of a counter-clockwise ring is reflex (turns right by more than
/// rounding).
pub(crate) fn is_reflex(prev: P2, v: P2, next: P2) -> bool {
    orient(prev, v, next) < -EPS_M * EPS_M
}

/// Whether `p` lies inside the ring (even-odd rule; the boundary counts either way).
pub fn point_in_ring(p: P2, ring: &[P2]) -> bool {
    let n = ring.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (ring[i], ring[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_and_edge_points() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [1.0, 1.0]];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4);
        assert!((signed_area(&h) - 1.0).abs() < 1e-12);
        assert!(convex_hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).len() < 3);
    }

    #[test]
    fn segment_and_cone_tests() {
        assert!(segments_intersect([0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]));
        assert!(segments_intersect([0.0, 0.0], [1.0, 0.0], [0.5, 0.0], [0.5, 1.0]));
        assert!(!segments_intersect([0.0, 0.0], [1.0, 0.0], [0.0, 0.1], [1.0, 0.1]));
        // Convex corner at the origin of a CCW square: interior is the first quadrant.
        assert!(locally_inside([0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]));
        assert!(!locally_inside([0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [-1.0, 1.0]));
        // Reflex corner (the L's notch): everything but the third quadrant is inside.
        assert!(locally_inside([2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [-1.0, -1.0]));
        assert!(!locally_inside([2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [1.0, 1.0]));
        assert!(is_reflex([2.0, 1.0], [1.0, 1.0], [1.0, 2.0]));
        assert!(point_in_ring([0.5, 0.5], &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]));
        assert!(!point_in_ring([1.5, 0.5], &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]));
    }
}
