//! An owned copy of one box-and-equality QP (the whole-body QP of
//! [`crate::inverse_dynamics_qp`] as [`InverseDynamicsQp::last_problem`] copies it) and the
//! solves of it that tests and benches compare: clarabel, set up exactly as the tick sets it up
//! (the reference), and the dense active-set solver of [`crate::dense_qp`].
//!
//! Everything here allocates (the copy, clarabel's setup): it is for tests and benches, never
//! for the tick.
//!
//! [`InverseDynamicsQp::last_problem`]: crate::inverse_dynamics_qp::InverseDynamicsQp::last_problem

use nalgebra::DMatrix;

use crate::dense_qp::{BoundState, DenseQp, DenseQpProblem, DenseQpReport, DenseQpSolveError};
use crate::inverse_dynamics_qp::{dense_to_csc, empty_csc, fill_cones, write_box_rows, ClarabelSolvers, InverseDynamicsQpSolveError, QpStatus};

/// `minimise 0.5 x^T P x + q^T x` subject to `A x = b`, `lower <= x <= upper`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedQp {
    /// `P`, n x n, symmetric.
    pub p: DMatrix<f64>,
    /// `q`, n.
    pub q: Vec<f64>,
    /// `A`, n_eq x n.
    pub a: DMatrix<f64>,
    /// `b`, n_eq.
    pub b: Vec<f64>,
    /// Lower bounds, n.
    pub lower: Vec<f64>,
    /// Upper bounds, n.
    pub upper: Vec<f64>,
    /// The working set the dense solver started from on the recorded tick (all free when the
    /// tick used clarabel only): solving from it repeats the tick's dense solve.
    pub warm_start: Vec<BoundState>,
}

/// A solution of a [`RecordedQp`].
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedQpSolution {
    /// The primal solution, n.
    pub x: Vec<f64>,
    /// `0.5 x^T P x + q^T x`.
    pub objective: f64,
    /// The solver's iterations (interior-point or active-set).
    pub iterations: u32,
}

impl RecordedQp {
    /// Variables.
    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// Equality rows.
    pub fn n_eq(&self) -> usize {
        self.b.len()
    }

    /// The problem as the dense solver takes it (borrowed, no copy).
    pub fn problem(&self) -> DenseQpProblem<'_> {
        DenseQpProblem { p: self.p.as_view(), q: &self.q, a: self.a.as_view(), b: &self.b, lower: &self.lower, upper: &self.upper }
    }

    /// `0.5 x^T P x + q^T x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let n = self.n();
        let mut f = 0.0;
        for i in 0..n {
            let px: f64 = (0..n).map(|j| self.p[(i, j)] * x[j]).sum();
            f += x[i] * (0.5 * px + self.q[i]);
        }
        f
    }

    /// Solves with clarabel through `solvers` (a fresh setup unless they keep one of this
    /// pattern), the constraints laid out as the tick lays them out: the equalities, then a
    /// pair of rows per variable bound.
    pub fn solve_clarabel(&self, solvers: &mut ClarabelSolvers) -> Result<RecordedQpSolution, InverseDynamicsQpSolveError> {
        let (n, n_eq) = (self.n(), self.n_eq());
        let mut a = DMatrix::zeros(n_eq + 2 * n, n);
        a.rows_mut(0, n_eq).copy_from(&self.a);
        let mut b = Vec::with_capacity(n_eq + 2 * n);
        b.extend_from_slice(&self.b);
        let m = write_box_rows(&mut a, &mut b, n_eq, &self.lower, &self.upper);
        let mut cones = Vec::with_capacity(2);
        fill_cones(&mut cones, n_eq, m);
        let mut p_csc = empty_csc(n, n * n);
        let mut a_csc = empty_csc(n, m * n);
        dense_to_csc(self.p.as_view(), true, &mut p_csc);
        dense_to_csc(a.as_view(), false, &mut a_csc);
        let (solution, _) = solvers.solve(&p_csc, &self.q, &a_csc, &b, &cones)?;
        let status = QpStatus::from(solution.status);
        if !status.is_usable() {
            return Err(InverseDynamicsQpSolveError::NotSolved { status });
        }
        Ok(RecordedQpSolution { x: solution.x.clone(), objective: self.objective(&solution.x), iterations: solution.iterations })
    }

    /// Solves with the dense solver from the working set `initial` (n entries).
    pub fn solve_dense(&self, solver: &mut DenseQp, initial: &[BoundState]) -> Result<(RecordedQpSolution, DenseQpReport), DenseQpSolveError> {
        let report = solver.solve(&self.problem(), initial)?;
        let x = solver.x().to_vec();
        Ok((RecordedQpSolution { objective: self.objective(&x), x, iterations: report.iterations }, report))
    }
}
