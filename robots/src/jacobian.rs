//! Frame Jacobians and their drift terms `dJ/dt v` (Featherstone 2008, section 4.6; Pinocchio's
//! `computeJointJacobians`, `getFrameJacobian` and `getFrameClassicalAcceleration`).
//!
//! Owns the world-frame joint Jacobian columns (`Data::joint_jacobians_world`) and the mapping
//! of those columns to any frame in any [`ReferenceFrame`]. Output matrices are passed in by the
//! caller, sized 6 x nv, so nothing allocates.

use nalgebra::{DMatrix, Vector3};

use crate::data::Data;
use crate::forward_kinematics::placements;
use crate::input::{check_frame, check_q, DynamicsInputError};
use crate::model::{Model, ReferenceFrame};
use crate::spatial::Motion;

/// Fills `data.joint_jacobians_world` (6 x nv): column k is the world-frame spatial velocity
/// (at the world origin) produced by a unit velocity of coordinate k. Input `q` (nq). Also
/// updates the body placements and `data.world_X_frame`.
pub fn compute_joint_jacobians(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    placements(model, data, q);
    crate::forward_kinematics::update_frame_placements(model, data);
    let base = data.world_X_body[0];
    for k in 0..6 {
        set_col(&mut data.joint_jacobians_world, k, &base.act_motion(&Motion::unit(k)));
    }
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let col = data.world_X_body[i].act_motion(&body.joint.subspace());
        set_col(&mut data.joint_jacobians_world, body.idx_v, &col);
    }
    Ok(())
}

#[inline]
fn set_col(j: &mut DMatrix<f64>, k: usize, m: &Motion) {
    for r in 0..3 {
        j[(r, k)] = m.linear[r];
        j[(r + 3, k)] = m.angular[r];
    }
}

#[inline]
fn get_col(j: &DMatrix<f64>, k: usize) -> Motion {
    Motion::new(Vector3::new(j[(0, k)], j[(1, k)], j[(2, k)]), Vector3::new(j[(3, k)], j[(4, k)], j[(5, k)]))
}

/// The 6 x nv Jacobian of frame `frame` in `reference` into `out` (rows `[linear; angular]`):
/// `out * v` is the frame's spatial velocity in that reference. Needs
/// [`compute_joint_jacobians`] at the same q. Columns of joints not supporting the frame are 0.
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<(), DynamicsInputError> {
    check_frame(model, data, frame)?;
    if out.nrows() != 6 || out.ncols() != model.nv {
        return Err(DynamicsInputError::WrongShape {
            argument: "out",
            expected_rows: 6,
            expected_cols: model.nv,
            got_rows: out.nrows(),
            got_cols: out.ncols(),
        });
    }
    out.fill(0.0);
    let world_x_frame = data.world_X_body[model.frames[frame].body].compose(&model.frames[frame].body_X_frame);
    let mut b = model.frames[frame].body;
    loop {
        let body = &model.bodies[b];
        for k in body.idx_v..body.idx_v + body.joint.nv() {
            let col = get_col(&data.joint_jacobians_world, k);
            let mapped = match reference {
                ReferenceFrame::World => col,
                // Velocity of the frame origin p: v_O + w x p.
                ReferenceFrame::LocalWorldAligned => Motion::new(
                    col.linear + col.angular.cross(&world_x_frame.translation),
                    col.angular,
                ),
                ReferenceFrame::Local => world_x_frame.act_inv_motion(&col),
            };
            set_col(out, k, &mapped);
        }
        match body.parent {
            Some(p) => b = p,
            None => break,
        }
    }
    Ok(())
}

/// Spatial velocity of frame `frame` in `reference`. Needs forward kinematics with v.
pub fn frame_velocity(model: &Model, data: &Data, frame: usize, reference: ReferenceFrame) -> Result<Motion, DynamicsInputError> {
    check_frame(model, data, frame)?;
    let f = &model.frames[frame];
    let v_local = f.body_X_frame.act_inv_motion(&data.v[f.body]);
    Ok(express_local(data, f, &v_local, reference))
}

/// Classical acceleration of frame `frame` in `reference`: the linear part is the second
/// derivative of the frame origin's position (not the spatial acceleration), the angular part
/// the angular acceleration. Needs forward kinematics with accelerations; with `a = 0` it is the
/// Jacobian drift `dJ/dt v` of the frame in that reference (for [`ReferenceFrame::World`] the
/// linear part is that of the origin point, as in Pinocchio).
pub fn frame_classical_acceleration(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
) -> Result<Motion, DynamicsInputError> {
    check_frame(model, data, frame)?;
    let f = &model.frames[frame];
    let v_local = f.body_X_frame.act_inv_motion(&data.v[f.body]);
    let a_local = f.body_X_frame.act_inv_motion(&data.a[f.body]);
    // Classical = spatial + w x v for the frame-origin point (Featherstone 2008, eq. 2.48).
    let classical = Motion::new(a_local.linear + v_local.angular.cross(&v_local.linear), a_local.angular);
    let r = data.world_X_body[f.body].rotation * f.body_X_frame.rotation;
    Ok(match reference {
        ReferenceFrame::Local => classical,
        ReferenceFrame::LocalWorldAligned | ReferenceFrame::World => {
            Motion::new(r * classical.linear, r * classical.angular)
        }
    })
}

fn express_local(data: &Data, f: &crate::model::Frame, m_local: &Motion, reference: ReferenceFrame) -> Motion {
    let world_x_frame = data.world_X_body[f.body].compose(&f.body_X_frame);
    match reference {
        ReferenceFrame::Local => *m_local,
        ReferenceFrame::LocalWorldAligned => {
            Motion::new(world_x_frame.rotation * m_local.linear, world_x_frame.rotation * m_local.angular)
        }
        ReferenceFrame::World => world_x_frame.act_motion(m_local),
    }
}
