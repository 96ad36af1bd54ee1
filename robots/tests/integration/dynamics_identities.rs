//! Algorithms checked against each other on the LLAMA model, the A1 fixture and random trees.
//! Identities hold to 1e-9 relative (IDENTITY_TOL); the scale is the larger infinity norm of the
//! two sides, at least 1.

use cairn_robots::{aba::aba, crba::crba, rnea::{nonlinear_effects, rnea}, Data, Model};
use crate::common::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn check_mass_matrix_spd(model: &Model, q: &[f64]) {
    let mut data = Data::new(model);
    crba(model, &mut data, q).unwrap();
    let m = &data.mass_matrix;
    let asym = (m - m.transpose()).amax();
    assert!(asym <= IDENTITY_TOL * m.amax(), "M is not symmetric: {asym:e}");
    let eig = m.clone().symmetric_eigen().eigenvalues;
    assert!(eig.min() > 0.0, "M is not positive definite: smallest eigenvalue {}", eig.min());
}

fn check_rnea_is_m_a_plus_nle(model: &Model, q: &[f64], v: &[f64], a: &[f64]) {
    let mut data = Data::new(model);
    crba(model, &mut data, q).unwrap();
    nonlinear_effects(model, &mut data, q, v).unwrap();
    rnea(model, &mut data, q, v, a).unwrap();
    let expected = &data.mass_matrix * DVector::from_column_slice(a) + &data.nle;
    assert_close("rnea vs M a + nle", data.tau.as_slice(), expected.as_slice(), IDENTITY_TOL);
}

fn check_crba_matches_rnea_columns(model: &Model, q: &[f64]) {
    let mut data = Data::new(model);
    let zero = vec![0.0; model.nv];
    crba(model, &mut data, q).unwrap();
    let m = data.mass_matrix.clone();
    nonlinear_effects(model, &mut data, q, &zero).unwrap();
    let g = data.nle.clone();
    let mut rebuilt = DMatrix::zeros(model.nv, model.nv);
    for k in 0..model.nv {
        let mut e = zero.clone();
        e[k] = 1.0;
        rnea(model, &mut data, q, &zero, &e).unwrap();
        rebuilt.set_column(k, &(&data.tau - &g));
    }
    assert_close("crba vs rnea columns", &mat_slice(&m), &mat_slice(&rebuilt), IDENTITY_TOL);
}

fn check_aba_inverts_rnea(model: &Model, q: &[f64], v: &[f64], a: &[f64]) {
    let mut data = Data::new(model);
    rnea(model, &mut data, q, v, a).unwrap();
    let tau = data.tau.clone();
    aba(model, &mut data, q, v, tau.as_slice()).unwrap();
    assert_close("aba(rnea(a)) vs a", data.ddq.as_slice(), a, IDENTITY_TOL);
    // And the other way round, from torques.
    let mut data2 = Data::new(model);
    aba(model, &mut data2, q, v, tau.as_slice()).unwrap();
    let ddq = data2.ddq.clone();
    rnea(model, &mut data2, q, v, ddq.as_slice()).unwrap();
    assert_close("rnea(aba(tau)) vs tau", data2.tau.as_slice(), tau.as_slice(), IDENTITY_TOL);
}

fn all_identities(model: &Model, seed: u64) {
    let (q, v, a) = random_state(model, seed);
    check_mass_matrix_spd(model, &q);
    check_rnea_is_m_a_plus_nle(model, &q, &v, &a);
    check_crba_matches_rnea_columns(model, &q);
    check_aba_inverts_rnea(model, &q, &v, &a);
}

#[test]
fn llama_dynamics_identities_hold_at_random_states() {
    let model = llama();
    assert_eq!((model.nq, model.nv), (19, 18));
    for seed in 0..20 {
        all_identities(&model, seed);
    }
}

#[test]
fn a1_dynamics_identities_hold_at_random_states() {
    let model = a1();
    assert_eq!(model.nv, 18);
    for seed in 0..20 {
        all_identities(&model, seed);
    }
}

#[test]
fn skewed_tree_fixture_dynamics_identities_hold_at_random_states() {
    let model = cairn_robots::load_urdf_file(robots_dir().join("fixtures/skewed_tree.urdf")).unwrap().model;
    for seed in 0..20 {
        all_identities(&model, seed);
    }
}

#[test]
fn aba_with_zero_torque_and_no_velocity_makes_a_free_body_fall_with_gravity() {
    // A floating robot with no joint torques falls: the base's world acceleration is g and
    // the joints do not move (no velocity, so no coupling forces).
    let model = llama();
    let mut data = Data::new(&model);
    let (q, _, _) = random_state(&model, 3);
    let zero = vec![0.0; model.nv];
    aba(&model, &mut data, &q, &zero, &zero).unwrap();
    let (x, _) = cairn_robots::model::base_placement(&q);
    let lin = nalgebra::Vector3::new(data.ddq[0], data.ddq[1], data.ddq[2]);
    assert_close("base acceleration in world", (x.rotation * lin).as_slice(), model.gravity.as_slice(), IDENTITY_TOL);
    assert!(max_abs(&data.ddq.as_slice()[3..]) < 1e-9, "joints accelerate: {:?}", data.ddq);
}

#[test]
fn rnea_of_a_standing_robot_supports_its_weight_through_the_base() {
    // With no motion, the base wrench from RNEA is the weight: |f| = m g.
    let model = llama();
    let mut data = Data::new(&model);
    let q = model.neutral();
    let zero = vec![0.0; model.nv];
    rnea(&model, &mut data, &q, &zero, &zero).unwrap();
    let f = nalgebra::Vector3::new(data.tau[0], data.tau[1], data.tau[2]);
    let weight = model.total_mass() * 9.81;
    assert!((f.z - weight).abs() < 1e-9 * weight, "base force {f:?}, weight {weight}");
    assert!((model.total_mass() - 72.0).abs() < 1e-9, "llama mass {}", model.total_mass());
}

#[test]
fn wrong_state_lengths_are_reported_by_argument_name() {
    let model = llama();
    let mut data = Data::new(&model);
    let err = rnea(&model, &mut data, &[0.0; 3], &[0.0; 18], &[0.0; 18]).unwrap_err();
    assert_eq!(err.to_string(), "argument `q` has length 3, the model needs 19");
    let q = model.neutral();
    let err = aba(&model, &mut data, &q, &[0.0; 18], &[0.0; 12]).unwrap_err();
    assert!(err.to_string().contains("`tau` has length 12"), "{err}");
    // Data sized for another model is refused instead of indexing out of bounds.
    let mut a1_data = Data::new(&a1());
    let err = crba(&model, &mut a1_data, &q).unwrap_err();
    assert!(matches!(err, cairn_robots::DynamicsInputError::DataForAnotherModel { .. }), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn random_trees_satisfy_every_dynamics_identity(seed in any::<u64>(), n in 1usize..16) {
        let model = random_tree(seed, n);
        all_identities(&model, seed);
    }
}
