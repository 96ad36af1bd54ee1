//! The cost of eq 27: the motion tasks stacked in eq 24, the privileged task of eqs 25-26 and
//! the regularisation.
//!
//! Each motion task is a block of rows of eq 24, a desired value `b_t`, a convective term
//! `dJ_t qd` and a Jacobian `J_t`, costed `w ||b_t - dJ_t qd - J_t qdd||^2` with the task's
//! weight `w` (the diagonal `Q` of eq 27). Rows over `qdd` are carried over to `x` by
//! [`Variables::map_row`]; the momentum rows are over `rho` directly.

use cairn_robots::Model;
use nalgebra::{DMatrix, DVector, Vector3};

use super::config::InverseDynamicsQpConfig;
use super::contacts::Contacts;
use super::error::InverseDynamicsQpSolveError;
use super::io::InverseDynamicsQpInput;
use super::matrices::QpMatrices;
use super::rigid_body::RigidBodyTerms;
use super::variables::Variables;
use crate::privileged_configuration::{privileged_acceleration, NullSpaceProjector};

/// Body orientation, 3 rows: `J_t` picks the base angular acceleration (base frame), a
/// coordinate of qdd, so `dJ_t qd = 0`, and `b_t = alpha_ff + kp e + kd (omega_d - omega)`, the
/// PD on the orientation error `e` plus the feed-forward, all in the base frame.
pub(super) fn body_orientation(qp: &mut QpMatrices, vars: &mut Variables, cfg: &InverseDynamicsQpConfig, input: &InverseDynamicsQpInput) {
    let (_, world_q_base) = cairn_robots::model::base_placement(input.q);
    let base_r_world = world_q_base.inverse();
    let target = &input.body_orientation;
    let error_base = (world_q_base.inverse() * target.world_R_base).scaled_axis();
    let omega_base = Vector3::new(input.v[3], input.v[4], input.v[5]);
    let omega_d_base = base_r_world * target.angular_velocity_world;
    let alpha_ff_base = base_r_world * target.angular_acceleration_world;
    let alpha_d = alpha_ff_base + error_base * cfg.body_orientation_kp + (omega_d_base - omega_base) * cfg.body_orientation_kd;
    for a in 0..3 {
        vars.row_nv.fill(0.0);
        vars.row_nv[3 + a] = 1.0;
        qp.add_qdd_cost_row(vars, cfg.body_orientation_weight[a], alpha_d[a]);
    }
}

/// Swing feet (eq 22), 3 rows per foot not in contact, world axes: `J_t = J_c`,
/// `dJ_t qd = dJ_c v`, `b_t = a_ff + Kp (p_d - p) + Kd (v_d - v)`.
pub(super) fn swing_feet(qp: &mut QpMatrices, vars: &mut Variables, cfg: &InverseDynamicsQpConfig, input: &InverseDynamicsQpInput, rigid_body: &RigidBodyTerms) {
    for (i, foot) in input.feet.iter().enumerate() {
        if foot.in_contact {
            continue;
        }
        for a in 0..3 {
            let desired = foot.acceleration_world[a]
                + cfg.sole_position_kp[a] * (foot.position_world[a] - rigid_body.foot_position[i][a])
                + cfg.sole_position_kd[a] * (foot.velocity_world[a] - rigid_body.foot_velocity[i][a]);
            for c in 0..vars.nv {
                vars.row_nv[c] = rigid_body.foot_jacobians[(3 * i + a, c)];
            }
            qp.add_qdd_cost_row(vars, cfg.sole_position_weight, desired - rigid_body.foot_drift[i][a]);
        }
    }
}

/// Regularisation and rate of eq 27 on qdd, `lambda ||qdd||^2 + lambda_prev ||qdd -
/// qdd_prev||^2`, merged into one identity block:
/// `l ||x||^2 + lp ||x - p||^2 = (l + lp) ||x - lp p / (l + lp)||^2 + const`.
pub(super) fn acceleration_regularisation(qp: &mut QpMatrices, vars: &mut Variables, cfg: &InverseDynamicsQpConfig, qdd_prev: &DVector<f64>) {
    let (l, lp) = (cfg.joint_acceleration_weight, cfg.joint_acceleration_rate_weight);
    if l + lp > 0.0 {
        for k in 0..vars.nv {
            vars.row_nv.fill(0.0);
            vars.row_nv[k] = 1.0;
            let t = lp * qdd_prev[k] / (l + lp);
            qp.add_qdd_cost_row(vars, l + lp, t);
        }
    }
}

