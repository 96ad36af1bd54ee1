//! Ring simplification: Douglas-Peucker on a closed ring, refined farthest deviation first so
//! that it stops at the tolerance or at the vertex limit, whichever comes first.

use std::collections::BinaryHeap;

use super::geometry::{dist, dist_to_segment, P2};

/// `ring` simplified by Douglas-Peucker at `tolerance_m` with at most `max_vertices` vertices
/// (at least 3): the chain whose farthest vertex deviates most is split first, so a ring over
/// the limit keeps its largest features and loses only its smallest ones (rather than raising
/// the tolerance over the whole ring). Keeps the ring's orientation and a subset of its
/// vertices; may return fewer than 3 vertices when the ring is thinner than the tolerance.
pub fn simplify(ring: &[P2], tolerance_m: f64, max_vertices: usize) -> Vec<P2> {
    let n = ring.len();
    if n <= 3 {
        return ring.to_vec();
    }
    let tol = if tolerance_m.is_finite() && tolerance_m > 0.0 { tolerance_m } else { 0.0 };
    let max = max_vertices.max(3);
    // Anchors: the vertex farthest from the vertices' mean and the one farthest from it (both
    // extreme, so corners rather than noise). Chains are offsets from `a`, so wrapping is
    // arithmetic.
    let mean = ring.iter().fold([0.0, 0.0], |m, p| [m[0] + p[0] / n as f64, m[1] + p[1] / n as f64]);
    let a = (0..n).max_by(|&i, &j| dist(mean, ring[i]).total_cmp(&dist(mean, ring[j]))).unwrap_or(0);
    let b = (0..n).max_by(|&i, &j| dist(ring[a], ring[i]).total_cmp(&dist(ring[a], ring[j]))).unwrap_or(0);
    let at = |k: usize| ring[(a + k) % n];
    let mut keep = vec![false; n];
    keep[0] = true;
    let off_b = (b + n - a) % n;
    keep[off_b] = true;
    let mut kept = 2;
    let mut heap = BinaryHeap::new();
    for (s, e) in [(0, off_b), (off_b, n)] {
        heap.extend(farthest(&at, s, e));
    }
    while let Some(Split { deviation_m, at: k, start, end }) = heap.pop() {
        if deviation_m <= tol || kept >= max {
            break;
        }
        keep[k] = true;
        kept += 1;
        heap.extend(farthest(&at, start, k));
        heap.extend(farthest(&at, k, end));
    }
    (0..n).filter(|&k| keep[k]).map(at).collect()
}

/// A chain `start..end` (offsets) and its vertex farthest from the chord, ordered by that
/// distance.
#[derive(PartialEq)]
struct Split {
    deviation_m: f64,
    at: usize,
    start: usize,
    end: usize,
}

impl Eq for Split {}

impl PartialOrd for Split {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Split {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.deviation_m.total_cmp(&other.deviation_m)
    }
}

fn farthest(at: &impl Fn(usize) -> P2, start: usize, end: usize) -> Option<Split> {
    let (ps, pe) = (at(start), at(end));
    (start + 1..end).map(|k| (dist_to_segment(at(k), ps, pe), k)).max_by(|x, y| x.0.total_cmp(&y.0)).map(|(deviation_m, k)| Split {
        deviation_m,
        at: k,
        start,
        end,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polygon::geometry::signed_area;

    /// A square of side 1 with `per_side` points per side, each lifted by `bump` alternately.
    fn noisy_square(per_side: usize, bump: f64) -> Vec<P2> {
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mut ring = Vec::new();
        for s in 0..4 {
            let (p, q) = (corners[s], corners[(s + 1) % 4]);
            // Outward normal of a CCW square side.
            let nrm = [q[1] - p[1], p[0] - q[0]];
            for k in 0..per_side {
                let t = k as f64 / per_side as f64;
                let h = if k % 2 == 1 { bump } else { 0.0 };
                ring.push([p[0] + t * (q[0] - p[0]) + h * nrm[0], p[1] + t * (q[1] - p[1]) + h * nrm[1]]);
            }
        }
        ring
    }

    #[test]
    fn noise_below_tolerance_leaves_the_corners() {
        let s = simplify(&noisy_square(50, 0.004), 0.01, 128);
        assert_eq!(s.len(), 4, "{s:?}");
        assert!(signed_area(&s) > 0.99);
    }

    #[test]
    fn noise_above_tolerance_is_kept_up_to_the_limit() {
        let ring = noisy_square(50, 0.02);
        let fine = simplify(&ring, 0.01, 1000);
        assert!(fine.len() > 100, "{}", fine.len());
        let coarse = simplify(&ring, 0.01, 16);
        assert_eq!(coarse.len(), 16);
        assert!(signed_area(&coarse) > 0.9);
    }
}
