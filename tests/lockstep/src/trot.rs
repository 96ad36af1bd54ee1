//! The trot of the benches and of the QP solver test: stand-up, standing, then a 0.45 m/s trot
//! (cycle 0.8 s, swing 0.35 s) streamed through the planner ([`crate::drive`]); and that
//! trot's whole-body QPs copied tick by tick (`InverseDynamicsQp::last_problem`), so the test
//! and the bench see the same problems.

use cairn_controller::config::ControllerConfig;
use cairn_controller::dense_qp::RecordedQp;
use cairn_sim::course::Course;
use shared_types::{Gait, OperatorModeKind};

use crate::closed_loop::{sim_config, ClosedLoop};
use crate::drive::{Drive, Streamer};
use crate::source::StepSource;

/// A loop that has stood up (0.5 s lying, 4 s stand-up and standing) and been asked to walk an
/// endless trot; the first plan window is sent.
pub fn trotting_loop(config: ControllerConfig, seed: u64) -> (ClosedLoop, Streamer) {
    let mut l = ClosedLoop::new(&Course::flat(1.0), sim_config(seed), config);
    let streamer = start_trot(&mut l, |_, _| {});
    (l, streamer)
}

/// [`trotting_loop`]'s lying, stand-up, standing and walk request on a loop not yet stepped;
/// `adapt` may change the drive (and the loop's regions) before its first window is sent.
pub fn start_trot(l: &mut ClosedLoop, adapt: impl FnOnce(&mut ClosedLoop, &mut Drive)) -> Streamer {
    l.run_for(0.5, |_| {});
    l.request(OperatorModeKind::StandUp);
    l.run_for(4.0, |_| {});
    l.request(OperatorModeKind::Walk);
    let mut drive = Drive::straight(Gait::Trot, 0.8, 0.35, 0.45);
    adapt(l, &mut drive);
    let mut streamer = Streamer::new(l, drive);
    streamer.step(l);
    streamer
}

/// One period, and the streamer's update when one is due.
pub fn step_streaming(l: &mut ClosedLoop, streamer: &mut Streamer) {
    l.step();
    streamer.step(l);
}

/// What a recorded trot gives.
pub struct RecordedTrot {
    /// One QP per tick from the walk request on, in tick order.
    pub problems: Vec<RecordedQp>,
    /// Ticks on which the controller's dense solver fell back to clarabel.
    pub dense_fallbacks: u64,
    /// Whether the robot fell during the recording.
    pub fell: bool,
}

/// Every tick's QP over the first `seconds` after the walk request of [`trotting_loop`].
pub fn record_trot(config: ControllerConfig, seed: u64, seconds: f64) -> RecordedTrot {
    let (mut l, mut streamer) = trotting_loop(config, seed);
    l.watch_for_fall();
    let fallbacks_before = l.controller.qp().dense_fallbacks();
    let ticks = (seconds / l.controller.config().period_s()).round() as usize;
    let mut problems = Vec::with_capacity(ticks);
    for _ in 0..ticks {
        step_streaming(&mut l, &mut streamer);
        problems.push(l.controller.qp().last_problem().expect("the full-acceleration QP was formulated"));
    }
    RecordedTrot { problems, dense_fallbacks: l.controller.qp().dense_fallbacks() - fallbacks_before, fell: l.fell() }
}
