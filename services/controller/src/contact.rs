//! Contact sequences: from the feet's current positions and a timed footstep plan, the phases
//! between consecutive lift-off and touchdown events, each with the feet in contact.
//!
//! Legs are indexed by quadrant: 0 front left, 1 front right, 2 hind left, 3 hind right
//! (`shared_types::Quadrant` codes).

use nalgebra::Vector3;

/// Legs of a quadruped.
pub const LEGS: usize = 4;

/// One planned step of one leg: lift-off at `start_s`, touchdown at `end_s` at `touchdown_world`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Quadrant of the stepping leg, 0..4.
    pub leg: usize,
    /// Lift-off time, s (plan time).
    pub start_s: f64,
    /// Touchdown time, s (plan time).
    pub end_s: f64,
    /// Touchdown position, world frame, m.
    pub touchdown_world: Vector3<f64>,
}

/// An interval in which the same feet are in contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPhase {
    /// Start time, s.
    pub start_s: f64,
    /// End time, s.
    pub end_s: f64,
    /// Position of each leg's foot while in contact, world frame; `None` while it swings.
    pub feet_world: [Option<Vector3<f64>>; LEGS],
}

impl ContactPhase {
    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }

    /// Number of feet in contact.
    pub fn contacts(&self) -> usize {
        self.feet_world.iter().filter(|f| f.is_some()).count()
    }
}

/// A step list that does not describe a walk.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ContactSequenceError {
    /// A step names a leg that does not exist.
    #[error("step {index} names leg {leg}; legs are 0..4")]
    BadLeg {
        /// Step index.
        index: usize,
        /// Leg given.
        leg: usize,
    },
    /// A step lands before it lifts, or a time is not finite.
    #[error("step {index} lifts off at {start_s} s and touches down at {end_s} s")]
    BadTiming {
        /// Step index.
        index: usize,
        /// Lift-off.
        start_s: f64,
        /// Touchdown.
        end_s: f64,
    },
    /// A leg lifts again before its previous step touched down.
    #[error("step {index} lifts leg {leg} off at {start_s} s, before its previous step lands at {previous_end_s} s")]
    Overlap {
        /// Step index.
        index: usize,
        /// Leg.
        leg: usize,
        /// Lift-off.
        start_s: f64,
        /// Touchdown of the leg's previous step.
        previous_end_s: f64,
    },
    /// More phases than the caller's buffer holds.
    #[error("the plan has more than {capacity} contact phases")]
    TooManyPhases {
        /// Buffer capacity.
        capacity: usize,
    },
}

