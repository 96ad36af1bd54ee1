//! The whole-body inverse-dynamics quadratic program of paper section 5.2 (eqs 19-27), solved
//! with a dense active-set solver (clarabel its fallback) or clarabel, and the joint torques
//! that follow from its solution.
//!
//! Owns the QP's formulation (tasks, constraints, variables), its configuration, the choice of
//! solver with the warm start and fallback around it, and the torque computation
//! `tau = (M qdd + h - J^T f)` on the actuated rows (eq 19). The dense solver's method is
//! [`crate::dense_qp`]'s, and so is the owned copy of a tick's QP that tests and benches solve
//! again ([`RecordedQp`]). It does not compute the task references (the momentum rate comes
//! from [`crate::momentum`], swing and body references from their planners), does not
//! integrate set points ([`crate::leaky_integration`]) and does not touch the rigid-body
//! algorithms, which it only calls (`cairn_robots`).
//!
//! # Formulation
//!
//! Decision variables of eq 27: the joint accelerations `qdd` (nv = 6 + n, base first, in
//! Pinocchio's layout: base linear and angular acceleration in the base frame) and the
//! friction-basis magnitudes `rho` (eq 23, `m` basis vectors per contact, one contact point per
//! foot, only the feet in contact).
//!
//! **The floating-base rows of eq 19 are the centroidal equality.** The six rows
//! `M_b qdd + h_b = Phi_b rho` (with `Phi = sum_c J_c^T beta_c`) are the centroidal dynamics
//! equality of eq 27 (`A qdd + dA v = Q beta rho + w_g`) written at the base instead of the CoM:
//! the same constraint, an invertible 6x6 change of coordinates apart. Two formulations use
//! them ([`QpFormulation`]):
//! - **full acceleration** (default): variables `[qdd; rho]` as in eq 27, the six rows as
//!   equalities;
//! - **eliminated base**: the rows solved for `qdd_b = T_b x + t0_b` (`x = [qdd_j; rho]`) and
//!   substituted, 6 variables and 6 equalities fewer, but every task and contact row touching
//!   the base, and the base acceleration limits, become rows dense over all of `x`, which makes
//!   clarabel's sparse factorisation slower (the measurement is in
//!   `services/controller/README.md`).
//!
//! Both give the same solution (the test
//! `the_full_acceleration_formulation_agrees_with_the_eliminated_one`). Either way, the returned
//! base acceleration is recomputed from the floating-base rows given the solver's `qdd_j` and
//! `rho`, so the dynamics hold to rounding error rather than to the solver's tolerance: the
//! torques reproduce `M qdd + h = S^T tau + J^T f` to about 1e-15 relative even at clarabel's
//! 1e-5. The test `the_solution_satisfies_the_centroidal_dynamics_of_eq_20_21` checks the result
//! against `A_g qdd + dA_g v` computed independently by `cairn_robots`.
//!
//! With the dynamics built in, the linear momentum rate is `sum_c f_c + m g` exactly, so the
//! momentum task is written on `rho` alone (`sum_c beta_c rho_c = l_d`, three rows over the
//! basis magnitudes) instead of through the dense `A_g`.
//!
//! Tasks in the cost (each a weighted least-squares row `w (k^T x - t)^2`, `tasks.rs`):
//! - linear momentum rate, 3 rows on `rho`;
//! - body orientation, 3 rows: the base angular acceleration (base frame) tracks a PD on the
//!   orientation error plus a feed-forward (gains `kp`, `kd`);
//! - swing-foot linear acceleration (world axes), 3 rows per foot not in contact (eq 22);
//! - privileged configuration (eqs 25-26), nv rows `N qdd = N qdd_p`, with `N` the damped
//!   null-space projector of the stacked motion-task Jacobian;
//! - regularisation and rate of eq 27: `lambda ||qdd||^2 + lambda_prev ||qdd - qdd_prev||^2` and
//!   the same on `rho`.
//!
//! Constraints (`constraints.rs`): stance feet do not accelerate (`J_c qdd + dJ_c v = 0`, 3
//! equalities per foot in contact), the floating-base rows, `rho_min <= rho <= rho_max`, and
//! acceleration limits on all of `qdd` (the base rows through `T_b` when the base is
//! eliminated). Constraint rows are handed to clarabel sparse (exact zeros are never stored),
//! and to the dense solver as the equality rows and the bounds.
//!
//! The momentum input is what [`crate::momentum::momentum_rate`] returns, which (paper eq 13)
//! carries the weight: standing still it is `m g` up. It is the desired sum of contact forces;
//! the true rate of change of momentum it asks for is that minus the weight.
//!
//! # Solvers
//!
//! `solver` ([`QpSolver`]) picks one; the dense one is the default. In the full formulation the
//! QP is `min 0.5 x^T P x + q^T x` subject to `A x = b` (contact and floating-base rows) and
//! bounds on every variable, with `P` dense and positive definite: the form [`crate::dense_qp`]
//! solves, by a primal-dual active set on the bounds, warm-started from the last tick's working
//! set (`dense.rs`: the rho part kept by foot, a foot that lands starts free). If the warm start
//! fails the tick retries cold (all free), and if that fails too the tick is solved by clarabel
//! and counted ([`InverseDynamicsQp::dense_fallbacks`]; the output's `solver_used` and
//! `dense_error` say which solver and why); the next tick then starts cold. From a cold start
//! with many force bounds active the dense solver can need more iterations than its limit, so
//! a reset or the first tick of balance may fall back. The eliminated formulation has general
//! inequalities (the base limits through `T_b`) and is clarabel's only. The measured speed and
//! agreement of the two solvers, and the fallback rates, are in `services/controller/README.md`.
//!
//! # Recording
//!
//! [`InverseDynamicsQp::last_problem`] copies the last formulated QP with the tick's warm start
//! ([`RecordedQp`]) for tests and benches; it allocates, the tick never calls it.
//!
//! # Allocation and setup
//!
//! [`InverseDynamicsQp::new`] sizes every buffer of the formulation and of the dense solver;
//! [`InverseDynamicsQp::solve`] writes into them, and a tick solved by the dense solver
//! allocates nothing (tests/wbc_allocation.rs). Clarabel's `DefaultSolver::new` copies the
//! problem, orders and symbolically factors the KKT system, and allocates. With
//! `solver_reuse_setup` (the default) a solver is kept per sparsity pattern and cone set seen
//! (`clarabel.rs`; they change with the contact set), and a tick whose pattern has a kept solver
//! only overwrites its data; a new pattern gets a fresh setup. A walk cycles through a few
//! contact sets, so after its first cycle no tick sets clarabel up afresh. The interior-point
//! iterations start cold either way. A kept tick still allocates inside clarabel's `solve` (its
//! timers), a fresh setup far more (tests/wbc_allocation.rs).
//!
//! # Parts
//!
//! One concern per file: `config.rs` (the configuration and its validation), `io.rs` (input and
//! output), `status.rs`, `error.rs`, `rigid_body.rs` (the terms of eqs 19-22 at `(q, v)`),
//! `contacts.rs` (eq 23), `variables.rs` (the variables, and the floating-base rows solved for the
//! base), `matrices.rs` (the dense QP of one tick), `tasks.rs`, `constraints.rs`, `dense.rs` and
//! `clarabel.rs` (the two solvers), `solution.rs` (forces and torques of eq 19) and `solve.rs` (the
//! tick's pipeline). Imports run one way, from `solve.rs` and this file down to `status.rs` and
//! `rigid_body.rs`, which import no sibling.

