//! Holes joined to the outer boundary, as Lien and Amato resolve them before cutting: each hole
//! is bridged to the ring by its shortest segment that crosses no edge, so that the ring stays
//! one weakly simple polygon (the bridge walked both ways) whose hole vertices are its deepest
//! notches.

use super::super::geometry::{dist, locally_inside, segments_intersect, signed_area, sub, P2};

/// `outer` (counter-clockwise) with every hole (clockwise) spliced in by a bridge, and how many
/// holes found no bridge (left out: only rounding on touching rings can cause it).
pub(crate) fn bridge_holes(outer: &[P2], holes: &[Vec<P2>]) -> (Vec<P2>, usize) {
    let mut ring = outer.to_vec();
    let mut order: Vec<usize> = (0..holes.len()).filter(|&k| holes[k].len() >= 3).collect();
    // Largest hole first: it is the most concave, and later holes may bridge to it.
    order.sort_by(|&a, &b| signed_area(&holes[a]).abs().total_cmp(&signed_area(&holes[b]).abs()).reverse());
    let mut unbridged = 0;
    for (pos, &k) in order.iter().enumerate() {
        let pending: Vec<&Vec<P2>> = order[pos + 1..].iter().map(|&q| &holes[q]).collect();
        match shortest_bridge(&ring, &holes[k], &pending) {
            Some((o, h)) => ring = splice(&ring, o, &holes[k], h),
            None => unbridged += 1,
        }
    }
    (ring, unbridged)
}

/// The ring with `hole` inserted after vertex `o`: `.. o, h, h+1, .., h-1, h, o, ..`.
fn splice(ring: &[P2], o: usize, hole: &[P2], h: usize) -> Vec<P2> {
    let mut out = Vec::with_capacity(ring.len() + hole.len() + 2);
    out.extend_from_slice(&ring[..=o]);
    for k in 0..=hole.len() {
        out.push(hole[(h + k) % hole.len()]);
    }
    out.extend_from_slice(&ring[o..]);
    out
}

/// The shortest segment from a ring vertex to a hole vertex that starts into the region at both
/// ends and crosses no edge of the ring, the hole or the holes still to bridge.
fn shortest_bridge(ring: &[P2], hole: &[P2], pending: &[&Vec<P2>]) -> Option<(usize, usize)> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(ring.len() * hole.len());
    for (o, &po) in ring.iter().enumerate() {
        for (h, &ph) in hole.iter().enumerate() {
            pairs.push((dist(po, ph), o, h));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    pairs.into_iter().find(|&(_, o, h)| bridge_is_clear(ring, o, hole, h, pending)).map(|(_, o, h)| (o, h))
}

fn bridge_is_clear(ring: &[P2], o: usize, hole: &[P2], h: usize, pending: &[&Vec<P2>]) -> bool {
    let (a, b) = (ring[o], hole[h]);
    let (nr, nh) = (ring.len(), hole.len());
    if a == b
        || !locally_inside(ring[(o + nr - 1) % nr], a, ring[(o + 1) % nr], sub(b, a))
        || !locally_inside(hole[(h + nh - 1) % nh], b, hole[(h + 1) % nh], sub(a, b))
    {
        return false;
    }
    let crosses = |r: &[P2]| {
        (0..r.len()).any(|k| {
            let (c, d) = (r[k], r[(k + 1) % r.len()]);
            // Edges meeting the bridge at its ends touch it there by construction.
            !(c == a || d == a || c == b || d == b) && segments_intersect(a, b, c, d)
        })
    };
    !crosses(ring) && !crosses(hole) && !pending.iter().any(|p| crosses(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_centred_hole_is_bridged_without_crossing() {
        let outer = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        let hole = vec![[0.8, 0.8], [0.8, 1.2], [1.2, 1.2], [1.2, 0.8]];
        let (ring, unbridged) = bridge_holes(&outer, &[hole]);
        assert_eq!(unbridged, 0);
        assert_eq!(ring.len(), 4 + 4 + 2);
        // The bridged ring's area is the outer's minus the hole's.
        assert!((signed_area(&ring) - (4.0 - 0.16)).abs() < 1e-12, "{}", signed_area(&ring));
    }
}
