//! Clarabel, the QP's interior-point backend: the dense fallback of every failed dense tick, the
//! solver when configured, and the reference that tests and benches compare the dense solver
//! with.
//!
//! Owns the solver cache (with `solver_reuse_setup`, one solver kept per sparsity pattern and
//! cone set seen, up to [`KEPT_SOLVERS`], least recently used evicted: a tick whose pattern has
//! a kept solver only overwrites its data, skipping the ordering, symbolic factorisation and
//! allocation of a fresh setup), the conversion of the dense QP to clarabel's form (CSC
//! matrices without exact zeros, the bounds as rows, zero and non-negative cones), and the
//! mapping of clarabel's status to [`QpStatus`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolution, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DMatrixView};

use super::config::InverseDynamicsQpConfig;
use super::error::InverseDynamicsQpSolveError;
use super::io::InverseDynamicsQpOutput;
use super::status::QpStatus;
use super::matrices::QpMatrices;
use crate::dense_qp::{RecordedQp, RecordedQpSolution};

/// Solvers kept by [`ClarabelSolvers`]: a trot or an amble cycles through at most five contact
/// sets (each its own sparsity pattern), standing is one more.
const KEPT_SOLVERS: usize = 8;

/// Clarabel solvers for the whole-body QP: the settings and, with `solver_reuse_setup`, one
/// solver kept per sparsity pattern and cone set seen (a walk cycles through a few contact
/// sets), most recently used last.
pub struct ClarabelSolvers {
    settings: DefaultSettings<f64>,
    reuse_setup: bool,
    kept: Vec<KeptSolver>,
}

/// A clarabel solver with the sparsity (colptr, rowval) of P and A and the cones it was set up
/// with.
struct KeptSolver {
    solver: DefaultSolver<f64>,
    pattern_p: (Vec<usize>, Vec<usize>),
    pattern_a: (Vec<usize>, Vec<usize>),
    pattern_cones: Vec<SupportedConeT<f64>>,
}

impl std::fmt::Debug for ClarabelSolvers {
    // clarabel's solver has no Debug; show what identifies this one.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelSolvers").field("reuse_setup", &self.reuse_setup).field("solvers_kept", &self.kept.len()).finish_non_exhaustive()
    }
}

impl ClarabelSolvers {
    /// Clarabel with gap and feasibility tolerance `tolerance` (absolute and relative), at most
    /// `max_iterations`, iterative refinement of each KKT solve on or off; `reuse_setup` keeps
    /// a solver per sparsity pattern (off: a fresh setup every solve, issue 6's reference path).
    pub fn new(tolerance: f64, max_iterations: u32, iterative_refinement: bool, reuse_setup: bool) -> Self {
        let settings = DefaultSettings {
            verbose: false,
            max_iter: max_iterations,
            tol_gap_abs: tolerance,
            tol_gap_rel: tolerance,
            tol_feas: tolerance,
            tol_ktratio: tolerance.max(1e-6),
            equilibrate_enable: false,
            presolve_enable: false,
            iterative_refinement_enable: iterative_refinement,
            ..DefaultSettings::default()
        };
        Self { settings, reuse_setup, kept: Vec::with_capacity(KEPT_SOLVERS) }
    }

    /// Solves `qp` (a fresh setup unless a kept solver has its pattern), the constraints laid
    /// out as the tick lays them out: the equalities, then a pair of rows per variable bound.
    /// Allocates: for tests and benches.
    pub fn solve_recorded(&mut self, qp: &RecordedQp) -> Result<RecordedQpSolution, InverseDynamicsQpSolveError> {
        let (n, n_eq) = (qp.n(), qp.n_eq());
        let mut a = DMatrix::zeros(n_eq + 2 * n, n);
        a.rows_mut(0, n_eq).copy_from(&qp.a);
        let mut b = Vec::with_capacity(n_eq + 2 * n);
        b.extend_from_slice(&qp.b);
        let m = write_box_rows(&mut a, &mut b, n_eq, &qp.lower, &qp.upper);
        let mut cones = Vec::with_capacity(2);
        fill_cones(&mut cones, n_eq, m);
        let mut p_csc = empty_csc(n, n * n);
        let mut a_csc = empty_csc(n, m * n);
        dense_to_csc(qp.p.as_view(), true, &mut p_csc);
        dense_to_csc(a.as_view(), false, &mut a_csc);
        let (solution, _) = self.solve(&p_csc, &qp.q, &a_csc, &b, &cones)?;
        let status = QpStatus::from(solution.status);
        if !status.is_usable() {
            return Err(InverseDynamicsQpSolveError::NotSolved { status });
        }
        Ok(RecordedQpSolution { x: solution.x.clone(), objective: qp.objective(&solution.x), iterations: solution.iterations })
    }

