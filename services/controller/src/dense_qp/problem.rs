//! An owned box-and-equality QP, the form [`DenseQp`](super::DenseQp) solves: a copy of one
//! tick's whole-body QP (`InverseDynamicsQp::last_problem`) with the working set the tick
//! started from, or a problem built by hand; and the solution of it that tests and benches
//! compare between solvers (clarabel's side is `ClarabelSolvers::solve_recorded` of
//! [`crate::inverse_dynamics_qp`]).
//!
//! Everything here allocates: it is for tests and benches, never for the tick.

use nalgebra::DMatrix;

use super::{BoundState, DenseQp, DenseQpProblem, DenseQpReport, DenseQpSolveError};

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

    /// Solves with the dense solver from the working set `initial` (n entries).
    pub fn solve_dense(&self, solver: &mut DenseQp, initial: &[BoundState]) -> Result<(RecordedQpSolution, DenseQpReport), DenseQpSolveError> {
        let report = solver.solve(&self.problem(), initial)?;
        let x = solver.x().to_vec();
        Ok((RecordedQpSolution { objective: self.objective(&x), x, iterations: report.iterations }, report))
    }

    /// A problem from the rows of `P` and `A`, all variables free at the start (for unit tests).
    #[cfg(test)]
    pub(crate) fn from_rows(p: &[&[f64]], q: &[f64], a: &[&[f64]], b: &[f64], lower: &[f64], upper: &[f64]) -> Self {
        let n = q.len();
        Self {
            p: DMatrix::from_fn(n, n, |r, c| p[r][c]),
            q: q.to_vec(),
            a: DMatrix::from_fn(b.len(), n, |r, c| a[r][c]),
            b: b.to_vec(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            warm_start: vec![BoundState::Free; n],
        }
    }
}
