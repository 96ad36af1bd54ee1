//! Lien and Amato's approximate convex decomposition of one weakly simple counter-clockwise
//! polygon: the concavity of a notch (reflex vertex) is its distance to the bridge of its
//! pocket (the convex hull edge across the chain it lies in); while a notch is deeper than its
//! limit the piece is cut at the deepest one and both halves are decomposed, otherwise the
//! piece is given as its convex hull.
//!
//! The limit is the concavity depth, except at hole vertices and near the ends of earlier cuts
//! (close to one, or in a pocket touching one), where it is the boundary's noise ([`Limits`]).
//! The cut from notch `r` goes to the candidate that best resolves it, after the paper's
//! heuristic: candidates in the notch's resolution cone (the cone between the extensions of
//! its two edges, where a cut leaves both new angles convex) come first, and among them the one
//! with the highest `(1 + concavity / depth) / (depth + length)` (deep notches resolved
//! together, short cuts); the candidates are the polygon's vertices and the point where the
//! cone's bisector first meets the boundary. A vertex outside the cone is taken only when no
//! cut in the cone is a diagonal.

use super::super::geometry::{convex_hull, cross, dist, dist_to_segment, is_reflex, locally_inside, segments_intersect, sub, EPS_M, P2};

/// The decomposition of one polygon.
pub(crate) struct Pieces {
    /// Convex hulls of the accepted pieces, counter-clockwise.
    pub hulls: Vec<Vec<P2>>,
    /// Pieces left out: no diagonal found at any deep notch, or the cut budget spent.
    pub unresolved: usize,
}

/// Reach of a cut's end, in concavity depths, within which notches are held to the strict
/// limit: a concave corner the alpha shape (0.1 m edges) rounds off and the simplification
/// then straightens spans up to about two edge lengths.
const NEAR_CUT_PER_DEPTH: f64 = 2.0;

/// How deep a notch may be before it is cut.
pub(crate) struct Limits {
    /// Notches of the outer boundary, m: the concavity depth.
    pub depth_m: f64,
    /// Notches held strictly, m: the boundary's noise after simplification. These are the
    /// vertices of holes, so that no piece's hull reaches into a hole further than that, and
    /// the notches near the end of an earlier cut (within [`NEAR_CUT_PER_DEPTH`] depths, or in
    /// a pocket that touches the cut): a concave corner the alpha shape rounds into several
    /// notches, cut at one, leaves the others protruding from a piece along a whole side (a
    /// shallow pocket the concavity depth would accept), and is cut again until none does.
    pub strict_m: f64,
    /// Every hole vertex, sorted (`total_cmp` on x then y) for lookup.
    pub hole_points: Vec<P2>,
}

impl Limits {
    /// Whether `p` is a hole vertex or lies near a cut's end (`cut_ends`).
    fn strict_at(&self, p: P2, cut_ends: &[P2]) -> bool {
        self.hole_points.binary_search_by(|q| q[0].total_cmp(&p[0]).then(q[1].total_cmp(&p[1]))).is_ok()
            || cut_ends.iter().any(|&c| dist(c, p) < NEAR_CUT_PER_DEPTH * self.depth_m)
    }
}