    /// Solves `min 0.5 x^T P x + q^T x` s.t. `A x + s = b`, `s` in `cones` (`p` upper
    /// triangle) with a kept solver of the same pattern if there is one, else a fresh setup.
    /// Returns clarabel's solution (any status) and whether the setup was fresh.
    // `Vec`s: clarabel's `update_q` and `update_b` take sized types only.
    #[allow(clippy::ptr_arg)]
    fn solve(
        &mut self,
        p: &CscMatrix<f64>,
        q: &Vec<f64>,
        a: &CscMatrix<f64>,
        b: &Vec<f64>,
        cones: &[SupportedConeT<f64>],
    ) -> Result<(&DefaultSolution<f64>, bool), InverseDynamicsQpSolveError> {
        let kept = if self.reuse_setup {
            self.kept.iter().position(|k| {
                k.pattern_p.0 == p.colptr && k.pattern_p.1 == p.rowval && k.pattern_a.0 == a.colptr && k.pattern_a.1 == a.rowval && k.pattern_cones == cones
            })
        } else {
            None
        };
        if let Some(i) = kept {
            // Same sparsity: overwrite the values, keep the ordering and symbolic factor.
            let solver = &mut self.kept[i].solver;
            let update = |e: clarabel::solver::DataUpdateError| InverseDynamicsQpSolveError::SolverSetup { message: e.to_string() };
            solver.update_P(&p.nzval).map_err(update)?;
            solver.update_q(q).map_err(update)?;
            solver.update_A(&a.nzval).map_err(update)?;
            solver.update_b(b).map_err(update)?;
            // Most recently used last: the first is the one to evict.
            let k = self.kept.remove(i);
            self.kept.push(k);
        } else {
            let solver = DefaultSolver::new(p, q, a, b, cones, self.settings.clone()).map_err(|e| InverseDynamicsQpSolveError::SolverSetup { message: e.to_string() })?;
            if (!self.reuse_setup || self.kept.len() == KEPT_SOLVERS) && !self.kept.is_empty() {
                self.kept.remove(0);
            }
            self.kept.push(KeptSolver {
                solver,
                pattern_p: (p.colptr.clone(), p.rowval.clone()),
                pattern_a: (a.colptr.clone(), a.rowval.clone()),
                pattern_cones: cones.to_vec(),
            });
        }
        let Some(solver) = self.kept.last_mut().map(|k| &mut k.solver) else {
            return Err(InverseDynamicsQpSolveError::NotSolved { status: QpStatus::Unsolved });
        };
        solver.solve();
        Ok((&solver.solution, kept.is_none()))
    }
}

impl From<SolverStatus> for QpStatus {
    fn from(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Unsolved => QpStatus::Unsolved,
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => QpStatus::DualInfeasible,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            _ => QpStatus::NumericalTrouble,
        }
    }
}

