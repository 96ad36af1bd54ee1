//! Whole-stage tests on synthetic regions: jittered grids of LIDAR-like points (seeded) filling
//! squares, an L, a square with a hole, a ring, a U and random unions of rectangles.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

/// Test spacing, m: coarser than the 2 cm of a LIDAR region to keep the debug-build suite fast;
/// still a quarter of the 0.1 m edge length.
const SPACING_M: f64 = 0.025;

/// Points on a grid over `[lo, hi]`, each jittered by up to 30 % of the spacing, a tenth of
/// them dropped (uneven density), kept where `inside` holds.
fn scan(lo: P2, hi: P2, seed: u64, inside: impl Fn(P2) -> bool) -> Vec<P2> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nx = ((hi[0] - lo[0]) / SPACING_M).round() as usize;
    let ny = ((hi[1] - lo[1]) / SPACING_M).round() as usize;
    let mut pts = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            let jx = rng.random_range(-0.3..0.3) * SPACING_M;
            let jy = rng.random_range(-0.3..0.3) * SPACING_M;
            let p = [lo[0] + i as f64 * SPACING_M + jx, lo[1] + j as f64 * SPACING_M + jy];
            if rng.random_range(0.0..1.0) > 0.1 && inside(p) {
                pts.push(p);
            }
        }
    }
    pts
}

fn in_rect(p: P2, lo: P2, hi: P2) -> bool {
    p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1]
}

/// Grid samples at `step` over `[lo, hi]` where `keep` holds.
fn samples(lo: P2, hi: P2, step: f64, keep: impl Fn(P2) -> bool) -> Vec<P2> {
    let mut v = Vec::new();
    let mut x = lo[0] + 0.5 * step;
    while x < hi[0] {
        let mut y = lo[1] + 0.5 * step;
        while y < hi[1] {
            if keep([x, y]) {
                v.push([x, y]);
            }
            y += step;
        }
        x += step;
    }
    v
}

fn covered(p: P2, polygons: &[Vec<P2>]) -> bool {
    polygons.iter().any(|poly| point_in_ring(p, poly))
}

/// Fraction of `region`'s samples covered by the polygons.
fn coverage(polygons: &[Vec<P2>], lo: P2, hi: P2, region: impl Fn(P2) -> bool) -> f64 {
    let s = samples(lo, hi, 0.02, region);
    s.iter().filter(|&&p| covered(p, polygons)).count() as f64 / s.len() as f64
}

/// Area of `poly` outside `region`, m^2, by 5 mm samples.
fn area_outside(poly: &[P2], region: impl Fn(P2) -> bool) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in poly {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let step = 0.005;
    samples(lo, hi, step, |p| point_in_ring(p, poly) && !region(p)).len() as f64 * step * step
}

/// Nearest-point queries within `radius` on a bucket grid.
struct Near {
    cell: f64,
    buckets: std::collections::HashMap<(i64, i64), Vec<P2>>,
}

