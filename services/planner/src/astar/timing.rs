//! The plan timed with X-Gait (eqs 1-2): lift-off times in step order with the delays of
//! [`XGaitTiming::next_step`], touchdown a swing later, packed into
//! [`shared_types::FootstepPlan`] windows of at most [`MAX_STEPS`] steps.

use shared_types::{Footstep, FootstepPlan, Gait, Header, MAX_STEPS};

use super::PlannedStep;
use crate::xgait::{XGaitTiming, LEGS};

/// One window of a timed plan.
#[derive(Debug, Clone, Copy)]
pub struct StepWindow {
    /// The steps of the window, timed from the plan's `start_ns`.
    pub plan: FootstepPlan,
    /// How many of the given steps it holds (the rest go into later windows).
    pub taken: usize,
    /// The lift-off time the next window's first step gets, s after `start_ns`.
    pub next_lift_off_s: f64,
}

/// The delay from quadrant `from`'s lift-off to the next lift-off of quadrant `to`, walking
/// the step order (a full cycle when `to` is `from`), s.
pub fn delay_between(timing: &XGaitTiming, from: usize, to: usize) -> f64 {
    let mut q = from;
    let mut total = 0.0;
    for _ in 0..LEGS {
        let (next, d) = timing.next_step(q);
        total += d;
        q = next;
        if q == to {
            break;
        }
    }
    total
}

/// Times `steps` (the first lifting off at `first_lift_off_s`, each next one the X-Gait delay
/// after the one before) into a plan with `plan_id`, `start_ns`, `gait` and `step_adjustment`,
/// at most [`MAX_STEPS`] of them.
pub fn footstep_window(steps: &[PlannedStep], timing: &XGaitTiming, first_lift_off_s: f64, plan_id: u64, start_ns: u64, gait: Gait, step_adjustment: bool) -> StepWindow {
    let mut plan: FootstepPlan = bytemuck::Zeroable::zeroed();
    plan.header = Header::default();
    plan.plan_id = plan_id;
    plan.start_ns = start_ns;
    plan.gait = gait as u8;
    plan.step_adjustment = u8::from(step_adjustment);
    let taken = steps.len().min(MAX_STEPS);
    let mut t = first_lift_off_s;
    for (i, s) in steps[..taken].iter().enumerate() {
        if i > 0 {
            t += delay_between(timing, steps[i - 1].quadrant, s.quadrant);
        }
        plan.steps[i] = Footstep {
            quadrant: s.quadrant as u8,
            _pad: [0; 3],
            region_id: s.region_id,
            start_time_s: t,
            end_time_s: t + timing.swing_s,
            touchdown_world_m: s.touchdown_world_m.into(),
            surface_normal_world: s.surface_normal_world.into(),
        };
    }
    plan.len = taken as u32;
    let next_lift_off_s = match (steps[..taken].last(), steps.get(taken)) {
        (Some(last), Some(next)) => t + delay_between(timing, last.quadrant, next.quadrant),
        _ => t,
    };
    StepWindow { plan, taken, next_lift_off_s }
}
