//! The robot's configuration `q` and velocity `v` as the balance tick assembles them (the base
//! from the state estimate, the joints as measured, in model order), and what the tick computes
//! at them: each foot's virtual force from the sensed joint torques and its velocity (section
//! 5.3, for contact detection and the estimator's load weights), and the centre of mass.
//!
//! `q` holds the base position, its orientation as x, y, z, w, then the joints; `v` the base's
//! linear and angular velocity in the base frame, then the joints'. The kinematics are computed
//! in a `Data` the caller lends (the controller's one, which the estimator uses too: nothing is
//! kept in it between computations). Buffers are sized at construction; nothing here allocates
//! afterwards.

use cairn_robots::centroidal::center_of_mass;
use cairn_robots::forward_kinematics::update_frame_placements;
use cairn_robots::jacobian::{compute_joint_jacobians, frame_jacobian};
use cairn_robots::{Data, DynamicsInputError, Model, ReferenceFrame};
use nalgebra::{DMatrix, Matrix3, UnitQuaternion, Vector3};

use crate::contact::LEGS;
use crate::estimator::EstimatorState;

/// Each foot's virtual force and velocity, world axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootMeasurements {
    /// The force the ground exerts on each foot, from the sensed torques, N.
    pub force_world_n: [Vector3<f64>; LEGS],
    /// Each foot's velocity, m/s.
    pub velocity_world_m_s: [Vector3<f64>; LEGS],
}

/// `q`, `v` and a frame Jacobian's buffer.
#[derive(Debug, Clone)]
pub struct RobotKinematics {
    q: Vec<f64>,
    v: Vec<f64>,
    /// One foot's frame Jacobian, 6 x nv.
    jacobian: DMatrix<f64>,
}

/// Column `k` of the linear (top three) rows of a frame Jacobian.
fn linear_column(jacobian: &DMatrix<f64>, k: usize) -> Vector3<f64> {
    Vector3::new(jacobian[(0, k)], jacobian[(1, k)], jacobian[(2, k)])
}

impl RobotKinematics {
    /// Buffers for `model`, at its neutral configuration at rest.
    pub fn new(model: &Model) -> Self {
        Self { q: model.neutral(), v: vec![0.0; model.nv], jacobian: DMatrix::zeros(6, model.nv) }
    }

    /// The configuration.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// The velocity.
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// The base at `position_world_m` with `orientation`, moving at `linear_velocity_body_m_s`
    /// and `angular_velocity_body_rad_s` (base frame), the joints at `q_joints`, `qd_joints`.
    pub fn set(
        &mut self,
        position_world_m: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        linear_velocity_body_m_s: &Vector3<f64>,
        angular_velocity_body_rad_s: &Vector3<f64>,
        q_joints: &[f64],
        qd_joints: &[f64],
    ) {
        self.q[..3].copy_from_slice(position_world_m.as_slice());
        // A quaternion's coordinates are stored x, y, z, w.
        self.q[3..7].copy_from_slice(orientation.quaternion().coords.as_slice());
        self.q[7..].copy_from_slice(q_joints);
        self.v[..3].copy_from_slice(linear_velocity_body_m_s.as_slice());
        self.v[3..6].copy_from_slice(angular_velocity_body_rad_s.as_slice());
        self.v[6..].copy_from_slice(qd_joints);
    }

    /// The base where estimate `s` puts it, the joints at `q_joints`, `qd_joints`.
    pub fn set_from_estimate(&mut self, s: &EstimatorState, q_joints: &[f64], qd_joints: &[f64]) {
        let r = s.base_orientation_world;
        let v_body = r.inverse() * s.base_velocity_world_m_s;
        self.set(&s.base_position_world_m, &r, &v_body, &s.base_angular_velocity_body_rad_s, q_joints, qd_joints);
    }

    /// The virtual force of each foot from the sensed joint torques `tau_joints` (model order),
    /// and each foot's velocity, at `q` and `v` (in `data`). A leg in `swinging` has the
    /// feed-forward `tau_ff` it was commanded taken off first. A foot whose Jacobian cannot be
    /// computed gets zeros.
    pub fn foot_forces_and_velocities(&mut self, model: &Model, data: &mut Data, feet: &[usize; LEGS], tau_joints: &[f64], tau_ff: &[f64], swinging: [bool; LEGS]) -> FootMeasurements {
        let mut forces = [Vector3::zeros(); LEGS];
        let mut velocities = [Vector3::zeros(); LEGS];
        if compute_joint_jacobians(model, data, &self.q).is_err() {
            return FootMeasurements { force_world_n: forces, velocity_world_m_s: velocities };
        }
        for (leg, force) in forces.iter_mut().enumerate() {
            if frame_jacobian(model, data, feet[leg], ReferenceFrame::LocalWorldAligned, &mut self.jacobian).is_err() {
                continue;
            }
            // J_j^T f = -tau on the leg's joints (leg gravity neglected): f = -(A A^T)^-1 A tau.
            let mut aat = Matrix3::zeros();
            let mut at = Vector3::zeros();
            // A swinging leg's sensed torque is mostly the feed-forward that moves it through
            // the air (the sensed torque is the motor's, one bus cycle old): only the rest, the
            // impedance's answer to a deviation, is evidence of contact.
            for (k, (&tau, &ff)) in tau_joints.iter().zip(tau_ff).enumerate() {
                let col = linear_column(&self.jacobian, 6 + k);
                aat += col * col.transpose();
                at += col * (tau - if swinging[leg] { ff } else { 0.0 });
            }
            if let Some(inv) = aat.try_inverse() {
                *force = -(inv * at);
            }
            let mut vel = Vector3::zeros();
            for (k, vk) in self.v.iter().enumerate() {
                vel += linear_column(&self.jacobian, k) * *vk;
            }
            velocities[leg] = vel;
        }
        FootMeasurements { force_world_n: forces, velocity_world_m_s: velocities }
    }

    /// The centre of mass and its velocity, world, at `q` and `v` (in `data`).
    pub fn center_of_mass(&self, model: &Model, data: &mut Data) -> Result<(Vector3<f64>, Vector3<f64>), DynamicsInputError> {
        center_of_mass(model, data, &self.q, &self.v)?;
        Ok((data.com, data.vcom))
    }

    /// The centre of mass's height above the mean height of `feet`, at `q` (in `data`).
    pub fn com_height_over_feet_m(&self, model: &Model, data: &mut Data, feet: &[usize; LEGS]) -> Result<f64, DynamicsInputError> {
        let (com, _) = self.center_of_mass(model, data)?;
        update_frame_placements(model, data);
        let foot_z = feet.iter().map(|&f| data.world_X_frame[f].translation.z).sum::<f64>() / LEGS as f64;
        Ok(com.z - foot_z)
    }
}
