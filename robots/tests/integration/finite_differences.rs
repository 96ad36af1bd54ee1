//! Derivatives checked against central finite differences along q(t) = q (+) v t, and energy
//! conservation of ABA. Finite differences use h = 1e-6 (FD_STEP); their error is about
//! h^2 + eps / h ~ 1e-10 of the scale, checked at FD_TOL = 1e-6 relative.

use cairn_robots::aba::aba;
use cairn_robots::centroidal::{ccrba, center_of_mass, centroidal_momentum_time_variation, jacobian_center_of_mass};
use cairn_robots::crba::crba;
use cairn_robots::forward_kinematics::{forward_kinematics, forward_kinematics_acceleration, update_frame_placements};
use cairn_robots::jacobian::{compute_joint_jacobians, frame_classical_acceleration, frame_jacobian, frame_velocity};
use cairn_robots::model::Model;
use cairn_robots::{Data, ReferenceFrame};
use crate::common::*;
use nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use proptest::prelude::*;

fn shifted(model: &Model, q: &[f64], v: &[f64], t: f64) -> Vec<f64> {
    let mut out = vec![0.0; model.nq];
    model.integrate(q, v, t, &mut out);
    out
}

fn frame_pose(model: &Model, data: &mut Data, q: &[f64], frame: usize) -> (Vector3<f64>, Rotation3<f64>) {
    forward_kinematics(model, data, q).unwrap();
    update_frame_placements(model, data);
    let x = data.world_X_frame[frame];
    (x.translation, Rotation3::from_matrix_unchecked(x.rotation))
}

/// Every frame's Jacobian column k (world-aligned) equals the finite-difference velocity of
/// the frame along coordinate k, and the three reference frames agree with frame_velocity.
fn check_frame_jacobians(model: &Model, seed: u64) {
    let (q, v, _) = random_state(model, seed);
    let mut data = Data::new(model);
    let mut j = DMatrix::zeros(6, model.nv);
    for frame in 0..model.frames.len() {
        compute_joint_jacobians(model, &mut data, &q).unwrap();
        frame_jacobian(model, &data, frame, ReferenceFrame::LocalWorldAligned, &mut j).unwrap();
        for k in 0..model.nv {
            let mut e = vec![0.0; model.nv];
            e[k] = 1.0;
            let (p1, r1) = frame_pose(model, &mut data, &shifted(model, &q, &e, FD_STEP), frame);
            let (p0, r0) = frame_pose(model, &mut data, &shifted(model, &q, &e, -FD_STEP), frame);
            let lin = (p1 - p0) / (2.0 * FD_STEP);
            // Quaternion log: accurate at tiny angles, unlike acos of the trace.
            let ang = nalgebra::UnitQuaternion::from_rotation_matrix(&(r1 * r0.inverse())).scaled_axis() / (2.0 * FD_STEP);
            let col: Vec<f64> = j.column(k).iter().copied().collect();
            assert_close(&format!("frame {} column {k}", model.frames[frame].name), &col, &[lin.as_slice(), ang.as_slice()].concat(), FD_TOL);
        }
        // Velocities in every reference frame agree with J v.
        forward_kinematics_acceleration(model, &mut data, &q, &v, &vec![0.0; model.nv]).unwrap();
        compute_joint_jacobians(model, &mut data, &q).unwrap();
        for reference in [ReferenceFrame::Local, ReferenceFrame::World, ReferenceFrame::LocalWorldAligned] {
            frame_jacobian(model, &data, frame, reference, &mut j).unwrap();
            let jv = &j * DVector::from_column_slice(&v);
            let fv = frame_velocity(model, &data, frame, reference).unwrap().to_vector();
            assert_close(&format!("J v vs frame velocity {reference:?}"), jv.as_slice(), fv.as_slice(), IDENTITY_TOL);
        }
    }
}

/// dJ/dt v (world-aligned, linear and angular) equals the finite difference of J(q(t)) v.
fn check_jacobian_drift(model: &Model, seed: u64) {
    let (q, v, _) = random_state(model, seed);
    let mut data = Data::new(model);
    let mut j = DMatrix::zeros(6, model.nv);
    let vv = DVector::from_column_slice(&v);
    for frame in 0..model.frames.len() {
        let mut jv_at = |t: f64, data: &mut Data| {
            compute_joint_jacobians(model, data, &shifted(model, &q, &v, t)).unwrap();
            frame_jacobian(model, data, frame, ReferenceFrame::LocalWorldAligned, &mut j).unwrap();
            &j * &vv
        };
        let fd = (jv_at(FD_STEP, &mut data) - jv_at(-FD_STEP, &mut data)) / (2.0 * FD_STEP);
        forward_kinematics_acceleration(model, &mut data, &q, &v, &vec![0.0; model.nv]).unwrap();
        let drift = frame_classical_acceleration(model, &data, frame, ReferenceFrame::LocalWorldAligned).unwrap();
        assert_close(&format!("drift of {}", model.frames[frame].name), drift.to_vector().as_slice(), fd.as_slice(), FD_TOL);
    }
}