/// Linear momentum rate, 3 rows on rho: with the dynamics built in, the linear momentum rate is
/// `sum_c f_c + m g` exactly, so the task of eq 24 on `A` becomes `sum_c beta_c rho_c = l_d`
/// (`l_d` carries the weight, see [`crate::momentum::momentum_rate`]).
pub(super) fn linear_momentum(qp: &mut QpMatrices, vars: &mut Variables, cfg: &InverseDynamicsQpConfig, input: &InverseDynamicsQpInput, contacts: &Contacts) {
    for a in 0..3 {
        vars.row_x.fill(0.0);
        for (slot, &foot) in contacts.feet().iter().enumerate() {
            for k in 0..vars.nb {
                let x = vars.rho(slot, k);
                vars.row_x[x] = contacts.basis(foot, k)[a];
            }
        }
        qp.add_cost_row(&vars.row_x, vars.n, cfg.linear_momentum_weight[a], input.linear_momentum_rate_world_n[a]);
    }
}

/// Regularisation and rate of eq 27 on rho, `lambda_rho ||rho||^2 + lambda_rho_prev ||rho -
/// rho_prev||^2`, diagonal (`rho_prev` by foot, `m` per foot).
pub(super) fn force_regularisation(qp: &mut QpMatrices, vars: &Variables, cfg: &InverseDynamicsQpConfig, contacts: &Contacts, rho_prev: &[f64]) {
    let nb = vars.nb;
    for (slot, &foot) in contacts.feet().iter().enumerate() {
        for k in 0..nb {
            let x = vars.rho(slot, k);
            qp.p[(x, x)] += cfg.rho_weight + cfg.rho_rate_weight;
            qp.q[x] -= cfg.rho_rate_weight * rho_prev[foot * nb + k];
        }
    }
}

/// The privileged-configuration task of eqs 25-26: `qdd_p = kp (q_p - q) + kd (qd_p - qd)`
/// projected into the damped null space `N = I - J^# J` of the stacked motion tasks, nv rows
/// `N qdd = N qdd_p`.
pub(super) struct PrivilegedTask {
    feet: usize,
    /// Stacked motion-task Jacobian `J` (3 per foot + 3 orientation + 3 CoM) x nv.
    task_stack: DMatrix<f64>,
    null_space: DMatrix<f64>,
    projector: NullSpaceProjector,
    qdd_privileged: DVector<f64>,
    n_qdd_privileged: DVector<f64>,
}

impl PrivilegedTask {
    pub fn new(nv: usize, feet: usize) -> Self {
        let stack_rows = 3 * feet + 6;
        Self {
            feet,
            task_stack: DMatrix::zeros(stack_rows, nv),
            null_space: DMatrix::zeros(nv, nv),
            projector: NullSpaceProjector::new(stack_rows, nv),
            qdd_privileged: DVector::zeros(nv),
            n_qdd_privileged: DVector::zeros(nv),
        }
    }

    /// Adds the task's rows for the state of `input`.
    pub fn add(
        &mut self,
        qp: &mut QpMatrices,
        vars: &mut Variables,
        cfg: &InverseDynamicsQpConfig,
        model: &Model,
        rigid_body: &RigidBodyTerms,
        input: &InverseDynamicsQpInput,
    ) -> Result<(), InverseDynamicsQpSolveError> {
        let (nv, nj) = (vars.nv, vars.nj);
        self.project(model, rigid_body, cfg.privileged_null_space_damping)?;
        self.qdd_privileged.fill(0.0);
        // qd_p = 0: the privileged posture is a rest posture. Base entries stay zero.
        privileged_acceleration(
            cfg.privileged_kp,
            cfg.privileged_kd,
            input.privileged_joint_positions_rad,
            &input.q[7..],
            &rigid_body.zero_nv[..nj],
            &input.v[6..],
            &mut self.qdd_privileged.as_mut_slice()[6..],
        );
        self.n_qdd_privileged.gemv(1.0, &self.null_space, &self.qdd_privileged, 0.0);
        let w = cfg.privileged_weight;
        for r in 0..nv {
            for c in 0..nv {
                vars.row_nv[c] = self.null_space[(r, c)];
            }
            let t = self.n_qdd_privileged[r];
            qp.add_qdd_cost_row(vars, w, t);
        }
        Ok(())
    }

    /// `N` of eq 26 for the stack: foot rows (contact constraint or swing task alike), base
    /// angular rows, CoM rows. The CoM Jacobian is `A_g[0..3] / m`, not `A_g` itself, so that
    /// all rows are in m/rad or rad/rad and one damping fits them.
    fn project(&mut self, model: &Model, rigid_body: &RigidBodyTerms, damping: f64) -> Result<(), InverseDynamicsQpSolveError> {
        let nv = self.task_stack.ncols();
        let nf = self.feet;
        self.task_stack.fill(0.0);
        for r in 0..3 * nf {
            for c in 0..nv {
                self.task_stack[(r, c)] = rigid_body.foot_jacobians[(r, c)];
            }
        }
        for a in 0..3 {
            self.task_stack[(3 * nf + a, 3 + a)] = 1.0;
        }
        let inv_mass = 1.0 / model.total_mass();
        for a in 0..3 {
            for c in 0..nv {
                self.task_stack[(3 * nf + 3 + a, c)] = rigid_body.data.ag[(a, c)] * inv_mass;
            }
        }
        self.projector.project(&self.task_stack, damping, &mut self.null_space)?;
        Ok(())
    }
}
