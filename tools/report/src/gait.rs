//! Touchdowns and stance intervals, from the controller's detected contacts: what the step
//! counts of the report and the gait-timing plot share.
//!
//! A touchdown is a 0 -> 1 transition of `ControllerStatus::contact[leg]` between two balancing
//! ticks (mode stand or walk: the controller reports no contact otherwise, so the switch into
//! balancing is not a landing; nor are the first status sample's contacts). Its timing error is the controller's
//! `touchdown_error_s[leg]` `touchdown_error_window_ticks - 1` ticks after the transition, or
//! at the stance's last tick if it is shorter (the controller sets the error in the tick it
//! declares the landing, the transition's or the next, and keeps it until that leg's next
//! landing; reading it a few ticks on needs no guess whether two landings had the same error).
//! A touchdown while the controller is not walking has no error (the value is a previous
//! walk's). All times are on the tick clock.

use serde::Serialize;
use shared_types::{ControllerStatus, OperatorModeKind, LEGS};

use crate::data::Stamped;

/// One detected touchdown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Touchdown {
    /// Leg, `Quadrant` code.
    pub leg: usize,
    /// Tick time of the contact transition, s.
    pub t_s: f64,
    /// Index of the transition's status sample (the one before it is the last of the swing).
    pub status_index: usize,
    /// Actual minus planned touchdown time, s (negative: early); `None` when the controller
    /// reported none for this landing.
    pub error_s: Option<f64>,
}

/// One interval with the foot in contact, tick time, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stance {
    /// Leg, `Quadrant` code.
    pub leg: usize,
    /// Start, s.
    pub start_s: f64,
    /// End, s (the last sample's time for a stance still going at the end).
    pub end_s: f64,
}

/// The legs that touched down between two consecutive status samples (module docs: a 0 -> 1
/// contact transition between two balancing ticks). The report's step counts and the demo's
/// live line both count with it.
pub fn landed_legs(before: &ControllerStatus, now: &ControllerStatus) -> impl Iterator<Item = usize> {
    let balancing = |mode| mode == OperatorModeKind::Stand.code() || mode == OperatorModeKind::Walk.code();
    let both = balancing(before.mode) && balancing(now.mode);
    let (was, is) = (before.contact, now.contact);
    (0..LEGS).filter(move |&leg| both && was[leg] == 0 && is[leg] != 0)
}

/// The touchdowns of `status`, in time order.
pub fn touchdowns(status: &[Stamped<ControllerStatus>], window_ticks: usize) -> Vec<Touchdown> {
    let walk = OperatorModeKind::Walk.code();
    let mut out = Vec::new();
    for (i, pair) in status.windows(2).enumerate() {
        let (before, now) = (&pair[0].sample, &pair[1]);
        for leg in landed_legs(before, &now.sample) {
            let stance = status[i + 1..].iter().take(window_ticks.max(1)).take_while(|s| s.sample.contact[leg] != 0);
            let error_s = stance.last().map(|s| s.sample.touchdown_error_s[leg]).filter(|e| e.is_finite() && now.sample.mode == walk);
            out.push(Touchdown { leg, t_s: now.t_s, status_index: i + 1, error_s });
        }
    }
    out
}

/// The stance intervals of `status`, per leg in time order.
pub fn stances(status: &[Stamped<ControllerStatus>]) -> Vec<Stance> {
    let mut out = Vec::new();
    let Some(last) = status.last() else { return out };
    for leg in 0..LEGS {
        let mut start: Option<f64> = None;
        for s in status {
            match (s.sample.contact[leg] != 0, start) {
                (true, None) => start = Some(s.t_s),
                (false, Some(a)) => {
                    out.push(Stance { leg, start_s: a, end_s: s.t_s });
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(a) = start {
            out.push(Stance { leg, start_s: a, end_s: last.t_s });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(t_s: f64, contact: [u8; 4], err: [f64; 4]) -> Stamped<ControllerStatus> {
        let mut s: ControllerStatus = bytemuck::Zeroable::zeroed();
        s.mode = OperatorModeKind::Walk.code();
        s.contact = contact;
        s.touchdown_error_s = err;
        Stamped { t_s, stamp_ns: (t_s * 1e9) as u64, sample: s }
    }

    #[test]
    fn a_landing_takes_the_error_a_window_on_and_none_while_not_walking() {
        let z = [0.0; 4];
        let e = [0.0, 0.0, 0.0, 0.07];
        let mut s = vec![
            status(0.0, [1, 1, 1, 0], z),
            status(0.001, [1, 1, 1, 1], z), // leg 3 lands; its error appears a tick later
            status(0.002, [1, 1, 1, 1], e),
            status(0.003, [0, 1, 1, 1], e),
            status(0.004, [1, 1, 1, 1], e), // leg 0 lands with the same error as before: 0
            status(0.005, [1, 1, 1, 1], e),
            status(0.006, [1, 1, 0, 1], e),
            status(0.007, [1, 1, 1, 1], [0.0, 0.0, 9.0, 0.07]), // leg 2 lands standing
        ];
        s[7].sample.mode = OperatorModeKind::Stand.code();
        let mut rising = status(0.008, [0, 0, 0, 0], e);
        rising.sample.mode = OperatorModeKind::StandUp.code();
        s.push(rising);
        s.push(status(0.009, [1, 1, 1, 1], e)); // into balancing: no landing
        let t = touchdowns(&s, 2);
        let got: Vec<(usize, f64, usize, Option<f64>)> = t.iter().map(|t| (t.leg, t.t_s, t.status_index, t.error_s)).collect();
        assert_eq!(got, vec![(3, 0.001, 1, Some(0.07)), (0, 0.004, 4, Some(0.0)), (2, 0.007, 7, None)]);
        let st = stances(&s);
        assert_eq!(st.iter().filter(|x| x.leg == 0).map(|x| (x.start_s, x.end_s)).collect::<Vec<_>>(), vec![(0.0, 0.003), (0.004, 0.008), (0.009, 0.009)]);
        assert_eq!(st.iter().find(|x| x.leg == 3).map(|x| (x.start_s, x.end_s)), Some((0.001, 0.008)));
        assert!(touchdowns(&[], 5).is_empty() && stances(&[]).is_empty());
    }
}