/// vcom, J_com v and A_g/m agree; vcom is the derivative of com; dA_g v that of A_g v.
fn check_centroidal(model: &Model, seed: u64) {
    let (q, v, a) = random_state(model, seed);
    let mut data = Data::new(model);
    let mass = model.total_mass();
    let com_at = |t: f64, data: &mut Data| {
        center_of_mass(model, data, &shifted(model, &q, &v, t), &v).unwrap();
        data.com
    };
    let fd = (com_at(FD_STEP, &mut data) - com_at(-FD_STEP, &mut data)) / (2.0 * FD_STEP);
    center_of_mass(model, &mut data, &q, &v).unwrap();
    let vcom = data.vcom;
    assert_close("vcom vs d com / dt", vcom.as_slice(), fd.as_slice(), FD_TOL);

    jacobian_center_of_mass(model, &mut data, &q).unwrap();
    let jcom = data.jcom.clone();
    assert_close("J_com v vs vcom", (&jcom * DVector::from_column_slice(&v)).as_slice(), vcom.as_slice(), IDENTITY_TOL);
    ccrba(model, &mut data, &q, &v).unwrap();
    let ag_lin = data.ag.rows(0, 3).into_owned();
    assert_close("A_g linear rows vs m J_com", &mat_slice(&ag_lin), &mat_slice(&(jcom * mass)), IDENTITY_TOL);
    assert_close("h_g linear vs m vcom", &data.hg.as_slice()[..3], (vcom * mass).as_slice(), IDENTITY_TOL);

    let hg_at = |t: f64, data: &mut Data| {
        ccrba(model, data, &shifted(model, &q, &v, t), &v).unwrap();
        data.hg
    };
    let fd = (hg_at(FD_STEP, &mut data) - hg_at(-FD_STEP, &mut data)) / (2.0 * FD_STEP);
    let zero = vec![0.0; model.nv];
    centroidal_momentum_time_variation(model, &mut data, &q, &v, &zero).unwrap();
    assert_close("dA_g v vs d(A_g v)/dt", data.dhg.as_slice(), fd.as_slice(), FD_TOL);

    // With an acceleration: dh_g = A_g a + dA_g v.
    let dag_v = data.dhg;
    centroidal_momentum_time_variation(model, &mut data, &q, &v, &a).unwrap();
    let dhg = data.dhg;
    ccrba(model, &mut data, &q, &v).unwrap();
    let expected = &data.ag * DVector::from_column_slice(&a) + DVector::from_column_slice(dag_v.as_slice());
    assert_close("dh_g vs A_g a + dA_g v", dhg.as_slice(), expected.as_slice(), IDENTITY_TOL);
}

#[test]
fn llama_frame_jacobians_match_finite_differences() {
    check_frame_jacobians(&llama(), 1);
}

#[test]
fn llama_jacobian_drift_matches_finite_differences() {
    check_jacobian_drift(&llama(), 2);
}

#[test]
fn llama_centroidal_quantities_match_finite_differences_and_each_other() {
    for seed in 0..5 {
        check_centroidal(&llama(), seed);
    }
}

#[test]
fn a1_derivatives_match_finite_differences() {
    let m = a1();
    check_frame_jacobians(&m, 4);
    check_jacobian_drift(&m, 5);
    check_centroidal(&m, 6);
}

