//! The dense active-set solver against clarabel on the whole-body QPs of a closed-loop trot
//! (issue 6, acceptance 5: "verified against clarabel on recorded QPs to the same optimum within
//! a stated tolerance").
//!
//! The controller runs with `solver = "dense_active_set"`; every tick's QP over 4 s from the walk
//! request (0.5 s of standing, then the 0.45 m/s trot of `cairn_lockstep::trot`) is copied. Each copy
//! is solved again with clarabel set up afresh at 1e-9 (iterative refinement on) and with the
//! dense solver, from the working set the controller started from on that tick (which repeats
//! the tick's solve) and cold.
//!
//! Agreement, with `f` the objective and `dx = x_dense - x_clarabel`:
//! - `(f_clarabel - f_dense) / max(1, |f_clarabel|)` in `[-DENSE_SLACK, 1e-9]`: the dense
//!   optimum is no worse than clarabel's beyond the dense solver's stopping tolerance, and no
//!   better than clarabel's own tolerance allows;
//! - `0.5 dx^T P dx <= f_clarabel - f_dense + DENSE_SLACK |f_clarabel|`: for a strictly convex
//!   QP the objective excess of any feasible point bounds its P-distance to the optimum, so
//!   clarabel's point lies where its excess says if the dense point is the optimum (`f` is
//!   about 6e5 here);
//! - `max |dx| / max(1, max |x_clarabel|) < 0.05`. The x difference is clarabel's: its
//!   interior point stays off bounds that are active, in directions with curvature down to the
//!   force regularisation (1.1e-5), and it shrinks as clarabel's tolerance tightens (checked
//!   on the worst tick: ten times smaller at 1e-12).
//!
//! Measured 2026-12-12 (seed 1, 4000 QPs): worst objective difference 4.2e-10, worst
//! `max |dx|` 1.67e-2 (tick 854: a force basis magnitude clarabel holds at 1.7 N that the
//! dense optimum has at its bound, 0), P-distance within the excess everywhere; the dense
//! solver's KKT residuals below 2.6e-9 (N, on rows of size up to 1e3).


use cairn_controller::dense_qp::{BoundState, DenseQp, RecordedQp, RecordedQpSolution};
use cairn_controller::inverse_dynamics_qp::{ClarabelSolvers, QpSolver};
use cairn_lockstep::closed_loop::{controller_config, seed};
use cairn_lockstep::trot::record_trot;

/// How much worse than clarabel's the dense objective may be, relative: the dense solver stops
/// at its KKT tolerance, not at the exact optimum. Measured 2026-12-17 on the trot with rolling
/// feet in the estimator: 4.1e-11 at one tick of 4 000 (tick 3249), every other within rounding.
const DENSE_SLACK: f64 = 1e-10;

/// How a dense solution compares with a clarabel one.
struct Agreement {
    objective: f64,
    p_distance_excess: f64,
    x: f64,
}

fn agreement(qp: &RecordedQp, dense: &RecordedQpSolution, clarabel: &RecordedQpSolution) -> Agreement {
    let n = qp.n();
    let dx: Vec<f64> = dense.x.iter().zip(&clarabel.x).map(|(d, c)| d - c).collect();
    let energy = 0.5 * (0..n).map(|i| dx[i] * (0..n).map(|j| qp.p[(i, j)] * dx[j]).sum::<f64>()).sum::<f64>();
    let scale = clarabel.objective.abs().max(1.0);
    let excess = clarabel.objective - dense.objective;
    Agreement {
        objective: excess / scale,
        p_distance_excess: (energy - excess) / scale,
        x: dx.iter().fold(0.0f64, |a, d| a.max(d.abs())) / clarabel.x.iter().fold(1.0f64, |a, v| a.max(v.abs())),
    }
}

