//! Forward kinematics: placements, spatial velocities and spatial accelerations of every body,
//! and placements of every frame (Featherstone 2008, section 4.4 and table 5.1 first pass).
//!
//! Owns the root-to-leaf sweep that the other algorithms start from. Writes
//! `Data::{parent_X_body, world_X_body, v, a, world_X_frame}` only.

use nalgebra::Vector3;

use crate::data::Data;
use crate::input::{check_q, check_q_v_a, check_v, DynamicsInputError};
use crate::model::{base_placement, Model};
use crate::spatial::Motion;

/// Placements only: fills `data.parent_X_body` and `data.world_X_body` from `q` (length nq).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    placements(model, data, q);
    Ok(())
}

/// Placements and velocities: as [`forward_kinematics`], plus `data.v` (body-frame spatial
/// velocities) from `v` (length nv).
pub fn forward_kinematics_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    check_v("v", model, v)?;
    placements(model, data, q);
    velocities_accelerations(model, data, v, None);
    Ok(())
}

/// Placements, velocities and accelerations: as [`forward_kinematics_velocity`], plus `data.a`
/// (body-frame spatial accelerations, gravity excluded) from `a` (length nv). With `a = 0` the
/// accelerations are the velocity-product (drift) terms used for `dJ v`.
pub fn forward_kinematics_acceleration(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<(), DynamicsInputError> {
    check_q_v_a(model, data, q, v, a)?;
    placements(model, data, q);
    velocities_accelerations(model, data, v, Some(a));
    Ok(())
}

/// Fills `data.world_X_frame` for every frame. Needs `data.world_X_body` up to date.
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (k, frame) in model.frames.iter().enumerate() {
        data.world_X_frame[k] = data.world_X_body[frame.body].compose(&frame.body_X_frame);
    }
}

/// Root-to-leaf placement sweep; the caller checked `q`.
#[inline]
pub(crate) fn placements(model: &Model, data: &mut Data, q: &[f64]) {
    let (base, _) = base_placement(q);
    data.parent_X_body[0] = base;
    data.world_X_body[0] = base;
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let parent = body.parent.unwrap_or(0);
        let x = body.joint.placement(&body.parent_X_joint, body.placement_is_translation, q[body.idx_q]);
        data.parent_X_body[i] = x;
        data.world_X_body[i] = data.world_X_body[parent].compose(&x);
    }
}

/// Root-to-leaf velocity (and optionally acceleration) sweep; needs `data.parent_X_body`.
#[inline]
pub(crate) fn velocities_accelerations(model: &Model, data: &mut Data, v: &[f64], a: Option<&[f64]>) {
    data.v[0] = Motion::new(Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
    data.a[0] = match a {
        Some(a) => Motion::new(Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5])),
        None => Motion::zero(),
    };
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let parent = body.parent.unwrap_or(0);
        let x = &data.parent_X_body[i];
        let s = body.joint.subspace();
        let vj = s.scale(v[body.idx_v]);
        let vi = x.act_inv_motion(&data.v[parent]).add(&vj);
        data.v[i] = vi;
        if let Some(a) = a {
            // a_i = X a_parent + S qdd + v_i x (S qd): the joint subspace is constant in the body
            // frame, so this is the whole bias term (Featherstone 2008, eq. 5.7).
            data.a[i] = x
                .act_inv_motion(&data.a[parent])
                .add(&s.scale(a[body.idx_v]))
                .add(&vi.cross_motion(&vj));
        }
    }
}
