//! Scratch memory and results of the algorithms.
//!
//! Owns [`Data`]: every buffer an algorithm writes, sized once by [`Data::new`] from a
//! [`Model`], so that no algorithm call allocates. Field docs say which algorithm fills them.
//! It holds no model parameters (those live in [`Model`] and never change).

use nalgebra::{DMatrix, DVector, Matrix6, Vector3, Vector6};

use crate::model::Model;
use crate::spatial::{Force, Motion, OriginInertia, Se3};

/// Results and scratch buffers for one [`Model`]. Create with [`Data::new`]; reuse across calls.
#[derive(Clone, Debug)]
#[allow(non_snake_case)]
pub struct Data {
    /// `parent_X_body` for each body at the last q (forward kinematics).
    pub parent_X_body: Vec<Se3>,
    /// `world_X_body` for each body (forward kinematics).
    pub world_X_body: Vec<Se3>,
    /// `world_X_frame` for each frame ([`crate::forward_kinematics::update_frame_placements`]).
    pub world_X_frame: Vec<Se3>,
    /// Spatial velocity of each body, body frame (forward kinematics with v).
    pub v: Vec<Motion>,
    /// Spatial acceleration of each body, body frame, gravity excluded (forward kinematics with a;
    /// RNEA; ABA).
    pub a: Vec<Motion>,
    /// Spatial acceleration including the fictitious gravity acceleration (RNEA).
    pub a_gf: Vec<Motion>,
    /// Velocity-product acceleration `v_i x S_i qd_i` of each body, body frame (ABA).
    pub c: Vec<Motion>,
    /// Net spatial force transmitted by each joint, child body frame (RNEA).
    pub f: Vec<Force>,
    /// Composite rigid-body inertia of each subtree, body frame (CRBA).
    pub ycrb: Vec<OriginInertia>,
    /// Composite rigid-body inertia of each subtree, world frame (centroidal algorithms).
    pub world_ycrb: Vec<OriginInertia>,
    /// Articulated-body inertia of each body, body frame (ABA).
    pub ia: Vec<Matrix6<f64>>,
    /// Articulated bias force of each body, body frame, `[f; n]` (ABA).
    pub pa: Vec<Vector6<f64>>,
    /// `U = IA S` of each one-dof joint (ABA).
    pub u_col: Vec<Vector6<f64>>,
    /// `1 / (S^T U)` of each one-dof joint (ABA).
    pub d_inv: Vec<f64>,
    /// `tau - S^T pA` of each one-dof joint (ABA).
    pub u_bias: Vec<f64>,
    /// Joint-space mass matrix M(q), nv x nv, both triangles filled (CRBA).
    pub mass_matrix: DMatrix<f64>,
    /// Generalised forces from the last RNEA call, nv.
    pub tau: DVector<f64>,
    /// Nonlinear effects C(q, v) v + g(q), nv ([`crate::rnea::nonlinear_effects`]).
    pub nle: DVector<f64>,
    /// Generalised accelerations from the last ABA call, nv.
    pub ddq: DVector<f64>,
    /// World-frame spatial Jacobian columns of every joint, 6 x nv
    /// ([`crate::jacobian::compute_joint_jacobians`]).
    pub joint_jacobians_world: DMatrix<f64>,
    /// Centre of mass in world, m ([`crate::centroidal`]).
    pub com: Vector3<f64>,
    /// Centre-of-mass velocity in world, m/s ([`crate::centroidal::center_of_mass`]).
    pub vcom: Vector3<f64>,
    /// Jacobian of the centre of mass, 3 x nv, world axes
    /// ([`crate::centroidal::jacobian_center_of_mass`]).
    pub jcom: DMatrix<f64>,
    /// Centroidal momentum matrix A_g, 6 x nv: rows `[linear; angular about the CoM]`, world
    /// axes ([`crate::centroidal::ccrba`]).
    pub ag: DMatrix<f64>,
    /// Centroidal momentum `A_g v` ([`crate::centroidal::ccrba`]).
    pub hg: Vector6<f64>,
    /// Rate of centroidal momentum `A_g a + dA_g v`
    /// ([`crate::centroidal::centroidal_momentum_time_variation`]).
    pub dhg: Vector6<f64>,
    /// Mass of each body's subtree, kg (centroidal algorithms).
    pub subtree_mass: Vec<f64>,
}

impl Data {
    /// Sizes every buffer for `model`. This is the only allocating call.
    pub fn new(model: &Model) -> Self {
        let nb = model.nbodies();
        let nv = model.nv;
        Self {
            parent_X_body: vec![Se3::identity(); nb],
            world_X_body: vec![Se3::identity(); nb],
            world_X_frame: vec![Se3::identity(); model.frames.len()],
            v: vec![Motion::zero(); nb],
            a: vec![Motion::zero(); nb],
            a_gf: vec![Motion::zero(); nb],
            c: vec![Motion::zero(); nb],
            f: vec![Force::zero(); nb],
            ycrb: vec![OriginInertia::default(); nb],
            world_ycrb: vec![OriginInertia::default(); nb],
            ia: vec![Matrix6::zeros(); nb],
            pa: vec![Vector6::zeros(); nb],
            u_col: vec![Vector6::zeros(); nb],
            d_inv: vec![0.0; nb],
            u_bias: vec![0.0; nb],
            mass_matrix: DMatrix::zeros(nv, nv),
            tau: DVector::zeros(nv),
            nle: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
            joint_jacobians_world: DMatrix::zeros(6, nv),
            com: Vector3::zeros(),
            vcom: Vector3::zeros(),
            jcom: DMatrix::zeros(3, nv),
            ag: DMatrix::zeros(6, nv),
            hg: Vector6::zeros(),
            dhg: Vector6::zeros(),
            subtree_mass: vec![0.0; nb],
        }
    }
}
