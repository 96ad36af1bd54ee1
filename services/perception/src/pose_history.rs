//! The estimator's recent base poses and feet, to place a sweep with the pose at its stamp
//! rather than the newest (a sweep is handed over after it ends, and the robot moves on).
//!
//! A fixed ring of `CAPACITY` entries (four seconds of a 1 kHz estimator); a lookup takes the
//! entry nearest the stamp, interpolating between the two around it.

use nalgebra::Vector3;

use crate::filter::Body;

/// Entries kept.
pub const CAPACITY: usize = 4096;

/// Why no pose could be had for a stamp.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PoseLookupError {
    /// Nothing received yet.
    #[error("no estimator state received yet")]
    Empty,
    /// The nearest entry is too far from the stamp.
    #[error("the nearest estimator state is {gap_ms:.1} ms from the sweep's stamp (at most {max_gap_ms} ms)")]
    TooFar {
        /// Distance to the nearest entry, ms.
        gap_ms: f64,
        /// The allowed gap, ms.
        max_gap_ms: f64,
    },
}

/// A pose and its stamp, ns.
type Entry = (u64, Body);

/// The ring of poses.
#[derive(Debug, Clone)]
pub struct PoseHistory {
    entries: Vec<Entry>,
    next: usize,
}

impl Default for PoseHistory {
    fn default() -> Self {
        Self { entries: Vec::with_capacity(CAPACITY), next: 0 }
    }
}

impl PoseHistory {
    /// Adds the pose at `stamp_ns` (stamps are expected in order; an older one is dropped).
    pub fn push(&mut self, stamp_ns: u64, body: Body) {
        if self.newest().is_some_and(|(t, _)| stamp_ns <= t) {
            return;
        }
        if self.entries.len() < CAPACITY {
            self.entries.push((stamp_ns, body));
        } else {
            self.entries[self.next] = (stamp_ns, body);
        }
        self.next = (self.next + 1) % CAPACITY;
    }

    fn newest(&self) -> Option<(u64, &Body)> {
        if self.entries.is_empty() {
            return None;
        }
        let i = (self.next + CAPACITY - 1) % CAPACITY;
        self.entries.get(i.min(self.entries.len() - 1)).map(|(t, b)| (*t, b))
    }

    /// The body at `stamp_ns`: interpolated between the entries around it, or the nearest
    /// entry when the stamp is outside them; that entry must be within `max_gap_ns`.
    pub fn at(&self, stamp_ns: u64, max_gap_ns: u64) -> Result<Body, PoseLookupError> {
        if self.entries.is_empty() {
            return Err(PoseLookupError::Empty);
        }
        let (mut before, mut after): (Option<&Entry>, Option<&Entry>) = (None, None);
        for e in &self.entries {
            if e.0 <= stamp_ns && before.is_none_or(|b| e.0 > b.0) {
                before = Some(e);
            }
            if e.0 >= stamp_ns && after.is_none_or(|a| e.0 < a.0) {
                after = Some(e);
            }
        }
        let gap = |e: Option<&Entry>| e.map_or(u64::MAX, |e| e.0.abs_diff(stamp_ns));
        let nearest = gap(before).min(gap(after));
        if nearest > max_gap_ns {
            return Err(PoseLookupError::TooFar { gap_ms: nearest as f64 * 1e-6, max_gap_ms: max_gap_ns as f64 * 1e-6 });
        }
        match (before, after) {
            (Some(b), Some(a)) if a.0 > b.0 => Ok(lerp(&b.1, &a.1, (stamp_ns - b.0) as f64 / (a.0 - b.0) as f64)),
            (Some(b), _) => Ok(b.1),
            (None, Some(a)) => Ok(a.1),
            (None, None) => Err(PoseLookupError::Empty),
        }
    }
}

fn lerp(a: &Body, b: &Body, t: f64) -> Body {
    let world_pose_base = a.world_pose_base.lerp_slerp(&b.world_pose_base, t);
    let feet_world_m: [Vector3<f64>; 4] = std::array::from_fn(|k| a.feet_world_m[k].lerp(&b.feet_world_m[k], t));
    Body { world_pose_base, feet_world_m }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    fn at_x(x: f64) -> Body {
        Body { world_pose_base: Isometry3::translation(x, 0.0, 0.5), feet_world_m: [Vector3::new(x, 0.0, 0.0); 4] }
    }

    #[test]
    fn a_stamp_between_entries_is_interpolated_and_gaps_are_refused() {
        let mut h = PoseHistory::default();
        assert_eq!(h.at(0, 1), Err(PoseLookupError::Empty));
        for k in 0..10u64 {
            h.push(k * 1_000_000, at_x(k as f64));
        }
        let b = h.at(2_500_000, 1_000_000).unwrap();
        assert!((b.world_pose_base.translation.x - 2.5).abs() < 1e-9);
        assert!((b.feet_world_m[3].x - 2.5).abs() < 1e-9);
        assert!((h.at(9_400_000, 1_000_000).unwrap().world_pose_base.translation.x - 9.0).abs() < 1e-9, "after the newest: the newest");
        assert!(matches!(h.at(30_000_000, 1_000_000), Err(PoseLookupError::TooFar { .. })));
    }

    #[test]
    fn the_ring_keeps_the_newest_capacity_entries() {
        let mut h = PoseHistory::default();
        for k in 0..(CAPACITY as u64 + 100) {
            h.push(k * 1_000_000, at_x(k as f64));
        }
        assert!(h.at(50 * 1_000_000, 1_000_000).is_err(), "overwritten");
        let k = CAPACITY as u64 + 50;
        assert!((h.at(k * 1_000_000, 1).unwrap().world_pose_base.translation.x - k as f64).abs() < 1e-9);
        // An out-of-order stamp is dropped.
        h.push(5, at_x(-1.0));
        assert!(h.at(5, 1).is_err());
    }
}
