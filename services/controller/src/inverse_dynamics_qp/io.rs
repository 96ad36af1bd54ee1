//! What one QP tick takes and gives: the foot and body references, the input and the output,
//! and the input check that runs before anything is computed.

use cairn_robots::Model;
use nalgebra::{DVector, UnitQuaternion, Vector3, Vector6};

use super::config::QpSolver;
use super::error::InverseDynamicsQpSolveError;
use super::status::QpStatus;
use crate::dense_qp::DenseQpSolveError;

/// One foot's contact state and swing reference, in world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootInput {
    /// True when the foot is in contact: it gets friction-basis forces and may not accelerate.
    /// False: it gets no force and tracks the swing reference below.
    pub in_contact: bool,
    /// Contact surface normal, world frame (need not be unit length). Used in contact.
    pub contact_normal_world: Vector3<f64>,
    /// Desired foot position, world frame, m. Used in swing.
    pub position_world: Vector3<f64>,
    /// Desired foot velocity, world frame, m/s. Used in swing.
    pub velocity_world: Vector3<f64>,
    /// Feed-forward foot acceleration, world frame, m/s^2. Used in swing.
    pub acceleration_world: Vector3<f64>,
}

impl FootInput {
    /// A foot in contact with flat ground (normal world +z).
    pub fn in_contact_flat() -> Self {
        Self {
            in_contact: true,
            contact_normal_world: Vector3::z(),
            position_world: Vector3::zeros(),
            velocity_world: Vector3::zeros(),
            acceleration_world: Vector3::zeros(),
        }
    }
}

/// Desired body orientation and its derivatives.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyOrientationTarget {
    /// Desired orientation of the base in world (`world_R_base`).
    pub world_R_base: UnitQuaternion<f64>,
    /// Desired angular velocity, world frame, rad/s.
    pub angular_velocity_world: Vector3<f64>,
    /// Feed-forward angular acceleration, world frame, rad/s^2.
    pub angular_acceleration_world: Vector3<f64>,
}

/// What one QP tick needs.
#[derive(Debug, Clone, Copy)]
pub struct InverseDynamicsQpInput<'a> {
    /// Configuration, nq = 7 + n (Pinocchio free flyer: base position, quaternion x y z w, joints).
    pub q: &'a [f64],
    /// Velocity, nv = 6 + n (base linear and angular velocity in the base frame, joints).
    pub v: &'a [f64],
    /// One entry per foot, in the order of the foot frames given to
    /// [`InverseDynamicsQp::new`](super::InverseDynamicsQp::new).
    pub feet: &'a [FootInput],
    /// Desired linear momentum rate from [`crate::momentum::momentum_rate`], world frame, N: the
    /// desired sum of contact forces (it includes the weight, see [`crate::inverse_dynamics_qp`]).
    pub linear_momentum_rate_world_n: Vector3<f64>,
    /// Body orientation reference.
    pub body_orientation: BodyOrientationTarget,
    /// Privileged joint positions `q_p` of eq 25, n, rad, in the model's joint order (that of
    /// `q[7..]`; the nominal stance, usually). The privileged velocity `qd_p` is zero.
    pub privileged_joint_positions_rad: &'a [f64],
}

/// What one QP tick produces. Sized by
/// [`InverseDynamicsQp::new_output`](super::InverseDynamicsQp::new_output).
#[derive(Debug, Clone)]
pub struct InverseDynamicsQpOutput {
    /// Solver outcome of the last solve.
    pub status: QpStatus,
    /// Iterations of the solver that produced the last solution ([`Self::solver_used`]):
    /// clarabel's interior-point iterations or the dense solver's active-set iterations.
    pub iterations: u32,
    /// The solver whose solution this is: clarabel when configured, or when the dense solver
    /// failed this tick (then [`Self::dense_error`] says why).
    pub solver_used: QpSolver,
    /// Why the dense solver failed this tick (the tick fell back to clarabel); `None` when it
    /// succeeded or is not configured.
    pub dense_error: Option<DenseQpSolveError>,
    /// Joint accelerations `qdd*`, nv (base first, base frame).
    pub qdd: DVector<f64>,
    /// Contact force of each foot, world frame, N (zero for feet not in contact).
    pub contact_forces_world_n: Vec<Vector3<f64>>,
    /// Basis magnitudes `rho` of each foot (`m` per foot, zero for feet not in contact), N.
    pub rho_n: Vec<f64>,
    /// Feed-forward joint torques `tau` of eq 19, n, N m, in the model's joint order.
    pub joint_torques_nm: DVector<f64>,
    /// Floating-base rows of `M qdd + h - J^T f` (should be zero: the base is unactuated), for
    /// monitoring: `[force; torque]` in the base frame.
    pub base_wrench_residual: Vector6<f64>,
    /// Desired minus achieved sum of contact forces, world frame, N: nonzero when the request
    /// exceeds what friction, the force bounds or the other tasks allow.
    pub linear_momentum_error_n: Vector3<f64>,
    /// True when this tick set clarabel up afresh (first tick, contact change, reuse off);
    /// false when it overwrote the kept solver's data or did not use clarabel.
    pub fresh_setup: bool,
}


/// Refuses an input or an output that does not fit the QP built for `nv` velocities, `nf` feet
/// and `nb` basis vectors per foot, or an input that is not finite.
pub(super) fn check_input(
    model: &Model,
    nv: usize,
    nf: usize,
    nb: usize,
    input: &InverseDynamicsQpInput,
    out: &InverseDynamicsQpOutput,
) -> Result<(), InverseDynamicsQpSolveError> {
    let nj = nv - 6;
    let lengths = [
        ("q", model.nq, input.q.len()),
        ("v", nv, input.v.len()),
        ("feet", nf, input.feet.len()),
        ("privileged_joint_positions_rad", nj, input.privileged_joint_positions_rad.len()),
        ("out.qdd", nv, out.qdd.len()),
        ("out.contact_forces_world_n", nf, out.contact_forces_world_n.len()),
        ("out.rho_n", nf * nb, out.rho_n.len()),
        ("out.joint_torques_nm", nj, out.joint_torques_nm.len()),
    ];
    for (argument, expected, got) in lengths {
        if expected != got {
            return Err(InverseDynamicsQpSolveError::WrongLength { argument, expected, got });
        }
    }
    let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    let t = &input.body_orientation;
    let checks: [(&'static str, bool); 7] = [
        ("q", finite(input.q)),
        ("v", finite(input.v)),
        ("privileged_joint_positions_rad", finite(input.privileged_joint_positions_rad)),
        ("linear_momentum_rate_world_n", finite(input.linear_momentum_rate_world_n.as_slice())),
        ("body_orientation", finite(t.world_R_base.coords.as_slice()) && finite(t.angular_velocity_world.as_slice()) && finite(t.angular_acceleration_world.as_slice())),
        (
            "feet",
            input.feet.iter().all(|f| {
                finite(f.position_world.as_slice()) && finite(f.velocity_world.as_slice()) && finite(f.acceleration_world.as_slice())
            }),
        ),
        ("q quaternion", input.q.len() >= 7 && input.q[3..7].iter().map(|x| x * x).sum::<f64>() > 0.0),
    ];
    if let Some((argument, _)) = checks.iter().find(|(_, ok)| !ok) {
        return Err(InverseDynamicsQpSolveError::NotFinite { argument });
    }
    Ok(())
}