impl Near {
    fn new(points: &[P2], cell: f64) -> Self {
        let mut buckets: std::collections::HashMap<(i64, i64), Vec<P2>> = std::collections::HashMap::new();
        for &p in points {
            buckets.entry(((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)).or_default().push(p);
        }
        Self { cell, buckets }
    }

    /// Whether a point lies within `self.cell` of `q`.
    fn any_within(&self, q: P2) -> bool {
        let (cx, cy) = ((q[0] / self.cell).floor() as i64, (q[1] / self.cell).floor() as i64);
        (-1..=1)
            .any(|dx| (-1..=1).any(|dy| self.buckets.get(&(cx + dx, cy + dy)).is_some_and(|b| b.iter().any(|&p| geometry::dist(p, q) < self.cell))))
    }
}

/// The invariants every result keeps: hull CCW within its limit; polygons convex, CCW, within
/// the limits, and inside the points' alpha shape (every sample of a polygon closer than the
/// edge length to an input point).
fn check_invariants(points: &[P2], r: &Polygonised, c: &PolygonConfig) {
    assert!(r.hull.len() >= 3 && r.hull.len() <= c.max_hull_vertices);
    assert!(signed_area(&r.hull) > 0.0);
    assert!(r.polygons.len() <= c.max_polygons);
    let near = Near::new(points, c.edge_length_m);
    for poly in &r.polygons {
        let n = poly.len();
        assert!((3..=c.max_polygon_vertices).contains(&n), "{n} vertices");
        assert!((0..n).all(|i| geometry::orient(poly[i], poly[(i + 1) % n], poly[(i + 2) % n]) > 0.0), "not convex CCW: {poly:?}");
        assert!(signed_area(poly) >= c.min_polygon_area_m2);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in poly {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for q in samples(lo, hi, 0.02, |q| point_in_ring(q, poly)) {
            assert!(near.any_within(q), "{q:?} of {poly:?} is farther than {} m from every point", c.edge_length_m);
        }
    }
}

#[test]
fn a_filled_square_is_one_convex_polygon() {
    let (lo, hi) = ([0.0, 0.0], [1.5, 1.5]);
    let pts = scan(lo, hi, 1, |p| in_rect(p, lo, hi));
    let c = PolygonConfig::default();
    let r = polygonise(&pts, &c).unwrap();
    let truth = 2.25;
    assert!((signed_area(&r.hull) - truth).abs() < 0.03 * truth, "hull area {}", signed_area(&r.hull));
    assert_eq!(r.polygons.len(), 1, "{:?}", r.polygons);
    assert!(signed_area(&r.polygons[0]) >= 0.95 * truth, "polygon area {}", signed_area(&r.polygons[0]));
    assert!(r.holes.is_empty());
    check_invariants(&pts, &r, &c);
}

#[test]
fn an_l_is_cut_into_convex_pieces_inside_it() {
    let l = |p: P2| in_rect(p, [0.0, 0.0], [1.6, 0.6]) || in_rect(p, [0.0, 0.0], [0.6, 1.6]);
    let c = PolygonConfig::default();
    for seed in 0..4 {
        let pts = scan([0.0, 0.0], [1.6, 1.6], seed, l);
        let r = polygonise(&pts, &c).unwrap();
        assert!(r.polygons.len() >= 2, "{}", r.polygons.len());
        for poly in &r.polygons {
            // 25 cm^2: the alpha shape itself fills the L's concave corner with triangles of
            // edges up to 0.1 m (over seeds 0-59: median 13 cm^2, at most 23).
            let out = area_outside(poly, l);
            assert!(out < 25e-4, "seed {seed}: {out} m^2 outside the L: {poly:?}");
        }
        let cov = coverage(&r.polygons, [0.0, 0.0], [1.6, 1.6], l);
        assert!(cov >= 0.90, "seed {seed}: coverage {cov}");
        check_invariants(&pts, &r, &c);
    }
}

#[test]
fn a_hole_is_respected() {
    let hole = |p: P2| in_rect(p, [0.8, 0.8], [1.2, 1.2]);
    let pts = scan([0.0, 0.0], [2.0, 2.0], 3, |p| !hole(p));
    let c = PolygonConfig::default();
    let r = polygonise(&pts, &c).unwrap();
    assert_eq!(r.holes.len(), 1);
    assert!(signed_area(&r.holes[0]) < -0.1);
    // The hole's interior, half an edge length in from its edge: the alpha shape rounds each
    // of the hole's corners by triangles with legs up to the edge length (their chord lies
    // up to half of it inside the corner).
    let inner = samples([0.85, 0.85], [1.15, 1.15], 0.01, |_| true);
    let hit: Vec<&P2> = inner.iter().filter(|&&p| covered(p, &r.polygons)).collect();
    assert!(hit.is_empty(), "{} samples of the hole covered, first {:?}", hit.len(), hit.first());
    let cov = coverage(&r.polygons, [0.0, 0.0], [2.0, 2.0], |p| !hole(p));
    assert!(cov >= 0.85, "coverage {cov}");
    check_invariants(&pts, &r, &c);
}

#[test]
fn a_ring_and_a_u_keep_the_invariants() {
    let ring = |p: P2| (0.5..=0.9).contains(&(p[0] - 1.0).hypot(p[1] - 1.0));
    let pts = scan([0.0, 0.0], [2.0, 2.0], 4, ring);
    let c = PolygonConfig::default();
    let r = polygonise(&pts, &c).unwrap();
    assert_eq!(r.holes.len(), 1);
    assert!(!covered([1.0, 1.0], &r.polygons));
    assert!(coverage(&r.polygons, [0.0, 0.0], [2.0, 2.0], ring) >= 0.6);
    check_invariants(&pts, &r, &c);

    let u = |p: P2| in_rect(p, [0.0, 0.0], [1.5, 0.4]) || in_rect(p, [0.0, 0.0], [0.4, 1.5]) || in_rect(p, [1.1, 0.0], [1.5, 1.5]);
    let pts = scan([0.0, 0.0], [1.5, 1.5], 5, u);
    let r = polygonise(&pts, &c).unwrap();
    assert!(r.polygons.len() >= 3, "{}", r.polygons.len());
    assert!(!covered([0.75, 1.0], &r.polygons));
    assert!(coverage(&r.polygons, [0.0, 0.0], [1.5, 1.5], u) >= 0.85);
    check_invariants(&pts, &r, &c);
}

#[test]
fn the_largest_cluster_is_the_hull() {
    let big = |p: P2| in_rect(p, [0.0, 0.0], [1.0, 1.0]);
    let small = |p: P2| in_rect(p, [1.3, 0.0], [1.8, 0.5]);
    let pts = scan([0.0, 0.0], [1.8, 1.0], 6, |p| big(p) || small(p));
    let r = polygonise(&pts, &PolygonConfig::default()).unwrap();
    assert!(r.hull.iter().all(|p| p[0] < 1.05), "{:?}", r.hull);
    assert!((r.area_m2 - 1.0).abs() < 0.05, "{}", r.area_m2);
    let h = concave_hull(&pts, 0.1).unwrap();
    assert_eq!(h.components, 2);
}

#[test]
fn degenerate_input_gives_the_specific_error() {
    use ConcaveHullError as E;
    let c = PolygonConfig::default();
    let hull_err = |pts: &[P2]| match polygonise(pts, &c) {
        Err(PolygoniseError::Hull(e)) => e,
        other => panic!("{other:?}"),
    };
    assert_eq!(hull_err(&[]), E::TooFewPoints { count: 0 });
    assert_eq!(hull_err(&[[0.0, 0.0], [0.01, 0.0]]), E::TooFewPoints { count: 2 });
    let line: Vec<P2> = (0..50).map(|i| [0.02 * i as f64, 0.5]).collect();
    assert_eq!(hull_err(&line), E::Collinear);
    assert_eq!(hull_err(&[[0.0, 0.0], [0.01, f64::NAN], [0.0, 0.01]]), E::NonFinite { index: 1 });
    assert_eq!(hull_err(&[[0.3, 0.3]; 20]), E::AllCoincident);
    // Duplicates of a valid region are merged, not refused.
    let mut pts = scan([0.0, 0.0], [0.5, 0.5], 7, |_| true);
    pts.extend(pts.clone());
    assert!(polygonise(&pts, &c).is_ok());
    let bad = PolygonConfig { edge_length_m: 0.0, ..c };
    assert_eq!(polygonise(&pts, &bad), Err(PolygoniseError::Config(PolygonConfigError::NotPositive("edge_length_m"))));
    // A sliver one point row thick: triangles exist but the hull simplifies to a line.
    let sliver: Vec<P2> = (0..50).map(|i| [0.02 * i as f64, if i % 2 == 0 { 0.0 } else { 0.001 }]).collect();
    assert_eq!(polygonise(&sliver, &c), Err(PolygoniseError::DegenerateHull));
}

#[test]
fn only_holes_wider_than_the_depth_are_respected() {
    // A 0.3 m square gap: respected at the default 0.1 m depth, filled at 0.4 m.
    let hole = |p: P2| in_rect(p, [0.6, 0.6], [0.9, 0.9]);
    let pts = scan([0.0, 0.0], [1.5, 1.5], 8, |p| !hole(p));
    let c = PolygonConfig::default();
    let r = polygonise(&pts, &c).unwrap();
    assert_eq!(r.holes.len(), 1);
    assert!(!covered([0.75, 0.75], &r.polygons));
    let wide = PolygonConfig { concavity_depth_m: 0.4, ..c };
    let r = polygonise(&pts, &wide).unwrap();
    assert!(r.holes.is_empty());
    assert!(covered([0.75, 0.75], &r.polygons));
    assert!((min_width(&[[0.0, 0.0], [0.0, 0.3], [0.4, 0.3], [0.4, 0.0]]) - 0.3).abs() < 1e-12);
}

mod property {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 16, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn unions_of_rectangles_keep_the_invariants(
            rects in prop::collection::vec((0.0..1.2f64, 0.0..1.2f64, 0.3..1.0f64, 0.3..1.0f64), 1..4),
            seed in 0u64..1000,
        ) {
            let inside = |p: P2| rects.iter().any(|&(x, y, w, h)| in_rect(p, [x, y], [x + w, y + h]));
            let pts = scan([0.0, 0.0], [2.2, 2.2], seed, inside);
            let c = PolygonConfig::default();
            let r = polygonise(&pts, &c).unwrap();
            check_invariants(&pts, &r, &c);
            prop_assert!(!r.polygons.is_empty());
        }

        /// Arbitrary point sets (clusters, lines, duplicates, any scale): a result or an error,
        /// never a panic, and a result keeps the invariants.
        #[test]
        fn any_points_give_a_result_or_an_error(
            pts in prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 0..400),
            scale in prop::sample::select(vec![1e-6, 0.01, 0.3, 1.0, 100.0]),
            dup in 0usize..50,
        ) {
            let mut pts: Vec<P2> = pts.into_iter().map(|(x, y)| [x * scale, y * scale]).collect();
            let extra: Vec<P2> = pts.iter().take(dup).copied().collect();
            pts.extend(extra);
            let c = PolygonConfig::default();
            if let Ok(r) = polygonise(&pts, &c) {
                prop_assert!(r.hull.len() >= 3 && r.hull.len() <= c.max_hull_vertices);
                prop_assert!(r.polygons.len() <= c.max_polygons);
                for poly in &r.polygons {
                    prop_assert!(poly.len() >= 3 && poly.len() <= c.max_polygon_vertices);
                    prop_assert!(signed_area(poly) > 0.0);
                }
            }
        }
    }
}
/// A union where the notch at the corner of two rectangles lies near the cut that made its piece
/// (found by the property test): its concavity is measured to its own pocket's bridge.
#[test]
fn a_notch_near_another_hull_side_is_still_cut() {
    let rects = [
        (0.7907589815699861, 0.31049514738771594, 0.3456048822024184, 0.4683751113516393),
        (0.5480008914473604, 0.04516743329653672, 0.3, 0.35014422259144196),
        (1.1694568037172304, 0.20709819738346086, 0.3, 0.8577412333574972),
    ];
    let inside = |p: P2| rects.iter().any(|&(x, y, w, h)| in_rect(p, [x, y], [x + w, y + h]));
    let pts = scan([0.0, 0.0], [2.2, 2.2], 894, inside);
    let c = PolygonConfig::default();
    let r = polygonise(&pts, &c).unwrap();
    check_invariants(&pts, &r, &c);
}