#[test]
fn the_dense_solver_reaches_clarabels_optimum_on_every_qp_of_a_trot() {
    let mut config = controller_config();
    config.inverse_dynamics_qp.solver = QpSolver::DenseActiveSet;
    let settings = config.inverse_dynamics_qp.dense_solver_settings();
    let trot = record_trot(config, seed(), 4.0);
    assert!(!trot.fell, "the trot is walked");
    let problems = &trot.problems;
    let n_max = problems.iter().map(|p| p.n()).max().unwrap_or(0);
    let m_max = problems.iter().map(|p| p.n_eq()).max().unwrap_or(0);
    let mut reference = ClarabelSolvers::new(1e-9, 200, true, false);
    let mut dense = DenseQp::new(n_max, m_max, settings);
    let cold_start = vec![BoundState::Free; n_max];
    let (mut worst_f, mut worst_excess, mut worst_x, mut worst_tick, mut worst_kkt) = (0.0f64, f64::NEG_INFINITY, 0.0f64, 0, 0.0f64);
    let mut iterations = [vec![], vec![]];
    let mut failures = [vec![], vec![]];
    let mut active = 0usize;
    for (tick, qp) in problems.iter().enumerate() {
        let clarabel = reference.solve_recorded(qp).unwrap_or_else(|e| panic!("tick {tick}: clarabel: {e}"));
        for (k, start) in [&qp.warm_start[..], &cold_start[..qp.n()]].into_iter().enumerate() {
            let (solution, report) = match qp.solve_dense(&mut dense, start) {
                Ok(solved) => solved,
                Err(e) => {
                    failures[k].push(format!("tick {tick}: {e}"));
                    continue;
                }
            };
            iterations[k].push(solution.iterations);
            if k == 0 {
                active += dense.working_set().iter().filter(|s| **s != BoundState::Free).count();
            }
            let a = agreement(qp, &solution, &clarabel);
            assert!((-DENSE_SLACK..=1e-9).contains(&a.objective), "tick {tick}: relative objective difference {:e}", a.objective);
            assert!(a.p_distance_excess <= DENSE_SLACK, "tick {tick}: clarabel's point is {:e} (relative) further from the dense one than its excess allows", a.p_distance_excess);
            assert!(a.x < 0.05, "tick {tick}: x differs by {:e} of its size", a.x);
            worst_f = worst_f.max(a.objective.abs());
            worst_excess = worst_excess.max(a.p_distance_excess);
            if a.x > worst_x {
                (worst_x, worst_tick) = (a.x, tick);
            }
            worst_kkt = worst_kkt.max(report.residuals.stationarity).max(report.residuals.equality).max(report.residuals.bound);
        }
    }
    // The worst x difference is clarabel's: tightened, it comes to the dense optimum.
    let qp = &problems[worst_tick];
    let tight = ClarabelSolvers::new(1e-12, 200, true, false).solve_recorded(qp).expect("clarabel at 1e-12");
    let (dense_worst, _) = qp.solve_dense(&mut dense, &qp.warm_start).expect("solved above");
    let tightened = agreement(qp, &dense_worst, &tight).x;

    let histogram = |its: &[u32]| {
        let most = its.iter().copied().max().unwrap_or(0);
        (1..=most).map(|i| (i, its.iter().filter(|&&x| x == i).count())).filter(|(_, c)| *c > 0).collect::<Vec<_>>()
    };
    eprintln!(
        "{} QPs (n <= {n_max}, n_eq <= {m_max}), {active} active bounds at the warm-started optima; worst relative objective difference {worst_f:.2e}, worst P-distance excess {worst_excess:.2e}, worst max |dx| / max(1, max |x|) {worst_x:.2e} (tick {worst_tick}; {tightened:.2e} against clarabel at 1e-12), worst dense KKT residual {worst_kkt:.2e}",
        problems.len()
    );
    eprintln!("dense iterations (iterations, QPs): warm {:?}; cold {:?}", histogram(&iterations[0]), histogram(&iterations[1]));
    eprintln!("dense failures: warm {:?}; cold {:?}; the controller fell back to clarabel on {} ticks", failures[0], failures[1], trot.dense_fallbacks);
    assert!(tightened < 0.1 * worst_x, "tightening clarabel brings it to the dense optimum: {worst_x:e} -> {tightened:e}");
    // Measured: 1 warm and 1 cold failure (tick 850, a touchdown: the working set cycles), 1
    // fallback in 4000 ticks.
    let limit = problems.len() / 200;
    assert!(failures[0].len() <= limit && trot.dense_fallbacks as usize <= limit, "at most 0.5 % of the ticks fall back");
}
