//! The whole controller tick (issue 6, acceptance 5) on the states of a real closed-loop run:
//! stand-up, standing, then trotting at 0.45 m/s, with the simulator and the driver's core in
//! lockstep (`tests/common/closed_loop.rs`). Criterion times only `Controller::tick` (through
//! `iter_custom`: each sample advances the loop and sums the ticks' wall time), and the run's
//! own per-tick record gives the median and p99 of each phase.
//!
//! `cargo bench -p cairn-tests --bench controller_tick`

#[path = "../tests/common/closed_loop.rs"]
#[allow(dead_code)]
mod closed_loop;
#[path = "../tests/common/gait.rs"]
#[allow(dead_code)]
mod gait;

use std::time::Duration;

use cairn_sim::course::Course;
use closed_loop::{controller_config, seed, sim_config, ClosedLoop};
use criterion::{criterion_group, criterion_main, Criterion};
use gait::{Gait, GaitPlan};
use shared_types::OperatorModeKind;

fn percentiles(ns: &[u64]) -> (f64, f64, f64) {
    let mut t = ns.to_vec();
    t.sort_unstable();
    let at = |q: f64| t[((t.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
    (at(0.5), at(0.99), *t.last().unwrap() as f64 / 1e3)
}

/// A loop standing, then walking an endless trot; the tick record cleared.
fn trotting_loop() -> (ClosedLoop, GaitPlan) {
    let mut l = ClosedLoop::new(&Course::flat(1.0), sim_config(seed()), controller_config());
    l.run_for(0.5, |_| {});
    l.request(OperatorModeKind::StandUp);
    l.run_for(4.0, |_| {});
    let stand = percentiles(&l.tick_ns[3000..]);
    eprintln!("running loop, standing: tick median {:.0} us, p99 {:.0} us, max {:.0} us ({} ticks)", stand.0, stand.1, stand.2, l.tick_ns.len() - 3000);
    let est = *l.controller.estimate().expect("standing");
    l.request(OperatorModeKind::Walk);
    let plan = GaitPlan {
        gait: Gait::Trot,
        cycle_s: 0.8,
        swing_s: 0.35,
        speed_m_s: 0.45,
        ramp_s: 2.0,
        start_s: l.now_s() + 0.5,
        distance_m: 1e3,
        duration_s: f64::INFINITY,
        feet_world: est.foot_position_world_m,
        step_adjustment: true,
        region_per_leg: false,
    };
    l.send_plan(&plan.window(1, l.now_s()));
    l.tick_ns.clear();
    (l, plan)
}

fn step_streaming(l: &mut ClosedLoop, plan: &GaitPlan, id: &mut u64) {
    l.step();
    if l.sim.time_ns().is_multiple_of(1_000_000_000) {
        *id += 1;
        let w = plan.window(*id, l.now_s());
        l.send_plan(&w);
    }
}

fn controller_tick(c: &mut Criterion) {
    let (mut l, plan) = trotting_loop();
    let mut id = 1;
    // The running loop's own record over 10 s of trotting.
    for _ in 0..10_000 {
        step_streaming(&mut l, &plan, &mut id);
    }
    let trot = percentiles(&l.tick_ns);
    eprintln!("running loop, trotting 0.45 m/s: tick median {:.0} us, p99 {:.0} us, max {:.0} us ({} ticks); {:?}", trot.0, trot.1, trot.2, l.tick_ns.len(), l.controller.counters());
    let mut g = c.benchmark_group("controller");
    g.measurement_time(Duration::from_secs(5)).sample_size(20);
    g.bench_function("tick_trotting", |b| {
        b.iter_custom(|iters| {
            let before = l.tick_ns.len();
            for _ in 0..iters {
                step_streaming(&mut l, &plan, &mut id);
            }
            Duration::from_nanos(l.tick_ns[before..].iter().sum())
        })
    });
    g.finish();
}

criterion_group!(benches, controller_tick);
criterion_main!(benches);