/// Builds the contact phases from `now_s` to the last touchdown of `steps` (sorted by lift-off),
/// starting from the feet at `feet_world` (all in contact), into `out` (cleared first; its
/// capacity bounds the number of phases, so the 1 kHz loop can reuse one buffer).
pub fn contact_sequence(
    now_s: f64,
    feet_world: &[Vector3<f64>; LEGS],
    steps: &[Step],
    out: &mut Vec<ContactPhase>,
) -> Result<(), ContactSequenceError> {
    out.clear();
    let mut last_end = [f64::NEG_INFINITY; LEGS];
    for (index, s) in steps.iter().enumerate() {
        if s.leg >= LEGS {
            return Err(ContactSequenceError::BadLeg { index, leg: s.leg });
        }
        if !(s.start_s.is_finite() && s.end_s.is_finite() && s.end_s > s.start_s) {
            return Err(ContactSequenceError::BadTiming { index, start_s: s.start_s, end_s: s.end_s });
        }
        if s.start_s < last_end[s.leg] {
            return Err(ContactSequenceError::Overlap { index, leg: s.leg, start_s: s.start_s, previous_end_s: last_end[s.leg] });
        }
        last_end[s.leg] = s.end_s;
    }
    let capacity = out.capacity().max(1);
    // Feet already in swing at `now_s` are out of contact from the start.
    let mut feet: [Option<Vector3<f64>>; LEGS] = feet_world.map(Some);
    for s in steps {
        if s.start_s <= now_s && s.end_s > now_s {
            feet[s.leg] = None;
        }
    }
    let mut t = now_s;
    loop {
        let next = steps.iter().flat_map(|s| [s.start_s, s.end_s]).filter(|&e| e > t).fold(f64::INFINITY, f64::min);
        if !next.is_finite() {
            break;
        }
        if out.len() == capacity {
            return Err(ContactSequenceError::TooManyPhases { capacity });
        }
        out.push(ContactPhase { start_s: t, end_s: next, feet_world: feet });
        t = next;
        // Touchdowns before lift-offs: a leg may land and lift at one instant only in that order.
        for s in steps.iter().filter(|s| s.end_s == t) {
            feet[s.leg] = Some(s.touchdown_world);
        }
        for s in steps.iter().filter(|s| s.start_s == t) {
            feet[s.leg] = None;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stance() -> [Vector3<f64>; LEGS] {
        [Vector3::new(0.5, 0.2, 0.0), Vector3::new(0.5, -0.2, 0.0), Vector3::new(-0.5, 0.2, 0.0), Vector3::new(-0.5, -0.2, 0.0)]
    }

    #[test]
    fn a_trot_step_pair_gives_stance_swing_stance() {
        let feet = stance();
        let d = Vector3::new(0.1, 0.0, 0.0);
        let steps = [
            Step { leg: 0, start_s: 0.2, end_s: 0.5, touchdown_world: feet[0] + d },
            Step { leg: 3, start_s: 0.2, end_s: 0.5, touchdown_world: feet[3] + d },
        ];
        let mut out = Vec::with_capacity(16);
        contact_sequence(0.0, &feet, &steps, &mut out).unwrap();
        assert_eq!(out.len(), 2);
        assert_eq!((out[0].start_s, out[0].end_s, out[0].contacts()), (0.0, 0.2, 4));
        assert_eq!((out[1].start_s, out[1].end_s, out[1].contacts()), (0.2, 0.5, 2));
        assert!(out[1].feet_world[0].is_none() && out[1].feet_world[3].is_none());
    }

    #[test]
    fn a_step_already_in_swing_starts_the_sequence_without_that_foot() {
        let feet = stance();
        let steps = [Step { leg: 1, start_s: -0.1, end_s: 0.3, touchdown_world: feet[1] }, Step { leg: 2, start_s: 0.3, end_s: 0.6, touchdown_world: feet[2] }];
        let mut out = Vec::with_capacity(16);
        contact_sequence(0.0, &feet, &steps, &mut out).unwrap();
        assert_eq!(out[0].contacts(), 3);
        assert!(out[0].feet_world[1].is_none());
        assert_eq!(out[1].contacts(), 3, "leg 1 landed, leg 2 lifted, at 0.3 s");
        assert!(out[1].feet_world[2].is_none() && out[1].feet_world[1].is_some());
    }

    #[test]
    fn bad_plans_are_refused_naming_the_step() {
        let feet = stance();
        let mut out = Vec::with_capacity(4);
        let bad = [Step { leg: 5, start_s: 0.0, end_s: 1.0, touchdown_world: feet[0] }];
        assert_eq!(contact_sequence(0.0, &feet, &bad, &mut out).unwrap_err().to_string(), "step 0 names leg 5; legs are 0..4");
        let bad = [Step { leg: 0, start_s: 1.0, end_s: 0.5, touchdown_world: feet[0] }];
        assert!(matches!(contact_sequence(0.0, &feet, &bad, &mut out), Err(ContactSequenceError::BadTiming { index: 0, .. })));
        let bad = [Step { leg: 0, start_s: 0.0, end_s: 1.0, touchdown_world: feet[0] }, Step { leg: 0, start_s: 0.5, end_s: 1.5, touchdown_world: feet[0] }];
        assert!(matches!(contact_sequence(0.0, &feet, &bad, &mut out), Err(ContactSequenceError::Overlap { index: 1, .. })));
    }
}
