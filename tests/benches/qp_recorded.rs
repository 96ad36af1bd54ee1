//! QP solve time of both solvers on the same recorded problems (issue 6, acceptance 5): every
//! tick's whole-body QP over 5 s of the 0.45 m/s trot of `cairn_lockstep::trot` (the controller
//! running the dense solver, so that each copy carries the working set that tick started from),
//! then, on those copies:
//! - clarabel set up afresh for every problem (issue 6's reference path), at the controller's
//!   settings (`solver_tolerance` etc.);
//! - clarabel kept between problems in tick order, one solver per sparsity pattern, its data
//!   overwritten (`solver_reuse_setup`, the controller's clarabel path);
//! - the dense active-set solver from the recorded warm start (the controller's dense path);
//! - the dense solver cold (all variables free).
//!
//! The median and p99 come from timing every problem once per round, solvers interleaved round
//! by round, so that load from other builds on the machine falls on each alike; criterion then
//! times each solver cycling through the problems. Only the solve is timed (for clarabel: the
//! CSC conversion, setup or data update, and solve), not the formulation.
//!
//! `cargo bench -p cairn-tests --bench qp_recorded`


use std::time::{Duration, Instant};

use cairn_controller::dense_qp::{BoundState, DenseQp, RecordedQp};
use cairn_controller::inverse_dynamics_qp::{ClarabelSolvers, InverseDynamicsQpConfig, QpSolver};
use cairn_lockstep::closed_loop::{controller_config, seed};
use criterion::{black_box, Criterion};

const ROUNDS: usize = 5;
const NAMES: [&str; 4] = ["clarabel_fresh_setup", "clarabel_kept_setup", "dense_warm", "dense_cold"];

/// The four solvers, each solving one recorded problem; failures counted.
struct Solvers {
    fresh: ClarabelSolvers,
    kept: ClarabelSolvers,
    dense: DenseQp,
    cold: Vec<BoundState>,
    failures: [usize; 4],
    iterations: [u64; 4],
}

impl Solvers {
    fn new(config: &InverseDynamicsQpConfig, n_max: usize, m_max: usize) -> Self {
        let clarabel = |reuse| ClarabelSolvers::new(config.solver_tolerance, config.solver_max_iterations, config.solver_iterative_refinement, reuse);
        Self {
            fresh: clarabel(false),
            kept: clarabel(true),
            dense: DenseQp::new(n_max, m_max, config.dense_solver_settings()),
            cold: vec![BoundState::Free; n_max],
            failures: [0; 4],
            iterations: [0; 4],
        }
    }

    fn solve(&mut self, solver: usize, qp: &RecordedQp) {
        let iterations = match solver {
            0 | 1 => {
                let clarabel = if solver == 0 { &mut self.fresh } else { &mut self.kept };
                clarabel.solve_recorded(qp).map(|s| s.iterations).ok()
            }
            _ => {
                let start = if solver == 2 { &qp.warm_start[..] } else { &self.cold[..qp.n()] };
                self.dense.solve(&qp.problem(), start).map(|r| r.iterations).ok()
            }
        };
        match iterations {
            Some(i) => self.iterations[solver] += u64::from(i),
            None => self.failures[solver] += 1,
        }
        black_box(&self.dense);
    }
}

fn main() {
    let mut config = controller_config();
    config.inverse_dynamics_qp.solver = QpSolver::DenseActiveSet;
    let qp_config = config.inverse_dynamics_qp.clone();
    let trot = cairn_lockstep::trot::record_trot(config, seed(), 5.0);
    let problems = trot.problems;
    let n_max = problems.iter().map(|p| p.n()).max().unwrap_or(0);
    let m_max = problems.iter().map(|p| p.n_eq()).max().unwrap_or(0);
    eprintln!("{} recorded QPs (n <= {n_max}, n_eq <= {m_max}); the controller fell back to clarabel on {} ticks; fell {}", problems.len(), trot.dense_fallbacks, trot.fell);

    let mut solvers = Solvers::new(&qp_config, n_max, m_max);
    let mut times: [Vec<f64>; 4] = Default::default();
    for _ in 0..ROUNDS {
        for (solver, t) in times.iter_mut().enumerate() {
            for qp in &problems {
                let start = Instant::now();
                solvers.solve(solver, qp);
                t.push(start.elapsed().as_secs_f64() * 1e6);
            }
        }
    }
    let mut medians = [0.0; 4];
    let mut p99s = [0.0; 4];
    for (solver, t) in times.iter_mut().enumerate() {
        t.sort_by(|a, b| a.total_cmp(b));
        let at = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
        (medians[solver], p99s[solver]) = (at(0.5), at(0.99));
        let solves = t.len() - solvers.failures[solver];
        eprintln!(
            "{}: {} solves, median {:.1} us, p99 {:.1} us, max {:.1} us; {:.2} iterations on average, {} failures",
            NAMES[solver],
            t.len(),
            at(0.5),
            at(0.99),
            at(1.0),
            solvers.iterations[solver] as f64 / solves.max(1) as f64,
            solvers.failures[solver]
        );
    }
    for (k, reference) in NAMES[..2].iter().enumerate() {
        eprintln!(
            "{reference} / dense_warm: median {:.1}x, p99 {:.1}x; / dense_cold: median {:.1}x, p99 {:.1}x",
            medians[k] / medians[2],
            p99s[k] / p99s[2],
            medians[k] / medians[3],
            p99s[k] / p99s[3]
        );
    }

    let mut criterion = Criterion::default().configure_from_args();
    let mut group = criterion.benchmark_group("qp_recorded");
    group.measurement_time(Duration::from_secs(5)).sample_size(20);
    for (solver, name) in NAMES.iter().enumerate() {
        let mut next = 0;
        group.bench_function(*name, |b| {
            b.iter(|| {
                solvers.solve(solver, &problems[next]);
                next = (next + 1) % problems.len();
            })
        });
    }
    group.finish();
    criterion.final_summary();
}
