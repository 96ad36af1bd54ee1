//! Centre of mass, its Jacobian, the centroidal momentum matrix A_g and the momentum rate
//! `A_g a + dA_g v` (Orin, Goswami and Lee 2013, "Centroidal dynamics of a humanoid robot",
//! eqs. 11-16; Pinocchio's `ccrba` and `computeCentroidalMomentumTimeVariation`).
//!
//! Owns `Data::{com, vcom, jcom, ag, hg, dhg, world_ycrb, subtree_mass}`. The centroidal frame
//! is at the centre of mass with world axes; momentum rows are `[linear; angular about CoM]`.
//!
//! The CoM Jacobian is computed from point Jacobians of each body's own centre of mass, not as
//! `A_g[0..3] / m`, so that the identity `A_g linear rows = m J_com` is a real check.

use nalgebra::{Vector3, Vector6};

use crate::data::Data;
use crate::forward_kinematics::{placements, velocities_accelerations};
use crate::input::{check_q, check_q_v_a, check_v, DynamicsInputError};
use crate::jacobian::compute_joint_jacobians;
use crate::model::Model;
use crate::rnea::rnea_pass;
use crate::spatial::{Force, Motion};

/// Centre of mass and its velocity. Inputs `q` (nq), `v` (nv). Results: `data.com` (m, world)
/// and `data.vcom` (m/s, world). Also runs forward kinematics with v.
pub fn center_of_mass(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    check_v("v", model, v)?;
    placements(model, data, q);
    velocities_accelerations(model, data, v, None);
    let mut mass = 0.0;
    let mut com = Vector3::zeros();
    let mut vcom = Vector3::zeros();
    for (i, body) in model.bodies.iter().enumerate() {
        let y = &body.inertia;
        let x = &data.world_X_body[i];
        mass += y.mass;
        com += x.act_point(&y.com) * y.mass;
        let vi = &data.v[i];
        vcom += x.rotation * (vi.linear + vi.angular.cross(&y.com)) * y.mass;
    }
    data.com = com / mass;
    data.vcom = vcom / mass;
    Ok(())
}

/// Jacobian of the centre of mass, 3 x nv, world axes, into `data.jcom`; also sets `data.com`.
/// Input `q` (nq). Runs [`compute_joint_jacobians`] first (so `data.joint_jacobians_world` is
/// left up to date).
pub fn jacobian_center_of_mass(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsInputError> {
    compute_joint_jacobians(model, data, q)?;
    let mass = model.total_mass();
    data.jcom.fill(0.0);
    let mut com = Vector3::zeros();
    for (k, body) in model.bodies.iter().enumerate() {
        let mk = body.inertia.mass;
        if mk == 0.0 {
            continue;
        }
        let p = data.world_X_body[k].act_point(&body.inertia.com);
        com += p * mk;
        let w = mk / mass;
        let mut b = k;
        loop {
            let bb = &model.bodies[b];
            for col in bb.idx_v..bb.idx_v + bb.joint.nv() {
                let jw = &data.joint_jacobians_world;
                let lin = Vector3::new(jw[(0, col)], jw[(1, col)], jw[(2, col)]);
                let ang = Vector3::new(jw[(3, col)], jw[(4, col)], jw[(5, col)]);
                let vp = (lin + ang.cross(&p)) * w;
                for r in 0..3 {
                    data.jcom[(r, col)] += vp[r];
                }
            }
            match bb.parent {
                Some(pb) => b = pb,
                None => break,
            }
        }
    }
    data.com = com / mass;
    Ok(())
}

/// Centroidal composite rigid-body algorithm. Inputs `q` (nq), `v` (nv). Results: `data.ag`
/// (6 x nv), `data.hg = A_g v` and `data.com`. Needs nothing up to date beforehand.
pub fn ccrba(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    check_v("v", model, v)?;
    placements(model, data, q);
    world_composite_inertias(model, data);
    let com = data.world_ycrb[0].com();
    data.com = com;
    let base = data.world_X_body[0];
    for k in 0..6 {
        let f = data.world_ycrb[0].mul_motion(&base.act_motion(&Motion::unit(k)));
        set_centroidal_col(data, k, &f, &com);
    }
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let os = data.world_X_body[i].act_motion(&body.joint.subspace());
        let f = data.world_ycrb[i].mul_motion(&os);
        set_centroidal_col(data, body.idx_v, &f, &com);
    }
    let mut hg = Vector6::zeros();
    for (c, vc) in v.iter().enumerate() {
        for r in 0..6 {
            hg[r] += data.ag[(r, c)] * vc;
        }
    }
    data.hg = hg;
    Ok(())
}

/// Rate of change of the centroidal momentum `A_g a + dA_g v` into `data.dhg`; with `a = 0` this
/// is `dA_g v`. Inputs `q` (nq), `v` (nv), `a` (nv). Also sets `data.com`.
///
/// Uses Newton-Euler: the momentum rate of the whole robot is the sum of every body's momentum
/// rate `I a + v x* I v` (gravity-free RNEA forces summed at the base), moved to the CoM.
pub fn centroidal_momentum_time_variation(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<(), DynamicsInputError> {
    check_q_v_a(model, data, q, v, a)?;
    rnea_pass(model, data, q, v, Some(a), false);
    let com = com_from_placements(model, data);
    data.com = com;
    let f = data.world_X_body[0].act_force(&data.f[0]);
    let n = f.angular - com.cross(&f.linear);
    data.dhg = Vector6::new(f.linear.x, f.linear.y, f.linear.z, n.x, n.y, n.z);
    Ok(())
}

/// Centre of mass in world from the body placements.
#[inline]
fn com_from_placements(model: &Model, data: &Data) -> Vector3<f64> {
    let mut mass = 0.0;
    let mut com = Vector3::zeros();
    for (i, body) in model.bodies.iter().enumerate() {
        mass += body.inertia.mass;
        com += data.world_X_body[i].act_point(&body.inertia.com) * body.inertia.mass;
    }
    com / mass
}

/// Subtree composite inertias in world frame into `data.world_ycrb`, masses into
/// `data.subtree_mass`. Needs the body placements.
pub(crate) fn world_composite_inertias(model: &Model, data: &mut Data) {
    for (i, body) in model.bodies.iter().enumerate() {
        data.world_ycrb[i] = body.origin_inertia.transformed(&data.world_X_body[i]);
    }
    for i in (1..model.nbodies()).rev() {
        let parent = model.bodies[i].parent.unwrap_or(0);
        let child = data.world_ycrb[i];
        data.world_ycrb[parent].add_assign(&child);
    }
    for i in 0..model.nbodies() {
        data.subtree_mass[i] = data.world_ycrb[i].mass;
    }
}

#[inline]
fn set_centroidal_col(data: &mut Data, col: usize, f_world_origin: &Force, com: &Vector3<f64>) {
    // Moving a momentum from the world origin to the CoM: n_G = n_O - c x f.
    let n = f_world_origin.angular - com.cross(&f_world_origin.linear);
    for r in 0..3 {
        data.ag[(r, col)] = f_world_origin.linear[r];
        data.ag[(r + 3, col)] = n[r];
    }
}