/// Decomposes `polygon` with notches up to the limits tolerated, at most `max_cuts` cuts.
pub(crate) fn decompose(polygon: Vec<P2>, limits: &Limits, max_cuts: usize) -> Pieces {
    let depth_m = limits.depth_m;
    let mut out = Pieces { hulls: Vec::new(), unresolved: 0 };
    let mut stack = vec![polygon];
    let mut cuts = 0;
    let mut cut_ends: Vec<P2> = Vec::new();
    while let Some(piece) = stack.pop() {
        if piece.len() < 3 {
            continue;
        }
        let hull = convex_hull(&piece);
        if hull.len() < 3 {
            continue;
        }
        let (concavity, pocket) = concavities(&piece, &hull);
        let strict_pockets = pockets_at_cuts(&piece, &pocket, &cut_ends);
        let limit = |i: usize| {
            let strict = strict_pockets.contains(&pocket[i]) || limits.strict_at(piece[i], &cut_ends);
            if strict {
                limits.strict_m
            } else {
                limits.depth_m
            }
        };
        let notches = deep_notches(&piece, &concavity, limit);
        if notches.is_empty() {
            out.hulls.push(hull);
            continue;
        }
        // The deepest notch first; the next ones only if it has no diagonal (rounding).
        let cut = if cuts < max_cuts {
            notches.iter().find_map(|&(r, _)| best_cut(&piece, r, &concavity, depth_m)).map(|(poly, a, b)| split(&poly, a, b))
        } else {
            None
        };
        match cut {
            Some((first, second)) => {
                cuts += 1;
                cut_ends.extend([first[0], second[0]]);
                stack.push(first);
                stack.push(second);
            }
            None => out.unresolved += 1,
        }
    }
    out
}

/// The concavity of every vertex, and the pocket it lies in (named by the pocket's first hull
/// vertex; `usize::MAX` on the hull): its distance to the bridge of its pocket (the hull edge
/// spanning the chain of vertices between two hull vertices), zero on the hull (Lien and
/// Amato's straight-line concavity). The distance to the nearest hull edge would understate a
/// notch that happens to lie near another side of the hull.
fn concavities(piece: &[P2], hull: &[P2]) -> (Vec<f64>, Vec<usize>) {
    let n = piece.len();
    let mut c = vec![0.0; n];
    let mut pocket = vec![usize::MAX; n];
    let on_hull: Vec<bool> = piece.iter().map(|p| hull.contains(p)).collect();
    let Some(start) = on_hull.iter().position(|&h| h) else { return (c, pocket) };
    let mut from = start;
    for k in 1..=n {
        let i = (start + k) % n;
        if on_hull[i] {
            for m in 1..(i + n - from) % n {
                let j = (from + m) % n;
                c[j] = dist_to_segment(piece[j], piece[from], piece[i]);
                pocket[j] = from;
            }
            from = i;
        }
    }
    (c, pocket)
}

/// The pockets (by their first hull vertex) that touch a vertex of `piece` at a cut's end.
fn pockets_at_cuts(piece: &[P2], pocket: &[usize], cut_ends: &[P2]) -> Vec<usize> {
    let n = piece.len();
    let mut ids = Vec::new();
    for e in (0..n).filter(|&e| cut_ends.contains(&piece[e])) {
        if pocket[e] != usize::MAX {
            ids.push(pocket[e]);
            continue;
        }
        // A hull vertex: the pocket after it, and the one before (named by the previous hull
        // vertex).
        ids.push(e);
        if let Some(prev) = (1..n).map(|k| (e + n - k) % n).find(|&j| pocket[j] == usize::MAX) {
            ids.push(prev);
        }
    }
    ids
}

/// The reflex vertices deeper than their limit, deepest first.
fn deep_notches(piece: &[P2], concavity: &[f64], limit: impl Fn(usize) -> f64) -> Vec<(usize, f64)> {
    let n = piece.len();
    let mut v: Vec<(usize, f64)> = (0..n)
        .filter(|&i| is_reflex(piece[(i + n - 1) % n], piece[i], piece[(i + 1) % n]))
        .map(|i| (i, concavity[i]))
        .filter(|&(i, c)| c >= limit(i))
        .collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v
}

