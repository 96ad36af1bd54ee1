//! One tick of the whole-body QP, the pipeline of section 5.2: the rigid-body terms at `(q, v)`,
//! the contacts and their friction bases, the floating-base rows of eq 19, the cost of eq 27
//! (tasks and regularisation), its constraints, the solve, and the torques of eq 19.

use cairn_robots::Model;
use nalgebra::Vector3;

use super::config::QpSolver;
use super::error::InverseDynamicsQpSolveError;
use super::io::{check_input, InverseDynamicsQpInput, InverseDynamicsQpOutput};
use super::status::QpStatus;
use super::{constraints, solution, tasks, InverseDynamicsQp};

impl InverseDynamicsQp {
    /// One tick: formulates eq 27 at `(q, v)`, solves it with the configured solver (the dense
    /// one falling back to clarabel) and writes `qdd*`, the contact forces and the joint torques
    /// of eq 19 into `out` (from [`Self::new_output`]).
    ///
    /// On a usable solution (`Solved` or `AlmostSolved`) returns `Ok` and stores it for the rate
    /// terms; otherwise returns [`InverseDynamicsQpSolveError::NotSolved`] and leaves `out`'s
    /// solution unchanged (only `status` and `iterations` are written).
    pub fn solve(&mut self, model: &Model, input: &InverseDynamicsQpInput, out: &mut InverseDynamicsQpOutput) -> Result<(), InverseDynamicsQpSolveError> {
        check_input(model, self.vars.nv, self.foot_frames.len(), self.config.basis_vectors_per_contact, input, out)?;
        // H, C, A and the foot Jacobians and drifts of eqs 19-22 at (q, v).
        self.rigid_body.update(model, &self.foot_frames, input.q, input.v)?;
        // The feet in contact and their friction bases (eq 23).
        self.contacts.update(input.feet, self.config.friction_coefficient)?;
        self.vars.set_contacts(self.contacts.feet().len());
        // The floating-base rows of eq 19 solved for the base acceleration.
        self.vars.eliminate_base_acceleration(&self.rigid_body, &self.contacts)?;
        self.formulate_cost(model, input)?;
        let joints = constraints::JointState { q: &input.q[7..], qd: &input.v[6..], limits_rad: &self.joint_limits_rad };
        constraints::build(&mut self.qp, &mut self.vars, &self.config, &self.rigid_body, &self.contacts, &joints);
        self.solve_formulated(out)?;
        self.write_solution(input, out);
        Ok(())
    }

    /// The cost of eq 27: the motion tasks of eq 24, the privileged task of eqs 25-26 and the
    /// regularisation of qdd and rho.
    fn formulate_cost(&mut self, model: &Model, input: &InverseDynamicsQpInput) -> Result<(), InverseDynamicsQpSolveError> {
        let (qp, vars, cfg) = (&mut self.qp, &mut self.vars, &self.config);
        qp.clear_cost(vars.n);
        tasks::body_orientation(qp, vars, cfg, input);
        tasks::swing_feet(qp, vars, cfg, input, &self.rigid_body);
        tasks::acceleration_regularisation(qp, vars, cfg, &self.qdd_prev);
        if cfg.privileged_weight > 0.0 {
            self.privileged.add(qp, vars, cfg, model, &self.rigid_body, input)?;
        }
        tasks::linear_momentum(qp, vars, cfg, input, &self.contacts);
        tasks::force_regularisation(qp, vars, cfg, &self.contacts, &self.rho_prev);
        Ok(())
    }

    /// Solves the formulated QP with the configured solver into `self.x`; a dense failure is
    /// counted and the tick solved by clarabel.
    fn solve_formulated(&mut self, out: &mut InverseDynamicsQpOutput) -> Result<(), InverseDynamicsQpSolveError> {
        out.dense_error = None;
        out.solver_used = QpSolver::Clarabel;
        let dense = match self.config.solver {
            QpSolver::DenseActiveSet => Some(self.dense.solve(&self.qp, &self.vars, &self.contacts, &mut self.x)),
            QpSolver::Clarabel => None,
        };
        match dense {
            Some(Ok(iterations)) => {
                out.status = QpStatus::Solved;
                out.iterations = iterations;
                out.fresh_setup = false;
                out.solver_used = QpSolver::DenseActiveSet;
            }
            Some(Err(e)) => {
                self.dense_fallbacks += 1;
                out.dense_error = Some(e);
                self.clarabel.solve(&mut self.qp, out, &mut self.x)?;
            }
            None => self.clarabel.solve(&mut self.qp, out, &mut self.x)?,
        }
        Ok(())
    }

    /// `qdd*` (the base from the floating-base rows), the contact forces and the torques of
    /// eq 19 from the solution into `out`, kept for the rate terms of the next tick.
    fn write_solution(&mut self, input: &InverseDynamicsQpInput, out: &mut InverseDynamicsQpOutput) {
        let x = &self.x[..self.vars.n];
        let contacts = self.contacts.feet().len();
        self.vars.write_qdd(x, contacts, &mut out.qdd);
        solution::write_contact_forces(x, &self.vars, &self.contacts, out);
        solution::write_joint_torques(&self.rigid_body, &self.contacts, &mut self.generalized, out);
        let force_sum: Vector3<f64> = out.contact_forces_world_n.iter().sum();
        out.linear_momentum_error_n = input.linear_momentum_rate_world_n - force_sum;
        self.qdd_prev.copy_from(&out.qdd);
        self.rho_prev.copy_from_slice(&out.rho_n);
    }
}
