//! Composite rigid-body algorithm: the joint-space mass matrix M(q) (Featherstone 2008,
//! section 6.2, table 6.2).
//!
//! Owns the leaf-to-root composite-inertia sweep. Writes `Data::{parent_X_body, world_X_body,
//! ycrb, mass_matrix}`; both triangles of the mass matrix are filled. Entries
//! coupling joints on different branches are structurally zero: they are never written, so
//! they keep the zeros `Data::new` put there.

use crate::data::Data;
use crate::forward_kinematics::placements;
use crate::input::{check_q, DynamicsInputError};
use crate::model::Model;

/// Mass matrix. Input `q` (nq). Result: `data.mass_matrix` (nv x nv, symmetric, both triangles).
/// Needs nothing up to date beforehand.
pub fn crba(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsInputError> {
    check_q(model, data, q)?;
    placements(model, data, q);
    for (i, body) in model.bodies.iter().enumerate() {
        data.ycrb[i] = body.origin_inertia;
    }
    let m = &mut data.mass_matrix;
    for i in (1..model.nbodies()).rev() {
        let body = &model.bodies[i];
        let vi = body.idx_v;
        // F = Ic_i S_i, then carried to every ancestor: M[j, i] = S_j^T F (table 6.2).
        let mut f = data.ycrb[i].mul_motion(&body.joint.subspace());
        m[(vi, vi)] = body.joint.subspace().dot_force(&f);
        let mut j = i;
        loop {
            let parent = model.bodies[j].parent.unwrap_or(0);
            f = data.parent_X_body[j].act_force(&f);
            j = parent;
            if j == 0 {
                for k in 0..3 {
                    m[(k, vi)] = f.linear[k];
                    m[(k + 3, vi)] = f.angular[k];
                    m[(vi, k)] = f.linear[k];
                    m[(vi, k + 3)] = f.angular[k];
                }
                break;
            }
            let vj = model.bodies[j].idx_v;
            let mji = model.bodies[j].joint.subspace().dot_force(&f);
            m[(vj, vi)] = mji;
            m[(vi, vj)] = mji;
        }
        let parent = body.parent.unwrap_or(0);
        let carried = data.ycrb[i].transformed(&data.parent_X_body[i]);
        data.ycrb[parent].add_assign(&carried);
    }
    let base = data.ycrb[0].to_matrix();
    for r in 0..6 {
        for c in 0..6 {
            m[(r, c)] = base[(r, c)];
        }
    }
    Ok(())
}
