//! The concave hull: the alpha complex of the region's points (Delaunay triangles whose three
//! edges are all shorter than `edge_length_m`, as REA's alpha shape), its largest connected
//! component by area, and that component's boundary loops (the outer one counter-clockwise,
//! the holes clockwise). Duplicate points are merged by the triangulation.

use spade::handles::{FixedFaceHandle, InnerTag};
use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::geometry::{signed_area, P2};

/// Largest coordinate accepted, m: a region's plane frame spans metres, and the bound keeps
/// every product of the orientation tests finite.
const MAX_COORD_M: f64 = 1.0e6;

/// The boundary of a region's alpha shape.
#[derive(Debug, Clone, PartialEq)]
pub struct ConcaveHull {
    /// Outer boundary, counter-clockwise, every Delaunay vertex on it (not simplified).
    pub outer: Vec<P2>,
    /// Holes, clockwise.
    pub holes: Vec<Vec<P2>>,
    /// Area of the kept component (its triangles: outer minus holes), m^2.
    pub area_m2: f64,
    /// Components of the alpha complex; only the largest is kept.
    pub components: usize,
}

/// Why no concave hull could be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ConcaveHullError {
    /// Fewer than 3 points.
    #[error("{count} points: a region needs at least 3")]
    TooFewPoints {
        /// Points given.
        count: usize,
    },
    /// A coordinate is NaN, infinite or beyond 1e6 m.
    #[error("point {index} is not finite (or beyond 1e6 m)")]
    NonFinite {
        /// Index of the first such point.
        index: usize,
    },
    /// Every point is the same point.
    #[error("all points coincide")]
    AllCoincident,
    /// The points lie on one line: no triangle.
    #[error("the points are collinear")]
    Collinear,
    /// No Delaunay triangle has all its edges shorter than `edge_length_m`: the points are
    /// sparser than the edge length.
    #[error("no triangle with every edge under {edge_length_m} m: points too sparse")]
    TooSparse {
        /// The threshold, m.
        edge_length_m: f64,
    },
    /// The triangulation refused a point (spade's coordinate limits).
    #[error("triangulation refused a point: {0:?}")]
    Triangulation(spade::InsertionError),
}

type Dt = DelaunayTriangulation<Point2<f64>>;

/// The concave hull of `points_region_m` (alpha shape with edges under `edge_length_m`).
pub fn concave_hull(points_region_m: &[P2], edge_length_m: f64) -> Result<ConcaveHull, ConcaveHullError> {
    let dt = triangulate(points_region_m)?;
    let alpha2 = edge_length_m * edge_length_m;
    let mut kept = vec![false; dt.num_all_faces()];
    for face in dt.inner_faces() {
        kept[face.fix().index()] = face.adjacent_edges().iter().all(|e| e.length_2() < alpha2);
    }
    let (component, components, area_m2) = largest_component(&dt, &kept).ok_or(ConcaveHullError::TooSparse { edge_length_m })?;
    let loops = boundary_loops(&dt, &component);
    let mut outer: Vec<P2> = Vec::new();
    let mut holes = Vec::new();
    for ring in loops {
        if signed_area(&ring) > 0.0 {
            // A component joined through edges has one counter-clockwise loop; keep the largest
            // should rounding ever split one.
            if signed_area(&ring) > signed_area(&outer) {
                outer = ring;
            }
        } else {
            holes.push(ring);
        }
    }
    Ok(ConcaveHull { outer, holes, area_m2, components })
}

/// Checks the input and bulk-loads the Delaunay triangulation.
fn triangulate(points: &[P2]) -> Result<Dt, ConcaveHullError> {
    if points.len() < 3 {
        return Err(ConcaveHullError::TooFewPoints { count: points.len() });
    }
    if let Some(index) = points.iter().position(|p| !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORD_M)) {
        return Err(ConcaveHullError::NonFinite { index });
    }
    if points.iter().all(|p| p == &points[0]) {
        return Err(ConcaveHullError::AllCoincident);
    }
    // Spade refuses magnitudes under 2^-142 that are not zero; they are zero at this scale.
    let flush = |c: f64| if c.abs() < 1e-30 { 0.0 } else { c };
    let vertices: Vec<Point2<f64>> = points.iter().map(|p| Point2::new(flush(p[0]), flush(p[1]))).collect();
    let dt = Dt::bulk_load(vertices).map_err(ConcaveHullError::Triangulation)?;
    if dt.num_inner_faces() == 0 {
        return Err(ConcaveHullError::Collinear);
    }
    Ok(dt)
}

