//! From the solver's `x` to what the tick returns: the contact forces `f_c = beta_c rho_c` of
//! eq 23, and the joint torques of eq 19, `[0; tau] = H qdd + C - sum_c J_c^T f_c`, whose
//! floating-base rows are kept as a residual for monitoring.

use nalgebra::{DVector, Vector3};

use super::contacts::Contacts;
use super::io::InverseDynamicsQpOutput;
use super::rigid_body::RigidBodyTerms;
use super::variables::Variables;

/// The basis magnitudes and contact forces of `x` into `out` (zero for the feet not in contact).
pub(super) fn write_contact_forces(x: &[f64], vars: &Variables, contacts: &Contacts, out: &mut InverseDynamicsQpOutput) {
    let nb = vars.nb;
    out.rho_n.fill(0.0);
    for f in out.contact_forces_world_n.iter_mut() {
        *f = Vector3::zeros();
    }
    for (slot, &foot) in contacts.feet().iter().enumerate() {
        for k in 0..nb {
            let rho = x[vars.rho(slot, k)];
            out.rho_n[foot * nb + k] = rho;
            out.contact_forces_world_n[foot] += contacts.basis(foot, k) * rho;
        }
    }
}

/// Eq 19 with `out.qdd` and `out.contact_forces_world_n`: `M qdd + h - sum_c J_c^T f_c =
/// [0; tau]`, into `out.joint_torques_nm` and `out.base_wrench_residual` (`generalized` is nv
/// of scratch).
pub(super) fn write_joint_torques(rigid_body: &RigidBodyTerms, contacts: &Contacts, generalized: &mut DVector<f64>, out: &mut InverseDynamicsQpOutput) {
    let nv = generalized.len();
    generalized.copy_from(&rigid_body.data.nle);
    generalized.gemv(1.0, &rigid_body.data.mass_matrix, &out.qdd, 1.0);
    for &foot in contacts.feet() {
        let f = out.contact_forces_world_n[foot];
        for c in 0..nv {
            generalized[c] -= rigid_body.jacobian_transpose_times(foot, c, &f);
        }
    }
    for r in 0..6 {
        out.base_wrench_residual[r] = generalized[r];
    }
    for j in 0..nv - 6 {
        out.joint_torques_nm[j] = generalized[6 + j];
    }
}