/// Clarabel on the tick's QP: the solvers and the CSC and cone buffers, sized once.
pub(super) struct ClarabelBackend {
    pub solvers: ClarabelSolvers,
    p_csc: CscMatrix<f64>,
    a_csc: CscMatrix<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl ClarabelBackend {
    /// Buffers for up to `n_max` variables and `m_max` rows (general and bound rows).
    pub fn new(config: &InverseDynamicsQpConfig, n_max: usize, m_max: usize) -> Self {
        let c = config;
        Self {
            solvers: ClarabelSolvers::new(c.solver_tolerance, c.solver_max_iterations, c.solver_iterative_refinement, c.solver_reuse_setup),
            p_csc: empty_csc(n_max, n_max * n_max),
            a_csc: empty_csc(n_max, m_max * n_max),
            cones: Vec::with_capacity(2),
        }
    }

    /// Solves the formulated QP `qp` (kept or fresh setup); on a usable solution it is in `x`.
    /// Writes `status`, `iterations` and `fresh_setup` of `out` either way. The bounds become
    /// constraint rows (after the general rows) only here: the dense solver takes them as
    /// bounds, and a dense tick need not write them.
    pub fn solve(&mut self, qp: &mut QpMatrices, out: &mut InverseDynamicsQpOutput, x: &mut [f64]) -> Result<(), InverseDynamicsQpSolveError> {
        let n = qp.n;
        qp.b.truncate(qp.m_general);
        let m = write_box_rows(&mut qp.a, &mut qp.b, qp.m_general, &qp.lower[..n], &qp.upper[..n]);
        fill_cones(&mut self.cones, qp.n_eq, m);
        // Dense P (upper triangle) and A to CSC, dropping exact zeros.
        dense_to_csc(qp.p.view((0, 0), (n, n)), true, &mut self.p_csc);
        dense_to_csc(qp.a.view((0, 0), (m, n)), false, &mut self.a_csc);
        let (solution, fresh) = self.solvers.solve(&self.p_csc, &qp.q, &self.a_csc, &qp.b, &self.cones)?;
        let status = QpStatus::from(solution.status);
        out.fresh_setup = fresh;
        out.status = status;
        out.iterations = solution.iterations;
        if !status.is_usable() || solution.x.iter().any(|v| !v.is_finite()) {
            return Err(InverseDynamicsQpSolveError::NotSolved { status });
        }
        x[..n].copy_from_slice(&solution.x);
        Ok(())
    }
}

/// Writes the box `lower <= x <= upper` as rows `x_c <= upper_c`, `-x_c <= -lower_c` (c in
/// order, each pair in that order) of `A x + s = b` from row `row` on; returns the row after.
fn write_box_rows(a: &mut DMatrix<f64>, b: &mut Vec<f64>, mut row: usize, lower: &[f64], upper: &[f64]) -> usize {
    let n = lower.len();
    for c in 0..n {
        for (sign, bound) in [(1.0, upper[c]), (-1.0, -lower[c])] {
            for k in 0..n {
                a[(row, k)] = 0.0;
            }
            a[(row, c)] = sign;
            b.push(bound);
            row += 1;
        }
    }
    row
}

/// The cones of `m` constraint rows, the first `n_eq` equalities, the rest inequalities.
fn fill_cones(cones: &mut Vec<SupportedConeT<f64>>, n_eq: usize, m: usize) {
    cones.clear();
    if n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(n_eq));
    }
    cones.push(SupportedConeT::NonnegativeConeT(m - n_eq));
}

/// `dense` to CSC in `csc` (its upper triangle only if `upper`), dropping exact zeros; reuses
/// `csc`'s buffers.
fn dense_to_csc(dense: DMatrixView<f64>, upper: bool, csc: &mut CscMatrix<f64>) {
    csc.m = dense.nrows();
    csc.n = dense.ncols();
    csc.colptr.clear();
    csc.rowval.clear();
    csc.nzval.clear();
    csc.colptr.push(0);
    for c in 0..dense.ncols() {
        let rows = if upper { (c + 1).min(dense.nrows()) } else { dense.nrows() };
        for r in 0..rows {
            let v = dense[(r, c)];
            if v != 0.0 {
                csc.rowval.push(r);
                csc.nzval.push(v);
            }
        }
        csc.colptr.push(csc.rowval.len());
    }
}

/// An empty 0 x 0 CSC matrix with room for `cols` columns and `nnz` entries, so that refilling
/// it every tick does not reallocate.
fn empty_csc(cols: usize, nnz: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(cols + 1);
    colptr.push(0);
    CscMatrix::new(0, 0, colptr, Vec::with_capacity(nnz), Vec::with_capacity(nnz))
}

#[cfg(test)]
mod tests {
    //! The dense solver against clarabel as the reference, on problems built here (the
    //! whole-body QPs of a trot are compared in tests/tests/lockstep/qp_solvers_agree.rs of cairn-tests).

    use super::*;
    use crate::dense_qp::{BoundState, DenseQp, DenseQpSettings, DenseQpSolveError};

    const SETTINGS: DenseQpSettings = DenseQpSettings { max_iterations: 100, tolerance: 1e-9 };

    /// splitmix64: a seeded, dependency-free source for the random problems.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }


