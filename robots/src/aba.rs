//! Articulated-body algorithm: forward dynamics `a = M(q)^-1 (tau - C(q, v) v - g(q))` for a
//! floating-base tree (Featherstone 2008, section 7.3, table 7.1, with the floating-base root
//! of section 9.3).
//!
//! Owns the three-sweep O(n) forward dynamics. Writes `Data::{parent_X_body, world_X_body, v,
//! c, a, ia, pa, u_col, d_inv, u_bias, ddq}`.
//!
//! Gravity is handled by solving for accelerations relative to a frame falling with gravity
//! (a uniform acceleration field transforms like any spatial acceleration), then adding it back
//! to the base: the bias forces then need no per-body gravity term.

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::data::Data;
use crate::forward_kinematics::placements;
use crate::input::{check_q, check_v, DynamicsInputError};
use crate::model::Model;
use crate::spatial::Motion;

/// Forward dynamics. Inputs: `q` (nq), `v` (nv), `tau` (nv: the first six are the wrench
/// `[force; torque]` applied to the base, base frame; usually zero). Result: `data.ddq` (nv),
/// in the crate's velocity convention. Needs nothing up to date beforehand.
pub fn aba(model: &Model, data: &mut Data, q: &[f64], v: &[f64], tau: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    check_v("v", model, v)?;
    check_v("tau", model, tau)?;
    placements(model, data, q);
    let nb = model.nbodies();

    // Pass 1: velocities, velocity-product accelerations, rigid-body inertias and bias forces.
    let v0 = Motion::new(Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
    data.v[0] = v0;
    data.c[0] = Motion::zero();
    let y0 = &model.bodies[0].inertia;
    data.ia[0] = y0.to_matrix();
    let tau0 = Vector6::new(tau[0], tau[1], tau[2], tau[3], tau[4], tau[5]);
    data.pa[0] = v0.cross_force(&y0.mul_motion(&v0)).to_vector() - tau0;
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let parent = body.parent.unwrap_or(0);
        let vj = body.joint.subspace().scale(v[body.idx_v]);
        let vi = data.parent_X_body[i].act_inv_motion(&data.v[parent]).add(&vj);
        data.v[i] = vi;
        data.c[i] = vi.cross_motion(&vj);
        let y = &body.inertia;
        data.ia[i] = y.to_matrix();
        data.pa[i] = vi.cross_force(&y.mul_motion(&vi)).to_vector();
    }

    // Pass 2: articulated inertias and bias forces, leaves to root.
    for i in (1..nb).rev() {
        let body = &model.bodies[i];
        let parent = body.parent.unwrap_or(0);
        let s = body.joint.subspace().to_vector();
        let ia = data.ia[i];
        let u = ia * s;
        let d = s.dot(&u);
        let d_inv = 1.0 / d;
        let ub = tau[body.idx_v] - s.dot(&data.pa[i]);
        data.u_col[i] = u;
        data.d_inv[i] = d_inv;
        data.u_bias[i] = ub;
        let ia_a: Matrix6<f64> = ia - u * u.transpose() * d_inv;
        let pa_a = data.pa[i] + ia_a * data.c[i].to_vector() + u * (ub * d_inv);
        let x = &data.parent_X_body[i];
        data.ia[parent] += x.act_inertia_matrix(&ia_a);
        data.pa[parent] += x.act_force(&crate::spatial::Force::from_vector(&pa_a)).to_vector();
    }

    // Root: IA_0 a_0 = -pA_0, IA_0 is a positive-definite 6x6 (a fixed-size Cholesky, no heap).
    let a0_rel = match data.ia[0].cholesky() {
        Some(ch) => ch.solve(&(-data.pa[0])),
        // Only reachable for a massless base with massless descendants: report NaN, not garbage.
        None => Vector6::repeat(f64::NAN),
    };
    data.a[0] = Motion::from_vector(&a0_rel);

    // Pass 3: accelerations, root to leaves (relative to the falling frame).
    for i in 1..nb {
        let body = &model.bodies[i];
        let parent = body.parent.unwrap_or(0);
        let ai = data.parent_X_body[i].act_inv_motion(&data.a[parent]).add(&data.c[i]);
        let qdd = (data.u_bias[i] - data.u_col[i].dot(&ai.to_vector())) * data.d_inv[i];
        data.ddq[body.idx_v] = qdd;
        data.a[i] = ai.add(&body.joint.subspace().scale(qdd));
    }
    let g_base = data.world_X_body[0].rotation.transpose() * model.gravity;
    for k in 0..3 {
        data.ddq[k] = a0_rel[k] + g_base[k];
        data.ddq[k + 3] = a0_rel[k + 3];
    }
    // data.a holds accelerations relative to the falling frame; shift them back to true ones.
    for i in 0..nb {
        let g_i = data.world_X_body[i].rotation.transpose() * model.gravity;
        data.a[i].linear += g_i;
    }
    Ok(())
}
