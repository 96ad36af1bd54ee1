//! The QP of one tick written densely, in buffers sized once for the most variables and rows:
//!
//! ```text
//! minimise 0.5 x^T P x + q^T x   subject to   A_eq x = b_eq,   A_in x <= b_in,   lower <= x <= upper
//! ```
//!
//! with `A = [A_eq; A_in]` (the inequality rows are the eliminated formulation's base limits;
//! clarabel's backend appends the bounds as rows of its own). The tasks add to the cost, the
//! constraints fill the rest.

use nalgebra::{DMatrix, DVector};

use super::variables::Variables;
use crate::dense_qp::{BoundState, DenseQpProblem, RecordedQp};

pub(super) struct QpMatrices {
    /// `P`, both triangles, n_max x n_max.
    pub p: DMatrix<f64>,
    /// `q`, n.
    pub q: Vec<f64>,
    /// `A`, m_max x n_max: the general rows, then room for clarabel's bound rows.
    pub a: DMatrix<f64>,
    /// `b` of the general rows (then of clarabel's bound rows).
    pub b: Vec<f64>,
    /// Bounds of every variable, n.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// Size, equality rows and general rows of the last QP formulated in full (n 0 before).
    pub n: usize,
    pub n_eq: usize,
    pub m_general: usize,
}

impl QpMatrices {
    pub fn new(n_max: usize, m_max: usize) -> Self {
        Self {
            p: DMatrix::zeros(n_max, n_max),
            q: Vec::with_capacity(n_max),
            a: DMatrix::zeros(m_max, n_max),
            b: Vec::with_capacity(m_max),
            lower: Vec::with_capacity(n_max),
            upper: Vec::with_capacity(n_max),
            n: 0,
            n_eq: 0,
            m_general: 0,
        }
    }

    /// A zero cost over `n` variables.
    pub fn clear_cost(&mut self, n: usize) {
        self.p.fill(0.0);
        self.q.clear();
        self.q.resize(n, 0.0);
    }

    /// Adds `0.5 w (k . x - t)^2` to the cost `0.5 x^T P x + q^T x` over the first `n` variables
    /// (P's upper triangle suffices, but both are written so the dense P stays symmetric for
    /// inspection).
    pub fn add_cost_row(&mut self, k: &DVector<f64>, n: usize, weight: f64, target: f64) {
        for c in 0..n {
            let kc = k[c];
            if kc == 0.0 {
                continue;
            }
            let wkc = weight * kc;
            for r in 0..n {
                self.p[(r, c)] += wkc * k[r];
            }
            self.q[c] -= wkc * target;
        }
    }

    /// Adds the cost `0.5 w (vars.row_nv . qdd - target)^2`, qdd expressed through x.
    pub fn add_qdd_cost_row(&mut self, vars: &mut Variables, weight: f64, target: f64) {
        if weight == 0.0 {
            return;
        }
        let offset = vars.map_row();
        self.add_cost_row(&vars.row_x, vars.n, weight, target - offset);
    }

    /// The last formulated QP as the dense solver takes it (equalities and bounds: the full
    /// acceleration formulation).
    pub fn dense_problem(&self) -> DenseQpProblem<'_> {
        let (n, n_eq) = (self.n, self.n_eq);
        DenseQpProblem {
            p: self.p.view((0, 0), (n, n)),
            q: &self.q[..n],
            a: self.a.view((0, 0), (n_eq, n)),
            b: &self.b[..n_eq],
            lower: &self.lower[..n],
            upper: &self.upper[..n],
        }
    }

    /// An owned copy of [`Self::dense_problem`] with the working set `warm_start` (n) the dense
    /// solver started from.
    pub fn recorded(&self, warm_start: &[BoundState]) -> RecordedQp {
        let (n, n_eq) = (self.n, self.n_eq);
        RecordedQp {
            p: self.p.view((0, 0), (n, n)).into_owned(),
            q: self.q[..n].to_vec(),
            a: self.a.view((0, 0), (n_eq, n)).into_owned(),
            b: self.b[..n_eq].to_vec(),
            lower: self.lower[..n].to_vec(),
            upper: self.upper[..n].to_vec(),
            warm_start: warm_start.to_vec(),
        }
    }
}