    #[test]
    fn random_positive_definite_problems_reach_clarabels_optimum() {
        // 300 problems, n from 2 to 34, up to min(n - 1, 18) equalities, a feasible point
        // inside the box by construction; clarabel at 1e-10 with iterative refinement is the
        // reference. Harder than the whole-body QP (dense random P, |q| large against narrow
        // boxes: 4.7 active bounds per problem). Measured: worst x difference 3.3e-7 of the
        // solution's size, objective 4.5e-11 relative, at most 14 iterations; 5 of 300 end in
        // an error (cycling), which the controller would hand to clarabel. Errors are allowed,
        // wrong answers are not.
        let mut rng = Rng(7);
        let mut reference = ClarabelSolvers::new(1e-10, 200, true, false);
        let (mut worst_x, mut worst_f, mut failures, mut max_iterations, mut active) = (0.0f64, 0.0f64, 0, 0, 0);
        let problems = 300;
        for _ in 0..problems {
            let n = 2 + (rng.next() * 33.0) as usize;
            let m = ((rng.next() * n.min(19) as f64) as usize).min(n - 1);
            let b_mat = DMatrix::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
            let p = &b_mat * b_mat.transpose() + DMatrix::identity(n, n) * 1e-2;
            let q: Vec<f64> = (0..n).map(|_| rng.uniform(-5.0, 5.0)).collect();
            let a = DMatrix::from_fn(m, n, |_, _| rng.uniform(-1.0, 1.0));
            let lower: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 0.0)).collect();
            let upper: Vec<f64> = (0..n).map(|_| rng.uniform(0.1, 2.0)).collect();
            let inside: Vec<f64> = (0..n).map(|i| lower[i] + (upper[i] - lower[i]) * rng.uniform(0.1, 0.9)).collect();
            let b = (0..m).map(|r| (0..n).map(|c| a[(r, c)] * inside[c]).sum()).collect();
            let problem = RecordedQp { p, q, a, b, lower, upper, warm_start: vec![BoundState::Free; n] };
            let clarabel = reference.solve_recorded(&problem).expect("clarabel solves a feasible strictly convex QP");
            let mut solver = DenseQp::new(n, m, SETTINGS);
            match problem.solve_dense(&mut solver, &problem.warm_start) {
                Ok((dense, report)) => {
                    let scale = 1.0 + clarabel.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let dx = dense.x.iter().zip(&clarabel.x).fold(0.0f64, |a, (d, c)| a.max((d - c).abs())) / scale;
                    let df = (dense.objective - clarabel.objective).abs() / (1.0 + clarabel.objective.abs());
                    worst_x = worst_x.max(dx);
                    worst_f = worst_f.max(df);
                    max_iterations = max_iterations.max(report.iterations);
                    active += solver.working_set().iter().filter(|s| **s != BoundState::Free).count();
                    assert!(dx < 1e-6 && df < 1e-9, "n {n} m {m}: x differs by {dx:e} (relative), objective by {df:e}");
                    // The dense optimum is at least as good as the interior point's.
                    assert!(dense.objective <= clarabel.objective + 1e-9 * (1.0 + clarabel.objective.abs()));
                }
                Err(e @ (DenseQpSolveError::Cycling { .. } | DenseQpSolveError::MaxIterations { .. })) => {
                    eprintln!("n {n} m {m}: {e}");
                    failures += 1;
                }
                Err(e) => panic!("n {n} m {m}: {e}"),
            }
        }
        eprintln!(
            "random QPs: {problems}, worst relative x difference {worst_x:.1e}, objective {worst_f:.1e}, most iterations {max_iterations}, {active} active bounds in all, {failures} cycling or capped"
        );
        assert!(active > problems, "the bounds bind: {active} active in {problems} problems");
        assert!(failures * 100 <= 3 * problems, "{failures} of {problems} did not converge");
    }

    #[test]
    fn a_problem_on_which_block_changes_cycle_is_solved_one_change_at_a_time() {
        // Found by a random search over small integer problems (prototype of this method:
        // 1.4 % of them need the switch): the block changes bring a working set back on the
        // fourth solve; one change at a time then reaches clarabel's optimum.
        let p = RecordedQp::from_rows(
            &[&[27.0, 2.0, 14.0, -9.0], &[2.0, 20.0, -1.0, 13.0], &[14.0, -1.0, 14.0, -2.0], &[-9.0, 13.0, -2.0, 19.0]],
            &[-3.0, -6.0, -7.0, 3.0],
            &[&[-2.0, -1.0, -1.0, 0.0]],
            &[2.0],
            &[-1.0; 4],
            &[1.0; 4],
        );
        let (dense, report) = p.solve_dense(&mut DenseQp::new(4, 1, SETTINGS), &p.warm_start).unwrap();
        let x = dense.x;
        let reference = ClarabelSolvers::new(1e-10, 200, true, false).solve_recorded(&p).unwrap();
        eprintln!("block-cycling example: {report:?}, x {x:?}, clarabel {:?}", reference.x);
        assert!(report.one_at_a_time > 0, "{report:?}");
        assert!(x.iter().zip(&reference.x).all(|(d, c)| (d - c).abs() < 1e-8), "{x:?} vs {:?}", reference.x);
    }
}