mod clarabel;
mod config;
mod constraints;
mod contacts;
mod dense;
mod error;
mod io;
mod matrices;
mod rigid_body;
mod solution;
mod solve;
mod status;
mod tasks;
#[cfg(test)]
mod tests;
mod variables;

use cairn_robots::model::JointKind;
use cairn_robots::Model;
use nalgebra::{DVector, Vector3, Vector6};

pub use self::clarabel::ClarabelSolvers;
pub use self::config::{InverseDynamicsQpConfig, QpFormulation, QpSolver};
pub use self::error::{InverseDynamicsQpCreateError, InverseDynamicsQpSolveError};
pub use self::io::{BodyOrientationTarget, FootInput, InverseDynamicsQpInput, InverseDynamicsQpOutput};
pub use self::status::QpStatus;
use crate::dense_qp::RecordedQp;

use self::clarabel::ClarabelBackend;
use self::contacts::Contacts;
use self::dense::DenseBackend;
use self::matrices::QpMatrices;
use self::rigid_body::RigidBodyTerms;
use self::tasks::PrivilegedTask;
use self::variables::Variables;

/// The whole-body QP solver: model-sized buffers, built once.
pub struct InverseDynamicsQp {
    config: InverseDynamicsQpConfig,
    foot_frames: Vec<usize>,
    rigid_body: RigidBodyTerms,
    contacts: Contacts,
    vars: Variables,
    privileged: PrivilegedTask,
    qp: QpMatrices,
    dense: DenseBackend,
    clarabel: ClarabelBackend,
    dense_fallbacks: u64,
    qdd_prev: DVector<f64>,
    rho_prev: Vec<f64>,
    /// The solution of the solver used, n.
    x: Vec<f64>,
    /// `M qdd + h - J^T f`, nv (eq 19).
    generalized: DVector<f64>,
    /// Each joint's URDF position limits `[lower, upper]`, by joint (velocity index - 6); infinite
    /// for a joint without limits.
    joint_limits_rad: Vec<[f64; 2]>,
}