/// Whether `i j` is a diagonal of `poly`: it starts into the polygon at both ends and touches no
/// edge away from its ends (edges meeting it at a copy of an end, on a bridge, do not count).
fn is_diagonal(poly: &[P2], i: usize, j: usize) -> bool {
    let n = poly.len();
    let (a, b) = (poly[i], poly[j]);
    if i == j || (i + 1) % n == j || (j + 1) % n == i || dist(a, b) < EPS_M {
        return false;
    }
    if !locally_inside(poly[(i + n - 1) % n], a, poly[(i + 1) % n], sub(b, a))
        || !locally_inside(poly[(j + n - 1) % n], b, poly[(j + 1) % n], sub(a, b))
    {
        return false;
    }
    !(0..n).any(|k| {
        let (c, d) = (poly[k], poly[(k + 1) % n]);
        !(c == a || d == a || c == b || d == b) && segments_intersect(a, b, c, d)
    })
}

/// The unit directions extending notch `r`'s two edges: the resolution cone runs
/// counter-clockwise from the first to the second.
fn resolution_cone(poly: &[P2], r: usize) -> Option<(P2, P2)> {
    let n = poly.len();
    let v = poly[r];
    let unit = |d: P2| {
        let l = d[0].hypot(d[1]);
        (l > EPS_M).then(|| [d[0] / l, d[1] / l])
    };
    let u0 = unit(sub(v, poly[(r + n - 1) % n]))?;
    let u1 = unit(sub(v, poly[(r + 1) % n]))?;
    Some((u0, u1))
}

fn in_cone(d: P2, (u0, u1): (P2, P2)) -> bool {
    cross(u0, d) >= 0.0 && cross(d, u1) >= 0.0
}

/// The cut at notch `r`: the polygon to split (with the bisector's end inserted when that is
/// the cut) and the cut's two vertex indices in it.
fn best_cut(piece: &[P2], r: usize, concavity: &[f64], depth_m: f64) -> Option<(Vec<P2>, usize, usize)> {
    let n = piece.len();
    let cone = resolution_cone(piece, r)?;
    let v = piece[r];
    let score = |j: usize| {
        let p = piece[j];
        let reflex = is_reflex(piece[(j + n - 1) % n], p, piece[(j + 1) % n]);
        let c = if reflex { concavity[j] } else { 0.0 };
        (1.0 + c / depth_m) / (depth_m + dist(v, p))
    };
    let mut inside: Vec<(f64, usize)> = Vec::new();
    let mut outside: Vec<(f64, usize)> = Vec::new();
    for j in (0..n).filter(|&j| j != r && piece[j] != v) {
        let s = score(j);
        if in_cone(sub(piece[j], v), cone) {
            inside.push((s, j))
        } else {
            outside.push((s, j))
        }
    }
    inside.sort_by(|a, b| b.0.total_cmp(&a.0));
    outside.sort_by(|a, b| b.0.total_cmp(&a.0));
    let bisector = bisector_cut(piece, r, cone, depth_m);
    let bisector_score = bisector.as_ref().map_or(f64::NEG_INFINITY, |b| b.0);
    // Candidates in score order, checked lazily: the first diagonal wins.
    for &(s, j) in &inside {
        if s < bisector_score {
            break;
        }
        if is_diagonal(piece, r, j) {
            return Some((piece.to_vec(), r, j));
        }
    }
    if let Some((_, poly, a, b)) = bisector {
        return Some((poly, a, b));
    }
    outside.iter().find(|&&(_, j)| is_diagonal(piece, r, j)).map(|&(_, j)| (piece.to_vec(), r, j))
}

/// The cut along the bisector of notch `r`'s resolution cone to where it first meets the
/// boundary: its score, the polygon with that point inserted, and the cut's indices in it.
fn bisector_cut(piece: &[P2], r: usize, (u0, u1): (P2, P2), depth_m: f64) -> Option<(f64, Vec<P2>, usize, usize)> {
    let (poly, a, b) = ray_cut(piece, r, [u0[0] + u1[0], u0[1] + u1[1]])?;
    Some((1.0 / (depth_m + dist(poly[a], poly[b])), poly, a, b))
}

