//! The trot of the benches and of the QP solver test: stand-up, standing, then a 0.45 m/s trot
//! (cycle 0.8 s, swing 0.35 s, 2 s speed ramp) streamed as plan windows once a second, as in
//! the closed-loop tests; and that trot's whole-body QPs copied tick by tick
//! (`InverseDynamicsQp::last_problem`), so the test and the bench see the same problems.

use cairn_controller::config::ControllerConfig;
use cairn_controller::dense_qp::RecordedQp;
use cairn_sim::course::Course;
use shared_types::OperatorModeKind;

use crate::closed_loop::{sim_config, ClosedLoop};
use crate::gait::{Gait, GaitPlan};

/// A loop that has stood up (0.5 s lying, 4 s stand-up and standing) and been asked to walk an
/// endless trot starting 0.5 s later; the first plan window is sent.
pub fn trotting_loop(config: ControllerConfig, seed: u64) -> (ClosedLoop, GaitPlan) {
    let mut l = ClosedLoop::new(&Course::flat(1.0), sim_config(seed), config);
    let plan = start_trot(&mut l, |_, _| {});
    (l, plan)
}

/// [`trotting_loop`]'s lying, stand-up, standing and walk request on a loop not yet stepped;
/// `adapt` may change the plan (and the loop's regions) before its first window is sent.
pub fn start_trot(l: &mut ClosedLoop, adapt: impl FnOnce(&mut ClosedLoop, &mut GaitPlan)) -> GaitPlan {
    l.run_for(0.5, |_| {});
    l.request(OperatorModeKind::StandUp);
    l.run_for(4.0, |_| {});
    let est = *l.controller.estimate().expect("standing");
    l.request(OperatorModeKind::Walk);
    let mut plan = GaitPlan::straight(Gait::Trot, 0.8, 0.35, 0.45, l.now_s() + 0.5, est.foot_position_world_m);
    plan.distance_m = 1e3;
    adapt(l, &mut plan);
    l.send_plan(&l.plan_window(&plan, 1, false));
    plan
}

/// One period, and the next plan window on every whole second (`id` counts the windows).
pub fn step_streaming(l: &mut ClosedLoop, plan: &GaitPlan, id: &mut u64) {
    l.step();
    if l.sim.time_ns().is_multiple_of(1_000_000_000) {
        *id += 1;
        let w = l.plan_window(plan, *id, false);
        l.send_plan(&w);
    }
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
    let (mut l, plan) = trotting_loop(config, seed);
    l.watch_for_fall();
    let fallbacks_before = l.controller.qp().dense_fallbacks();
    let ticks = (seconds / l.controller.config().period_s()).round() as usize;
    let mut problems = Vec::with_capacity(ticks);
    let mut id = 1;
    for _ in 0..ticks {
        step_streaming(&mut l, &plan, &mut id);
        problems.push(l.controller.qp().last_problem().expect("the full-acceleration QP was formulated"));
    }
    RecordedTrot { problems, dense_fallbacks: l.controller.qp().dense_fallbacks() - fallbacks_before, fell: l.fell() }
}