impl std::fmt::Debug for InverseDynamicsQp {
    // clarabel's solver has no Debug; show what identifies this one.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InverseDynamicsQp")
            .field("config", &self.config)
            .field("foot_frames", &self.foot_frames)
            .field("nv", &self.vars.nv)
            .field("clarabel", &self.clarabel.solvers)
            .field("dense_fallbacks", &self.dense_fallbacks)
            .finish_non_exhaustive()
    }
}

/// Each joint's position limits, by joint (velocity index - 6).
fn joint_limits_rad(model: &Model) -> Vec<[f64; 2]> {
    let mut limits = vec![[f64::NEG_INFINITY, f64::INFINITY]; model.nv - 6];
    for b in model.bodies.iter().filter(|b| b.idx_v >= 6) {
        if let (Some(l), Some(slot)) = (b.limits, limits.get_mut(b.idx_v - 6)) {
            *slot = [l.lower, l.upper];
        }
    }
    limits
}

impl InverseDynamicsQp {
    /// Builds the solver for `model` with one contact point per foot at the frames
    /// `foot_frames` (e.g. `cairn_robots::config::Robot::foot_frames`). The only allocating call
    /// besides clarabel's setup inside [`Self::solve`] (see the module docs).
    pub fn new(model: &Model, foot_frames: &[usize], config: InverseDynamicsQpConfig) -> Result<Self, InverseDynamicsQpCreateError> {
        if model.bodies.first().map(|b| b.joint) != Some(JointKind::FreeFlyer) || model.nv < 6 {
            return Err(InverseDynamicsQpCreateError::NotFloatingBase);
        }
        if let Some(&frame) = foot_frames.iter().find(|&&f| f >= model.frames.len()) {
            return Err(InverseDynamicsQpCreateError::UnknownFootFrame { frame, count: model.frames.len() });
        }
        config::validate(&config)?;
        let nv = model.nv;
        let nj = nv - 6;
        let nf = foot_frames.len();
        let nb = config.basis_vectors_per_contact;
        let vars = Variables::new(config.formulation, nv, nf, nb);
        let n_max = vars.n_max;
        // Rows: contact equalities, floating-base rows (full formulation), base limits
        // (two-sided), joint limits (two-sided), rho bounds.
        let m_max = 3 * nf + 6 + 12 + 2 * nj + 2 * nf * nb;
        Ok(Self {
            clarabel: ClarabelBackend::new(&config, n_max, m_max),
            // Equality rows of the full formulation: contact rows and the floating-base rows.
            dense: DenseBackend::new(&vars, 3 * nf + 6, nf, config.dense_solver_settings()),
            dense_fallbacks: 0,
            x: vec![0.0; n_max],
            qp: QpMatrices::new(n_max, m_max),
            foot_frames: foot_frames.to_vec(),
            rigid_body: RigidBodyTerms::new(model, nf),
            contacts: Contacts::new(nf, nb),
            privileged: PrivilegedTask::new(nv, nf),
            qdd_prev: DVector::zeros(nv),
            rho_prev: vec![0.0; nf * nb],
            generalized: DVector::zeros(nv),
            joint_limits_rad: joint_limits_rad(model),
            vars,
            config,
        })
    }

    /// An output sized for this solver.
    pub fn new_output(&self) -> InverseDynamicsQpOutput {
        let nf = self.foot_frames.len();
        let nv = self.vars.nv;
        InverseDynamicsQpOutput {
            status: QpStatus::Unsolved,
            iterations: 0,
            solver_used: self.config.solver,
            dense_error: None,
            qdd: DVector::zeros(nv),
            contact_forces_world_n: vec![Vector3::zeros(); nf],
            rho_n: vec![0.0; nf * self.config.basis_vectors_per_contact],
            joint_torques_nm: DVector::zeros(nv - 6),
            base_wrench_residual: Vector6::zeros(),
            linear_momentum_error_n: Vector3::zeros(),
            fresh_setup: false,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &InverseDynamicsQpConfig {
        &self.config
    }

    /// Forgets the previous solution (the rate terms of eq 27 then pull towards zero, the
    /// dense solver starts cold).
    pub fn reset(&mut self) {
        self.qdd_prev.fill(0.0);
        self.rho_prev.fill(0.0);
        self.dense.reset();
    }

    /// Ticks on which the dense solver failed and clarabel solved instead, since construction.
    pub fn dense_fallbacks(&self) -> u64 {
        self.dense_fallbacks
    }

    /// A copy of the QP formulated by the last [`Self::solve`] that got that far, with the dense
    /// solver's starting working set of that tick; `None` before the first or in the
    /// eliminated-base formulation (its base limits are general inequalities, not bounds).
    /// Allocates: for tests and benches, not for the tick.
    pub fn last_problem(&self) -> Option<RecordedQp> {
        if self.qp.n == 0 || self.config.formulation != QpFormulation::FullAcceleration {
            return None;
        }
        Some(self.qp.recorded(self.dense.warm_start(self.qp.n)))
    }
}
