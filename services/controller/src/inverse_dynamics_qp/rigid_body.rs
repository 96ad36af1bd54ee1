//! The rigid-body terms of one tick at `(q, v)`, from `cairn_robots`: the mass matrix `H` and
//! the nonlinear effects `C` of eq 19, the centroidal momentum matrix `A` of eq 21, and per foot
//! the linear Jacobian `J_c`, the drift `dJ_c v` of eq 22, and the foot's position and velocity.

use cairn_robots::centroidal::ccrba;
use cairn_robots::crba::crba;
use cairn_robots::forward_kinematics::{forward_kinematics_acceleration, update_frame_placements};
use cairn_robots::jacobian::{compute_joint_jacobians, frame_classical_acceleration, frame_jacobian, frame_velocity};
use cairn_robots::rnea::nonlinear_effects;
use cairn_robots::{Data, DynamicsInputError, Model, ReferenceFrame};
use nalgebra::{DMatrix, Vector3};

/// Buffers sized for the model and its feet, refilled every tick by [`Self::update`].
pub(super) struct RigidBodyTerms {
    /// `data.mass_matrix` is `H`, `data.nle` is `C`, `data.ag` is `A`.
    pub data: Data,
    /// Zero joint accelerations, nv: forward kinematics with them gives the drift.
    pub zero_nv: Vec<f64>,
    frame_jacobian_6: DMatrix<f64>,
    /// Linear Jacobian rows of every foot, world axes at the foot point, 3 per foot x nv.
    pub foot_jacobians: DMatrix<f64>,
    /// `dJ_c v` of every foot, world axes at the foot point.
    pub foot_drift: Vec<Vector3<f64>>,
    pub foot_position: Vec<Vector3<f64>>,
    pub foot_velocity: Vec<Vector3<f64>>,
}

impl RigidBodyTerms {
    pub fn new(model: &Model, feet: usize) -> Self {
        let nv = model.nv;
        Self {
            data: Data::new(model),
            zero_nv: vec![0.0; nv],
            frame_jacobian_6: DMatrix::zeros(6, nv),
            foot_jacobians: DMatrix::zeros(3 * feet, nv),
            foot_drift: vec![Vector3::zeros(); feet],
            foot_position: vec![Vector3::zeros(); feet],
            foot_velocity: vec![Vector3::zeros(); feet],
        }
    }

    /// Computes every term at `(q, v)` for the feet at `foot_frames`.
    pub fn update(&mut self, model: &Model, foot_frames: &[usize], q: &[f64], v: &[f64]) -> Result<(), DynamicsInputError> {
        let nv = model.nv;
        crba(model, &mut self.data, q)?;
        nonlinear_effects(model, &mut self.data, q, v)?;
        compute_joint_jacobians(model, &mut self.data, q)?;
        for (i, &frame) in foot_frames.iter().enumerate() {
            frame_jacobian(model, &self.data, frame, ReferenceFrame::LocalWorldAligned, &mut self.frame_jacobian_6)?;
            for r in 0..3 {
                for c in 0..nv {
                    self.foot_jacobians[(3 * i + r, c)] = self.frame_jacobian_6[(r, c)];
                }
            }
        }
        forward_kinematics_acceleration(model, &mut self.data, q, v, &self.zero_nv)?;
        update_frame_placements(model, &mut self.data);
        for (i, &frame) in foot_frames.iter().enumerate() {
            // With a = 0 the classical acceleration is the drift dJ v (world axes, foot point).
            self.foot_drift[i] = frame_classical_acceleration(model, &self.data, frame, ReferenceFrame::LocalWorldAligned)?.linear;
            self.foot_velocity[i] = frame_velocity(model, &self.data, frame, ReferenceFrame::LocalWorldAligned)?.linear;
            self.foot_position[i] = self.data.world_X_frame[frame].translation;
        }
        ccrba(model, &mut self.data, q, v)?;
        Ok(())
    }

    /// Entry `c` of `J_foot^T f` (column `c` of the foot's Jacobian rows dotted with `f`, world
    /// axes): how a force `f` at the foot acts on coordinate `c`.
    pub fn jacobian_transpose_times(&self, foot: usize, c: usize, f: &Vector3<f64>) -> f64 {
        self.foot_jacobians[(3 * foot, c)] * f.x + self.foot_jacobians[(3 * foot + 1, c)] * f.y + self.foot_jacobians[(3 * foot + 2, c)] * f.z
    }
}
