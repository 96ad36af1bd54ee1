//! The whole controller tick in the closed loop: a tick allocates nothing (the 1 kHz loop's
//! rule), and a tick is a function of the controller's inputs alone (a replay of them into a
//! fresh controller gives the same commands, byte for byte).
//!
//! The allocation count is per thread (`cairn_alloc_counter`, the test binary's global
//! allocator), of `Controller::tick` only, so the tests running beside it do not count. The one
//! allocating step a tick may take is clarabel's setup when the dense QP solver falls back to it
//! (`InverseDynamicsQp::dense_fallbacks` counts those ticks); every other tick must allocate
//! nothing.


use cairn_controller::controller::{Controller, ControllerInput, ControllerOutput};
use cairn_controller::inverse_dynamics_qp::QpSolver;
use cairn_controller::modes::Mode;
use cairn_sim::course::Course;
use cairn_alloc_counter::allocations_in;
use cairn_lockstep::closed_loop::{controller_config, llama, sim_config, ClosedLoop, RecordedInput};
use cairn_lockstep::drive::{squares_around_stance, Footholds};
use cairn_lockstep::trot::{start_trot, step_streaming, trotting_loop};

/// Seconds of trot after the walk request, with a lateral push halfway (step adjustment and
/// speed-up at work), as in the scratch fingerprint run that seeds 1-3 walk through.
const TROT_S: f64 = 6.0;
const PUSH_N: [f64; 3] = [0.0, 300.0, 0.0];
const PUSH_S: f64 = 0.1;

#[test]
fn a_whole_tick_while_trotting_allocates_nothing_but_a_qp_fallback_to_clarabel() {
    // The count is live: a zero below is a measurement, not a counter that never moves.
    assert_eq!(allocations_in(|| drop(std::hint::black_box(Vec::<u8>::with_capacity(8)))), 1, "the counting allocator is installed");
    let config = controller_config();
    assert_eq!(config.inverse_dynamics_qp.solver, QpSolver::DenseActiveSet, "the shipped solver is the dense one (clarabel allocates every tick)");
    let (mut l, mut streamer) = trotting_loop(config, 1);
    l.watch_for_fall();
    let ticks = (TROT_S / l.controller.config().period_s()).round() as usize;
    let (mut checked, mut fallbacks, mut allocating) = (0usize, 0usize, Vec::new());
    for k in 0..ticks {
        let before = l.controller.qp().dense_fallbacks();
        step_streaming(&mut l, &mut streamer);
        if k == ticks / 2 {
            l.sim.push_base(PUSH_N, PUSH_S).expect("push");
        }
        if l.controller.qp().dense_fallbacks() > before {
            fallbacks += 1;
            continue;
        }
        assert_eq!(l.controller.mode(), Mode::Walk);
        checked += 1;
        if l.tick_allocations > 0 {
            allocating.push((k, l.tick_allocations));
        }
    }
    eprintln!("whole-tick allocations: {checked} trotting ticks checked, {fallbacks} QP fallbacks to clarabel excused, {} allocating", allocating.len());
    assert!(!l.fell(), "the trot and the push are walked through");
    assert!(checked > ticks / 2, "most ticks are checked ({checked} of {ticks})");
    assert!(allocating.is_empty(), "{} ticks allocated without a QP fallback; the first (tick, allocations): {:?}", allocating.len(), &allocating[..allocating.len().min(10)]);
}

/// Replays `recording` into a fresh controller: the ticks whose command differs from the
/// recorded one in any byte, and the number of ticks replayed.
fn replay(recording: &[RecordedInput]) -> (Vec<usize>, usize) {
    let mut c = Controller::new(&llama(), controller_config()).expect("controller builds");
    let mut out = ControllerOutput::default();
    let (mut differ, mut ticks) = (Vec::new(), 0);
    for input in recording {
        match input {
            RecordedInput::Mode { kind, now_ns } => {
                c.request_mode(*kind, *now_ns);
            }
            RecordedInput::Plan { plan, regions, now_ns } => c.set_plan(plan, regions.as_deref(), *now_ns).expect("the recorded plan was accepted"),
            RecordedInput::Tick { now_ns, joint_state, imu, command } => {
                c.tick(&ControllerInput { now_ns: *now_ns, joint_state, imu }, &mut out);
                if bytemuck::bytes_of(&out.command) != bytemuck::bytes_of(command) {
                    differ.push(ticks);
                }
                ticks += 1;
            }
        }
    }
    (differ, ticks)
}

#[test]
fn a_recorded_run_replayed_into_a_fresh_controller_gives_the_recorded_commands_bytewise() {
    let mut l = ClosedLoop::new(&Course::flat(1.0), sim_config(2), controller_config());
    l.record_inputs();
    let mut streamer = start_trot(&mut l, |l, drive| {
        drive.footholds = Footholds::Regions;
        // Each leg's steps on a region 10 m wide around it: the plans carry regions, and the
        // adjustment stays as free as without them.
        l.regions = Some(squares_around_stance(l, 5.0));
    });
    l.watch_for_fall();
    let ticks = (TROT_S / l.controller.config().period_s()).round() as usize;
    for k in 0..ticks {
        step_streaming(&mut l, &mut streamer);
        if k == ticks / 2 {
            l.sim.push_base(PUSH_N, PUSH_S).expect("push");
        }
    }
    assert!(!l.fell());
    let mut recording = l.recording.take().expect("recorded");
    let plans = recording.iter().filter(|r| matches!(r, RecordedInput::Plan { regions: Some(_), .. })).count();
    let (differ, replayed) = replay(&recording);
    eprintln!("replay: {replayed} ticks and {plans} plans with regions replayed, {} commands differ", differ.len());
    // The planner sends a window only when it changed: a few plans over 10 s of trot.
    assert!(replayed > 10_000 && plans >= 3, "the whole run is replayed: {replayed} ticks, {plans} plans");
    assert!(differ.is_empty(), "ticks whose command differs: {:?}", &differ[..differ.len().min(10)]);
    // The comparison has teeth: one joint position a microradian off while trotting changes
    // the command of that tick.
    let changed = replayed - ticks / 4;
    let mut tick = 0;
    for r in &mut recording {
        if let RecordedInput::Tick { joint_state, .. } = r {
            if tick == changed {
                joint_state.q_rad[0] += 1e-6;
            }
            tick += 1;
        }
    }
    let (differ, _) = replay(&recording);
    eprintln!("replay with one joint position 1 urad off at tick {changed}: {} commands differ, the first at tick {:?}", differ.len(), differ.first());
    assert_eq!(differ.first(), Some(&changed), "a changed input changes the command of its tick");
}