/// Kinetic energy 1/2 v^T M v.
fn energy(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> f64 {
    crba(model, data, q).unwrap();
    let vv = DVector::from_column_slice(v);
    0.5 * vv.dot(&(&data.mass_matrix * &vv))
}

/// Runge-Kutta-Munthe-Kaas (order 4) step on the configuration manifold: the stages live in
/// the tangent space at q, mapped through dexp^-1 truncated after the bracket terms that matter
/// at order 4 (the joint part is Euclidean and exact).
fn rkmk4_step(model: &Model, data: &mut Data, q: &[f64], v: &[f64], dt: f64, q_out: &mut [f64], v_out: &mut [f64]) {
    use cairn_robots::spatial::Motion;
    let nv = model.nv;
    let zero_tau = vec![0.0; nv];
    let dexpinv = |xi: &[f64], w: &[f64]| -> Vec<f64> {
        let x = Motion::new(Vector3::new(xi[0], xi[1], xi[2]), Vector3::new(xi[3], xi[4], xi[5]));
        let u = Motion::new(Vector3::new(w[0], w[1], w[2]), Vector3::new(w[3], w[4], w[5]));
        let b1 = x.cross_motion(&u);
        let b2 = x.cross_motion(&b1);
        let base = u.add(&b1.scale(-0.5)).add(&b2.scale(1.0 / 12.0)).to_vector();
        let mut out = w.to_vec();
        out[..6].copy_from_slice(base.as_slice());
        out
    };
    let acc = |qs: &[f64], vs: &[f64], data: &mut Data| {
        aba(model, data, qs, vs, &zero_tau).unwrap();
        data.ddq.as_slice().to_vec()
    };
    let axpy = |x: &[f64], a: f64, y: &[f64]| -> Vec<f64> { x.iter().zip(y).map(|(x, y)| x + a * y).collect() };
    let zero = vec![0.0; nv];
    let mut qs = vec![0.0; model.nq];
    // Stage 1.
    let k1x = dexpinv(&zero, v);
    let k1v = acc(q, v, data);
    // Stage 2.
    let xi2 = axpy(&zero, dt / 2.0, &k1x);
    let v2 = axpy(v, dt / 2.0, &k1v);
    model.integrate(q, &xi2, 1.0, &mut qs);
    let k2x = dexpinv(&xi2, &v2);
    let k2v = acc(&qs, &v2, data);
    // Stage 3.
    let xi3 = axpy(&zero, dt / 2.0, &k2x);
    let v3 = axpy(v, dt / 2.0, &k2v);
    model.integrate(q, &xi3, 1.0, &mut qs);
    let k3x = dexpinv(&xi3, &v3);
    let k3v = acc(&qs, &v3, data);
    // Stage 4.
    let xi4 = axpy(&zero, dt, &k3x);
    let v4 = axpy(v, dt, &k3v);
    model.integrate(q, &xi4, 1.0, &mut qs);
    let k4x = dexpinv(&xi4, &v4);
    let k4v = acc(&qs, &v4, data);
    let xi: Vec<f64> = (0..nv).map(|k| dt / 6.0 * (k1x[k] + 2.0 * k2x[k] + 2.0 * k3x[k] + k4x[k])).collect();
    model.integrate(q, &xi, 1.0, q_out);
    for k in 0..nv {
        v_out[k] = v[k] + dt / 6.0 * (k1v[k] + 2.0 * k2v[k] + 2.0 * k3v[k] + k4v[k]);
    }
}

fn check_energy_conservation(mut model: Model, seed: u64, steps: usize, dt: f64, tol: f64) {
    model.gravity = Vector3::zeros();
    let mut data = Data::new(&model);
    let (mut q, mut v, _) = random_state(&model, seed);
    let e0 = energy(&model, &mut data, &q, &v);
    let mut q1 = q.clone();
    let mut v1 = v.clone();
    for _ in 0..steps {
        rkmk4_step(&model, &mut data, &q, &v, dt, &mut q1, &mut v1);
        std::mem::swap(&mut q, &mut q1);
        std::mem::swap(&mut v, &mut v1);
    }
    let e1 = energy(&model, &mut data, &q, &v);
    let drift = ((e1 - e0) / e0).abs();
    assert!(drift < tol, "relative energy drift {drift:e} over {steps} steps of {dt} s (E0 = {e0})");
}

#[test]
fn llama_energy_is_conserved_when_aba_is_integrated_without_gravity() {
    // 0.5 s at 1 ms with a fourth-order integrator: measured drift 5.5e-13, checked at 1e-10.
    check_energy_conservation(llama(), 11, 500, 1e-3, 1e-10);
}

#[test]
fn energy_integration_test_detects_a_wrong_dynamics_model() {
    // The same check must fail when the dynamics are wrong: integrate with gravity on while
    // measuring only kinetic energy.
    let model = llama();
    let result = std::panic::catch_unwind(|| {
        let mut data = Data::new(&model);
        let (mut q, mut v, _) = random_state(&model, 11);
        let e0 = energy(&model, &mut data, &q, &v);
        let (mut q1, mut v1) = (q.clone(), v.clone());
        for _ in 0..100 {
            rkmk4_step(&model, &mut data, &q, &v, 1e-3, &mut q1, &mut v1);
            std::mem::swap(&mut q, &mut q1);
            std::mem::swap(&mut v, &mut v1);
        }
        let e1 = energy(&model, &mut data, &q, &v);
        assert!(((e1 - e0) / e0).abs() < 1e-10);
    });
    assert!(result.is_err(), "kinetic energy stayed constant under gravity: the check is blind");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    #[test]
    fn random_tree_derivatives_match_finite_differences(seed in any::<u64>(), n in 1usize..10) {
        let model = random_tree(seed, n);
        check_frame_jacobians(&model, seed);
        check_jacobian_drift(&model, seed);
        check_centroidal(&model, seed);
    }

    #[test]
    fn random_tree_energy_is_conserved_without_gravity(seed in any::<u64>(), n in 1usize..8) {
        // Measured drift below 3e-13 on sampled trees; checked at 1e-10.
        check_energy_conservation(random_tree(seed, n), seed, 200, 5e-4, 1e-10);
    }
}