/// The cut from vertex `r` along direction `d` to where the ray first meets the boundary: the
/// polygon with the meeting point inserted (or unchanged when the ray meets a vertex) and the
/// cut's indices in it, if that cut is a diagonal.
fn ray_cut(piece: &[P2], r: usize, d: P2) -> Option<(Vec<P2>, usize, usize)> {
    let n = piece.len();
    let v = piece[r];
    if d[0].hypot(d[1]) < 1e-9 {
        return None;
    }
    let mut best: Option<(f64, usize)> = None;
    for k in (0..n).filter(|&k| k != r && (k + 1) % n != r) {
        let (a, b) = (piece[k], piece[(k + 1) % n]);
        let e = sub(b, a);
        let den = cross(d, e);
        if den.abs() < 1e-15 {
            continue;
        }
        let w = sub(a, v);
        let (t, s) = (cross(w, e) / den, cross(w, d) / den);
        if t > EPS_M && (-1e-12..=1.0 + 1e-12).contains(&s) && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, k));
        }
    }
    let (t, k) = best?;
    let q = [v[0] + t * d[0], v[1] + t * d[1]];
    let k1 = (k + 1) % n;
    // A ray meeting the boundary at a vertex cuts to that vertex.
    for j in [k, k1] {
        if dist(q, piece[j]) < 1e-6 {
            return is_diagonal(piece, r, j).then(|| (piece.to_vec(), r, j));
        }
    }
    let mut poly = Vec::with_capacity(n + 1);
    poly.extend_from_slice(&piece[..=k]);
    poly.push(q);
    poly.extend_from_slice(&piece[k + 1..]);
    let r2 = if r > k { r + 1 } else { r };
    is_diagonal(&poly, r2, k + 1).then_some((poly, r2, k + 1))
}

/// The two polygons either side of diagonal `a b`: `a ..= b` and `b ..= a` (cyclic).
fn split(poly: &[P2], a: usize, b: usize) -> (Vec<P2>, Vec<P2>) {
    let n = poly.len();
    let walk = |from: usize, to: usize| {
        let len = (to + n - from) % n + 1;
        (0..len).map(|k| poly[(from + k) % n]).collect::<Vec<P2>>()
    };
    (walk(a, b), walk(b, a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polygon::geometry::signed_area;

    fn outer_only(depth_m: f64) -> Limits {
        Limits { depth_m, strict_m: depth_m, hole_points: Vec::new() }
    }

    #[test]
    fn a_convex_polygon_is_one_piece() {
        let sq = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let p = decompose(sq, &outer_only(0.1), 10);
        assert_eq!(p.hulls.len(), 1);
        assert_eq!(p.unresolved, 0);
    }

    #[test]
    fn an_l_is_cut_at_its_notch_into_two_convex_pieces() {
        let l = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        let p = decompose(l, &outer_only(0.1), 10);
        assert_eq!(p.hulls.len(), 2);
        let total: f64 = p.hulls.iter().map(|h| signed_area(h)).sum();
        assert!((total - 3.0).abs() < 1e-9, "{total}");
    }

    #[test]
    fn a_shallow_pocket_is_kept_inside_one_hull() {
        // A 5 cm deep notch, under the 10 cm depth.
        let poly = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.5, 0.95], [0.0, 1.0]];
        let p = decompose(poly, &outer_only(0.1), 10);
        assert_eq!(p.hulls.len(), 1);
        assert!((signed_area(&p.hulls[0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_deep_notch_on_a_long_edge_is_cut_along_its_bisector() {
        // A V notch 0.5 m deep in the top edge of a 2 x 1 rectangle: no vertex lies in its cone
        // except across the bottom edge, so the bisector point is the cut.
        let poly = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 0.5], [0.0, 1.0]];
        let p = decompose(poly, &outer_only(0.1), 10);
        assert_eq!(p.hulls.len(), 2);
        let total: f64 = p.hulls.iter().map(|h| signed_area(h)).sum();
        assert!((total - 1.5).abs() < 1e-9, "{total}");
    }
}
