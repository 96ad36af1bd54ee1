//! The dense active-set solver ([`crate::dense_qp`]) on the tick's QP, warm-started from the
//! last dense solution's working set.
//!
//! The rho slots of a working set move when the contact set changes, so it is kept with the rho
//! part by foot (like `rho_prev`); a foot that lands starts free. A warm start that fails is
//! retried cold (all free); on failure the next tick starts cold.

use super::contacts::Contacts;
use super::matrices::QpMatrices;
use super::variables::Variables;
use crate::dense_qp::{BoundState, DenseQp, DenseQpSettings, DenseQpSolveError};

pub(super) struct DenseBackend {
    solver: DenseQp,
    /// The starting working set this tick, in this tick's variables.
    warm_start: Vec<BoundState>,
    /// All free: the cold start.
    cold_start: Vec<BoundState>,
    /// The last solution's working set with the rho part by foot (`nv + foot * nb + k`, like
    /// `rho_prev`): contact slots move when the contact set changes, feet do not.
    working_set_by_foot: Vec<BoundState>,
}

impl DenseBackend {
    /// Buffers for up to `vars.n_max` variables, `m_max` equality rows and `feet` feet.
    pub fn new(vars: &Variables, m_max: usize, feet: usize, settings: DenseQpSettings) -> Self {
        let n_max = vars.n_max;
        Self {
            solver: DenseQp::new(n_max, m_max, settings),
            warm_start: vec![BoundState::Free; n_max],
            cold_start: vec![BoundState::Free; n_max],
            working_set_by_foot: vec![BoundState::Free; vars.nv + feet * vars.nb],
        }
    }

    /// The next solve starts cold.
    pub fn reset(&mut self) {
        self.working_set_by_foot.fill(BoundState::Free);
    }

    /// The working set the last solve started from, `n` entries.
    pub fn warm_start(&self, n: usize) -> &[BoundState] {
        &self.warm_start[..n]
    }

    /// Solves the formulated QP `qp` (variables `vars`, contacts `contacts`) warm, then cold if
    /// that fails; on success writes the solution into `x`, keeps the working set and returns
    /// the iterations of both attempts.
    pub fn solve(&mut self, qp: &QpMatrices, vars: &Variables, contacts: &Contacts, x: &mut [f64]) -> Result<u32, DenseQpSolveError> {
        let (n, nb, ro) = (qp.n, vars.nb, vars.rho_offset);
        self.warm_start[..ro].copy_from_slice(&self.working_set_by_foot[..ro]);
        for (slot, &foot) in contacts.feet().iter().enumerate() {
            let from = ro + foot * nb;
            self.warm_start[ro + slot * nb..ro + (slot + 1) * nb].copy_from_slice(&self.working_set_by_foot[from..from + nb]);
        }
        let problem = qp.dense_problem();
        let mut iterations = 0;
        let warm = self.solver.solve(&problem, &self.warm_start[..n]);
        let warmed = self.warm_start[..n].iter().any(|s| *s != BoundState::Free);
        let result = match warm {
            // A warm start can lead the iteration astray (a wrong turn from another contact
            // state); the cold start, all free, is the method's own and usually one iteration.
            Err(_) if warmed => {
                iterations += self.solver.iterations();
                self.solver.solve(&problem, &self.cold_start[..n])
            }
            result => result,
        };
        let report = match result {
            Ok(report) => report,
            Err(e) => {
                self.working_set_by_foot.fill(BoundState::Free);
                return Err(e);
            }
        };
        iterations += report.iterations;
        x[..n].copy_from_slice(self.solver.x());
        let set = self.solver.working_set();
        self.working_set_by_foot[..ro].copy_from_slice(&set[..ro]);
        // A foot out of contact has no variables; it lands free.
        self.working_set_by_foot[ro..].fill(BoundState::Free);
        for (slot, &foot) in contacts.feet().iter().enumerate() {
            let to = ro + foot * nb;
            self.working_set_by_foot[to..to + nb].copy_from_slice(&set[ro + slot * nb..ro + (slot + 1) * nb]);
        }
        Ok(iterations)
    }
}
