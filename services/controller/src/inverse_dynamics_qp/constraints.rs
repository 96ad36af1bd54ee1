//! The constraints of eq 27, written into [`QpMatrices`]:
//! - stance feet do not accelerate, `J_c qdd + dJ_c v = 0`, 3 equalities per foot in contact
//!   (the rigid-contact assumption under eq 19's `J_c f_c`, which the paper leaves implicit in
//!   eq 27; without it the torques would accelerate the stance feet);
//! - the dynamics: the six floating-base rows of eq 19, `H_b qdd - Phi_b rho = -C_b` with
//!   `Phi_b` the base rows of `sum_c J_c^T beta_c` (the centroidal equality of eq 27 written at
//!   the base), as equalities in the full formulation; the eliminated one has them built in;
//! - acceleration limits on all of `qdd` (bounds; the base rows through `T_b` as inequality
//!   rows when the base is eliminated), each joint's tightened near its position limits so it
//!   comes to rest there (`joint_limit_braking_rad_s2`), and the force limits
//!   `rho_min <= rho <= rho_max`.

use super::config::InverseDynamicsQpConfig;
use super::contacts::Contacts;
use super::matrices::QpMatrices;
use super::rigid_body::RigidBodyTerms;
use super::variables::Variables;

/// Fills the general rows of `qp.a` and `qp.b`, `A x + s = b` with `s` in (zero cone for the
/// contact and floating-base equalities) x (non-negative orthant for the eliminated
/// formulation's base limits), and `qp.lower`, `qp.upper` with the variable bounds; records the
/// size, the equality rows and the general rows. The bounds' own rows are clarabel's alone
/// (`clarabel.rs` writes them).
/// The joints' positions, velocities and position limits, by joint.
pub(super) struct JointState<'a> {
    /// Positions, rad.
    pub q: &'a [f64],
    /// Velocities, rad/s.
    pub qd: &'a [f64],
    /// Limits `[lower, upper]`, rad.
    pub limits_rad: &'a [[f64; 2]],
}

pub(super) fn build(qp: &mut QpMatrices, vars: &mut Variables, cfg: &InverseDynamicsQpConfig, rigid_body: &RigidBodyTerms, contacts: &Contacts, joints: &JointState) {
    qp.b.clear();
    let mut row = stance_feet_rows(qp, vars, rigid_body, contacts);
    if vars.is_full() {
        row = floating_base_rows(qp, vars, rigid_body, contacts, row);
    }
    let n_eq = row;
    if !vars.is_full() {
        row = vars.write_base_limit_rows(&mut qp.a, &mut qp.b, row, cfg.base_linear_acceleration_limit_m_s2, cfg.base_angular_acceleration_limit_rad_s2);
    }
    bounds(qp, vars, cfg, joints);
    qp.n = vars.n;
    qp.n_eq = n_eq;
    qp.m_general = row;
}

/// Stance feet do not accelerate: `J_c qdd = -dJ_c v`, from row 0; returns the row after.
fn stance_feet_rows(qp: &mut QpMatrices, vars: &mut Variables, rigid_body: &RigidBodyTerms, contacts: &Contacts) -> usize {
    let mut row = 0;
    for &foot in contacts.feet() {
        for a in 0..3 {
            for c in 0..vars.nv {
                vars.row_nv[c] = rigid_body.foot_jacobians[(3 * foot + a, c)];
            }
            let offset = vars.map_row();
            for c in 0..vars.n {
                qp.a[(row, c)] = vars.row_x[c];
            }
            qp.b.push(-rigid_body.foot_drift[foot][a] - offset);
            row += 1;
        }
    }
    row
}

/// Floating-base rows of eq 19, `M_b qdd - Phi_b rho = -h_b`, from `row` on; returns the row
/// after.
fn floating_base_rows(qp: &mut QpMatrices, vars: &Variables, rigid_body: &RigidBodyTerms, contacts: &Contacts, mut row: usize) -> usize {
    let m = &rigid_body.data.mass_matrix;
    for r in 0..6 {
        for c in 0..vars.nv {
            qp.a[(row, c)] = m[(r, c)];
        }
        for (slot, &foot) in contacts.feet().iter().enumerate() {
            for k in 0..vars.nb {
                let phi = rigid_body.jacobian_transpose_times(foot, r, &contacts.basis(foot, k));
                qp.a[(row, vars.rho(slot, k))] = -phi;
            }
        }
        qp.b.push(-rigid_body.data.nle[r]);
        row += 1;
    }
    row
}

/// The acceleration bounds of joint `j`: `+-limit`, tightened near each position limit (less
/// `joint_limit_margin_rad`) so the joint's velocity towards it stays under the braking speed
/// `sqrt(2 a d)` at distance `d`, reached within `joint_limit_time_constant_s`; the joint then
/// comes to rest at the limit, and a joint far from it is not braked at all. Never crossed:
/// the upper bound exceeds the lower by the sum of the two braking speeds over the time
/// constant (>= 0) before both are clamped to `+-limit`.
pub(super) fn joint_acceleration_bounds(cfg: &InverseDynamicsQpConfig, joints: &JointState, j: usize) -> (f64, f64) {
    let lim = cfg.joint_acceleration_limit_rad_s2;
    let (Some(&q), Some(&qd), Some(&[lower, upper])) = (joints.q.get(j), joints.qd.get(j), joints.limits_rad.get(j)) else { return (-lim, lim) };
    let brake = cfg.joint_limit_braking_rad_s2;
    if brake <= 0.0 {
        return (-lim, lim);
    }
    // Braking speed at `d` from the limit (none past it); infinite limits never brake.
    let speed = |d: f64| (2.0 * brake * (d - cfg.joint_limit_margin_rad).max(0.0)).sqrt();
    let tau = cfg.joint_limit_time_constant_s;
    let lo = (-speed(q - lower) - qd) / tau;
    let hi = (speed(upper - q) - qd) / tau;
    (lo.clamp(-lim, lim), hi.clamp(-lim, lim))
}

/// Acceleration limits of the coordinates in x and the rho bounds.
fn bounds(qp: &mut QpMatrices, vars: &Variables, cfg: &InverseDynamicsQpConfig, joints: &JointState) {
    let (lim_lin, lim_ang) = (cfg.base_linear_acceleration_limit_m_s2, cfg.base_angular_acceleration_limit_rad_s2);
    let (rho_min, rho_max) = (cfg.rho_min_n, cfg.rho_max_n);
    let full = vars.is_full();
    qp.lower.clear();
    qp.upper.clear();
    for c in 0..vars.n {
        let (lo, hi) = if c >= vars.rho_offset {
            (rho_min, rho_max)
        } else if full && c < 3 {
            (-lim_lin, lim_lin)
        } else if full && c < 6 {
            (-lim_ang, lim_ang)
        } else {
            joint_acceleration_bounds(cfg, joints, if full { c - 6 } else { c })
        };
        qp.lower.push(lo);
        qp.upper.push(hi);
    }
}
