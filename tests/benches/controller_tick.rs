//! The whole controller tick (issue 6, acceptance 5) on the states of a real closed-loop run:
//! stand-up, standing, then trotting at 0.45 m/s, with the simulator and the driver's core in
//! lockstep (`cairn_lockstep::closed_loop`). Criterion times only `Controller::tick` (through
//! `iter_custom`: each sample advances the loop and sums the ticks' wall time), and the run's
//! own per-tick record gives the median and p99 of each phase. Run once with each QP solver
//! (`inverse_dynamics_qp.solver`), on the same trot.
//!
//! `cargo bench -p cairn-tests --bench controller_tick`


use std::time::Duration;

use cairn_controller::inverse_dynamics_qp::QpSolver;
use cairn_lockstep::closed_loop::{controller_config, seed};
use cairn_lockstep::trot::{step_streaming, trotting_loop};
use criterion::{criterion_group, criterion_main, Criterion};

fn percentiles(ns: &[u64]) -> (f64, f64, f64) {
    let mut t = ns.to_vec();
    t.sort_unstable();
    let at = |q: f64| t[((t.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
    (at(0.5), at(0.99), *t.last().unwrap() as f64 / 1e3)
}

fn controller_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller");
    g.measurement_time(Duration::from_secs(5)).sample_size(20);
    for (solver, name) in [(QpSolver::DenseActiveSet, "dense_active_set"), (QpSolver::Clarabel, "clarabel")] {
        let mut config = controller_config();
        config.inverse_dynamics_qp.solver = solver;
        let (mut l, mut streamer) = trotting_loop(config, seed());
        let stand = percentiles(&l.tick_ns[3000..]);
        eprintln!("{name}: running loop, standing: tick median {:.0} us, p99 {:.0} us, max {:.0} us ({} ticks)", stand.0, stand.1, stand.2, l.tick_ns.len() - 3000);
        l.tick_ns.clear();
        // The running loop's own record over 10 s of trotting.
        for _ in 0..10_000 {
            step_streaming(&mut l, &mut streamer);
        }
        let trot = percentiles(&l.tick_ns);
        eprintln!(
            "{name}: running loop, trotting 0.45 m/s: tick median {:.0} us, p99 {:.0} us, max {:.0} us ({} ticks); {:?}, {} dense fallbacks",
            trot.0,
            trot.1,
            trot.2,
            l.tick_ns.len(),
            l.controller.counters(),
            l.controller.qp().dense_fallbacks()
        );
        g.bench_function(format!("tick_trotting/{name}"), |b| {
            b.iter_custom(|iters| {
                let before = l.tick_ns.len();
                for _ in 0..iters {
                    step_streaming(&mut l, &mut streamer);
                }
                Duration::from_nanos(l.tick_ns[before..].iter().sum())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, controller_tick);
criterion_main!(benches);