/// The kept triangles' components (joined through shared edges): a mask of the largest by
/// area, the number of components and the largest one's area.
fn largest_component(dt: &Dt, kept: &[bool]) -> Option<(Vec<bool>, usize, f64)> {
    let mut label = vec![usize::MAX; kept.len()];
    let mut best: Option<(usize, f64)> = None;
    let mut components = 0;
    let mut stack = Vec::new();
    for seed in dt.fixed_inner_faces() {
        if !kept[seed.index()] || label[seed.index()] != usize::MAX {
            continue;
        }
        let id = components;
        components += 1;
        let mut area = 0.0;
        label[seed.index()] = id;
        stack.push(seed);
        while let Some(fixed) = stack.pop() {
            let face = dt.face(fixed);
            area += face.area();
            for edge in face.adjacent_edges() {
                if let Some(next) = edge.rev().face().as_inner() {
                    let i = next.fix().index();
                    if kept[i] && label[i] == usize::MAX {
                        label[i] = id;
                        stack.push(next.fix());
                    }
                }
            }
        }
        if best.is_none_or(|(_, a)| area > a) {
            best = Some((id, area));
        }
    }
    let (id, area) = best?;
    Some((label.iter().map(|&l| l == id).collect(), components, area))
}

/// The boundary loops of the component `inside` (a face mask), each with the component on its
/// left. At a vertex where the component touches itself the walk turns around the fan it came
/// from, so every loop is closed and no edge is walked twice.
fn boundary_loops(dt: &Dt, inside: &[bool]) -> Vec<Vec<P2>> {
    let in_comp = |f: spade::handles::FaceHandle<'_, spade::handles::PossiblyOuterTag, Point2<f64>, (), (), ()>| {
        f.as_inner().is_some_and(|f| inside[f.fix().index()])
    };
    let mut used = vec![false; dt.num_directed_edges()];
    let mut loops = Vec::new();
    let faces: Vec<FixedFaceHandle<InnerTag>> = dt.fixed_inner_faces().filter(|f| inside[f.index()]).collect();
    for fixed in faces {
        for start in dt.face(fixed).adjacent_edges() {
            if used[start.fix().index()] || in_comp(start.rev().face()) {
                continue;
            }
            let mut ring = Vec::new();
            let mut e = start;
            // Bounded by the number of edges: a broken walk ends instead of spinning.
            for _ in 0..used.len() {
                used[e.fix().index()] = true;
                let p = e.from().position();
                ring.push([p.x, p.y]);
                let mut next = e.next();
                while in_comp(next.rev().face()) {
                    next = next.rev().next();
                }
                e = next;
                if e.fix() == start.fix() {
                    break;
                }
            }
            loops.push(ring);
        }
    }
    loops
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize, step: f64, skip: impl Fn(usize, usize) -> bool) -> Vec<P2> {
        let mut v = Vec::new();
        for i in 0..nx {
            for j in 0..ny {
                if !skip(i, j) {
                    // A tiny shear keeps the Delaunay triangulation of the grid unique.
                    v.push([i as f64 * step + j as f64 * 1e-4, j as f64 * step]);
                }
            }
        }
        v
    }

    #[test]
    fn grid_square_gives_its_outline() {
        let h = concave_hull(&grid(11, 11, 0.05, |_, _| false), 0.1).unwrap();
        assert!(signed_area(&h.outer) > 0.0);
        assert!((h.area_m2 - 0.25).abs() < 1e-3, "area {}", h.area_m2);
        assert!((signed_area(&h.outer) - h.area_m2).abs() < 1e-9);
        assert_eq!(h.outer.len(), 40);
        assert!(h.holes.is_empty());
        assert_eq!(h.components, 1);
    }

    #[test]
    fn missing_points_make_a_clockwise_hole() {
        // A 3 x 3 block of missing points opens a 0.2 m gap: wider than the 0.1 m edges.
        let h = concave_hull(&grid(21, 21, 0.05, |i, j| (9..=11).contains(&i) && (9..=11).contains(&j)), 0.1).unwrap();
        assert_eq!(h.holes.len(), 1);
        assert!(signed_area(&h.holes[0]) < 0.0);
        assert!((signed_area(&h.outer) + signed_area(&h.holes[0]) - h.area_m2).abs() < 1e-9);
    }

    #[test]
    fn degenerate_input_names_its_fault() {
        assert_eq!(concave_hull(&[], 0.1), Err(ConcaveHullError::TooFewPoints { count: 0 }));
        assert_eq!(concave_hull(&[[0.0, 0.0], [1.0, 0.0]], 0.1), Err(ConcaveHullError::TooFewPoints { count: 2 }));
        assert_eq!(concave_hull(&[[0.0, 0.0], [f64::NAN, 0.0], [1.0, 1.0]], 0.1), Err(ConcaveHullError::NonFinite { index: 1 }));
        assert_eq!(concave_hull(&[[0.0, 0.0], [1.0, 0.0], [1.0, f64::INFINITY]], 0.1), Err(ConcaveHullError::NonFinite { index: 2 }));
        assert_eq!(concave_hull(&[[0.5, 0.5]; 10], 0.1), Err(ConcaveHullError::AllCoincident));
        let line: Vec<P2> = (0..10).map(|i| [i as f64 * 0.01, i as f64 * 0.02]).collect();
        assert_eq!(concave_hull(&line, 0.1), Err(ConcaveHullError::Collinear));
        assert_eq!(concave_hull(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0.1), Err(ConcaveHullError::TooSparse { edge_length_m: 0.1 }));
    }
}
