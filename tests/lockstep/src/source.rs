//! What feeds a walk its footstep plans ([`crate::walk`]): the streaming planner
//! ([`crate::drive::Streamer`]) or the A* planner ([`crate::goal::GoalWalker`]).

use crate::closed_loop::ClosedLoop;

/// A source of footstep plans for a walk.
pub trait StepSource {
    /// Replans when due and sends the controller what changed; called every period.
    fn step(&mut self, l: &mut ClosedLoop);
    /// When the first step lifts off, s (NaN before the first `step`).
    fn start_s(&self) -> f64;
    /// Whether every step has been walked by `now_s`.
    fn done(&self, now_s: f64) -> bool;
    /// The body reference at the start: x-y and yaw, world.
    fn body_start(&self) -> Option<(nalgebra::Vector2<f64>, f64)>;
    /// Where the plan leaves the body reference: x-y and yaw, world.
    fn body_end(&self) -> Option<(nalgebra::Vector2<f64>, f64)>;
}

