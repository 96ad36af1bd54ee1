//! Recursive Newton-Euler algorithm: inverse dynamics `tau = M(q) a + C(q, v) v + g(q)` and the
//! nonlinear effects `C(q, v) v + g(q)` (Featherstone 2008, section 5.3, table 5.1).
//!
//! Owns the two-sweep inverse dynamics. Writes `Data::{parent_X_body, world_X_body, v, a, a_gf,
//! f}` and the result vector (`Data::tau` or `Data::nle`).

use nalgebra::{DVector, Vector3};

use crate::data::Data;
use crate::forward_kinematics::placements;
use crate::input::{check_q, check_q_v_a, check_v, DynamicsInputError};
use crate::model::Model;
use crate::spatial::{Force, Motion};

/// Inverse dynamics. Inputs: `q` (nq), `v` (nv), `a` (nv), in the crate's conventions.
/// Result: `data.tau` (nv), the generalised forces, the first six being the base wrench
/// `[force; torque]` in the base frame. Needs nothing up to date beforehand.
pub fn rnea(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: &[f64]) -> Result<(), DynamicsInputError> {
    check_q_v_a(model, data, q, v, a)?;
    rnea_pass(model, data, q, v, Some(a), true);
    project_joint_forces(model, data, Target::Tau);
    Ok(())
}

/// Nonlinear effects `C(q, v) v + g(q)` = RNEA with zero acceleration. Inputs `q` (nq), `v` (nv).
/// Result: `data.nle` (nv). Needs nothing up to date beforehand.
pub fn nonlinear_effects(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    check_v("v", model, v)?;
    rnea_pass(model, data, q, v, None, true);
    project_joint_forces(model, data, Target::Nle);
    Ok(())
}

/// Gravity vector `g(q)` into `data.nle` (RNEA with zero velocity and acceleration).
pub fn generalized_gravity(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    placements(model, data, q);
    for i in 0..model.nbodies() {
        data.v[i] = Motion::zero();
    }
    sweeps_after_placements(model, data, None, None, true);
    project_joint_forces(model, data, Target::Nle);
    Ok(())
}

#[derive(Clone, Copy)]
pub(crate) enum Target {
    Tau,
    Nle,
}

/// Both sweeps; `a = None` means zero acceleration; `with_gravity = false` drops gravity (used
/// for momentum rates). Leaves the joint forces in `data.f`, the accelerations in `data.a`.
#[inline]
pub(crate) fn rnea_pass(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: Option<&[f64]>,
    with_gravity: bool,
) {
    placements(model, data, q);
    sweeps_after_placements(model, data, Some(v), a, with_gravity);
}

#[inline]
fn sweeps_after_placements(model: &Model, data: &mut Data, v: Option<&[f64]>, a: Option<&[f64]>, with_gravity: bool) {
    let vel = |k: usize| v.map_or(0.0, |v| v[k]);
    let acc = |k: usize| a.map_or(0.0, |a| a[k]);
    let base = &model.bodies[0];
    data.v[0] = Motion::new(Vector3::new(vel(0), vel(1), vel(2)), Vector3::new(vel(3), vel(4), vel(5)));
    data.a[0] = Motion::new(Vector3::new(acc(0), acc(1), acc(2)), Vector3::new(acc(3), acc(4), acc(5)));
    // Gravity enters as a fictitious upward acceleration of the base (Featherstone 2008, 5.3).
    let g_world = if with_gravity { -model.gravity } else { Vector3::zeros() };
    let g_base = data.world_X_body[0].rotation.transpose() * g_world;
    data.a_gf[0] = data.a[0].add(&Motion::new(g_base, Vector3::zeros()));
    let y0 = &base.inertia;
    data.f[0] = y0.mul_motion(&data.a_gf[0]).add(&data.v[0].cross_force(&y0.mul_motion(&data.v[0])));
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let parent = body.parent.unwrap_or(0);
        let x = data.parent_X_body[i];
        let s = body.joint.subspace();
        let vj = s.scale(vel(body.idx_v));
        let vi = x.act_inv_motion(&data.v[parent]).add(&vj);
        let bias = vi.cross_motion(&vj);
        let sa = s.scale(acc(body.idx_v));
        data.a[i] = x.act_inv_motion(&data.a[parent]).add(&sa).add(&bias);
        data.a_gf[i] = x.act_inv_motion(&data.a_gf[parent]).add(&sa).add(&bias);
        data.v[i] = vi;
        let y = &body.inertia;
        data.f[i] = y.mul_motion(&data.a_gf[i]).add(&vi.cross_force(&y.mul_motion(&vi)));
    }
    for i in (1..model.nbodies()).rev() {
        let parent = model.bodies[i].parent.unwrap_or(0);
        let fp = data.parent_X_body[i].act_force(&data.f[i]);
        data.f[parent] = data.f[parent].add(&fp);
    }
}

/// `tau_i = S_i^T f_i` into the chosen output.
#[inline]
pub(crate) fn project_joint_forces(model: &Model, data: &mut Data, target: Target) {
    let out: &mut DVector<f64> = match target {
        Target::Tau => &mut data.tau,
        Target::Nle => &mut data.nle,
    };
    let f0: &Force = &data.f[0];
    for k in 0..3 {
        out[k] = f0.linear[k];
        out[k + 3] = f0.angular[k];
    }
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        out[body.idx_v] = body.joint.subspace().dot_force(&data.f[i]);
    }
}
