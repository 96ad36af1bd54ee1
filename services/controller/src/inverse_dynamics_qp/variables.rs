//! The decision variables of eq 27 and the floating-base rows of eq 19 solved for the base
//! acceleration.
//!
//! `x` is `[qdd; rho]` (full acceleration) or `[qdd_j; rho]` (eliminated base), `rho` the basis
//! magnitudes of the feet in contact, `m` per contact slot. The six floating-base rows
//! `H_b qdd + C_b = Phi_b rho` give `qdd_b = T_b [qdd_j; rho] + t0_b`; the eliminated
//! formulation substitutes it into every row, and both formulations recompute the returned base
//! acceleration from it, so that the dynamics hold to rounding.

use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

use super::config::QpFormulation;
use super::contacts::Contacts;
use super::error::InverseDynamicsQpSolveError;
use super::rigid_body::RigidBodyTerms;

/// The variable layout of this tick, the base map, and the scratch rows that carry a row over
/// `qdd` into one over `x`.
pub(super) struct Variables {
    formulation: QpFormulation,
    /// Velocities (6 + joints).
    pub nv: usize,
    /// Joints.
    pub nj: usize,
    /// Basis vectors per contact.
    pub nb: usize,
    /// Index of the first rho in x (nj eliminated, nv full).
    pub rho_offset: usize,
    /// Variables this tick.
    pub n: usize,
    /// The most variables: every foot in contact.
    pub n_max: usize,
    /// Affine map of the base acceleration: `qdd_b = t_b x_e + t0_b`, `x_e = [qdd_j; rho]`.
    t_b: DMatrix<f64>,
    t0_b: Vector6<f64>,
    /// A row over qdd, nv (written by the caller, read by [`Self::map_row`]).
    pub row_nv: DVector<f64>,
    /// A row over x, n_max.
    pub row_x: DVector<f64>,
}

impl Variables {
    pub fn new(formulation: QpFormulation, nv: usize, feet: usize, nb: usize) -> Self {
        let nj = nv - 6;
        let rho_offset = match formulation {
            QpFormulation::EliminatedBase => nj,
            QpFormulation::FullAcceleration => nv,
        };
        let n_max = rho_offset + feet * nb;
        Self {
            formulation,
            nv,
            nj,
            nb,
            rho_offset,
            n: 0,
            n_max,
            t_b: DMatrix::zeros(6, nj + feet * nb),
            t0_b: Vector6::zeros(),
            row_nv: DVector::zeros(nv),
            row_x: DVector::zeros(n_max),
        }
    }

    pub fn is_full(&self) -> bool {
        self.formulation == QpFormulation::FullAcceleration
    }

    /// Sizes `x` for `contacts` slots of `nb` magnitudes.
    pub fn set_contacts(&mut self, contacts: usize) {
        self.n = self.rho_offset + contacts * self.nb;
    }

    /// Index in x of basis magnitude `k` of contact slot `slot`.
    pub fn rho(&self, slot: usize, k: usize) -> usize {
        self.rho_offset + slot * self.nb + k
    }

    /// Solves the floating-base rows of eq 19 for the base acceleration:
    /// `qdd_b = M_bb^-1 (Phi_b rho - M_bj qdd_j - h_b) = t_b x + t0_b`.
    pub fn eliminate_base_acceleration(&mut self, rigid_body: &RigidBodyTerms, contacts: &Contacts) -> Result<(), InverseDynamicsQpSolveError> {
        let (nj, nb) = (self.nj, self.nb);
        let m = &rigid_body.data.mass_matrix;
        let m_bb = Matrix6::from_fn(|r, c| m[(r, c)]);
        let chol = m_bb.cholesky().ok_or(InverseDynamicsQpSolveError::SingularBaseInertia)?;
        let mut col = Vector6::zeros();
        for j in 0..nj {
            for r in 0..6 {
                col[r] = -m[(r, 6 + j)];
            }
            chol.solve_mut(&mut col);
            for r in 0..6 {
                self.t_b[(r, j)] = col[r];
            }
        }
        for (slot, &foot) in contacts.feet().iter().enumerate() {
            for k in 0..nb {
                // Base rows of J_c^T beta_ck.
                let beta = contacts.basis(foot, k);
                for r in 0..6 {
                    col[r] = rigid_body.jacobian_transpose_times(foot, r, &beta);
                }
                chol.solve_mut(&mut col);
                for r in 0..6 {
                    self.t_b[(r, nj + slot * nb + k)] = col[r];
                }
            }
        }
        let h = &rigid_body.data.nle;
        let mut t0 = Vector6::new(-h[0], -h[1], -h[2], -h[3], -h[4], -h[5]);
        chol.solve_mut(&mut t0);
        self.t0_b = t0;
        Ok(())
    }

    /// Maps the qdd-space row in `row_nv` to x-space (`row_x`, length n) and returns the
    /// constant it picks up: `row_nv . [t0_b; 0]` when the base is eliminated, 0 otherwise.
    pub fn map_row(&mut self) -> f64 {
        let (n, nj) = (self.n, self.nj);
        if self.formulation == QpFormulation::FullAcceleration {
            for c in 0..n {
                self.row_x[c] = if c < self.nv { self.row_nv[c] } else { 0.0 };
            }
            return 0.0;
        }
        let mut offset = 0.0;
        for c in 0..n {
            let mut s = if c < nj { self.row_nv[6 + c] } else { 0.0 };
            for r in 0..6 {
                s += self.row_nv[r] * self.t_b[(r, c)];
            }
            self.row_x[c] = s;
        }
        for r in 0..6 {
            offset += self.row_nv[r] * self.t0_b[r];
        }
        offset
    }

    /// Writes the eliminated formulation's base acceleration limits, `-lim <= t_b x + t0_b <=
    /// lim` as `+-(t_b x) <= lim -+ t0_b`, into the rows of `a` from `row` on and their bounds
    /// onto `b`; returns the row after.
    pub fn write_base_limit_rows(&self, a: &mut DMatrix<f64>, b: &mut Vec<f64>, mut row: usize, lim_lin: f64, lim_ang: f64) -> usize {
        for r in 0..6 {
            let lim = if r < 3 { lim_lin } else { lim_ang };
            for sign in [1.0, -1.0] {
                for c in 0..self.n {
                    a[(row, c)] = sign * self.t_b[(r, c)];
                }
                b.push(lim - sign * self.t0_b[r]);
                row += 1;
            }
        }
        row
    }

    /// `qdd` from the solution `x` of this tick with `contacts` slots: the joints as solved, the
    /// base from the floating-base rows (exact dynamics).
    pub fn write_qdd(&self, x: &[f64], contacts: usize, qdd: &mut DVector<f64>) {
        let (nj, nb) = (self.nj, self.nb);
        // `xe` is x in the eliminated layout [qdd_j; rho], which the full layout has after its 6
        // base entries.
        let xe = &x[self.rho_offset - nj..];
        qdd.as_mut_slice()[6..].copy_from_slice(&xe[..nj]);
        for r in 0..6 {
            let mut s = self.t0_b[r];
            for (c, xc) in xe.iter().enumerate().take(nj + contacts * nb) {
                s += self.t_b[(r, c)] * xc;
            }
            qdd[r] = s;
        }
    }
}
