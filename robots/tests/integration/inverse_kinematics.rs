//! Leg IK: the closed form and the numeric fallback reproduce forward kinematics, and targets
//! out of reach or out of the joint limits are errors, not garbage.

use cairn_robots::forward_kinematics::{forward_kinematics, update_frame_placements};
use cairn_robots::ik::{LegIk, LegIkSolveError};
use cairn_robots::model::{JointKind, JointLimits, Model, ModelBuilder};
use cairn_robots::spatial::{Inertia, Se3};
use cairn_robots::Data;
use crate::common::*;
use nalgebra::{Matrix3, Unit, Vector3};

/// Foot position in the base frame (base at the origin) for the leg's joint angles.
fn foot_in_base(model: &Model, ik: &LegIk, foot: usize, angles: &[f64]) -> Vector3<f64> {
    let mut q = model.neutral();
    for (&b, &a) in ik.bodies().iter().zip(angles) {
        q[model.bodies[b].idx_q] = a;
    }
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q).unwrap();
    update_frame_placements(model, &mut data);
    data.world_X_frame[foot].translation
}

fn random_angles_within_limits(model: &Model, ik: &LegIk, rng: &mut Rng) -> Vec<f64> {
    ik.bodies()
        .iter()
        .map(|&b| {
            let l = model.bodies[b].limits.unwrap();
            rng.uniform(l.lower.max(-3.0), l.upper.min(3.0))
        })
        .collect()
}

fn check_round_trip(model: &Model, foot_name: &str, expect_analytic: bool) {
    let foot = model.frame_id(foot_name).unwrap();
    let ik = LegIk::for_foot(model, foot).unwrap();
    assert_eq!(ik.is_analytic(), expect_analytic, "{foot_name}");
    let mut data = Data::new(model);
    let mut rng = Rng(17);
    for _ in 0..200 {
        let angles = random_angles_within_limits(model, &ik, &mut rng);
        let target = foot_in_base(model, &ik, foot, &angles);
        let solved = ik.solve(model, &mut data, &target, &angles).unwrap();
        let reached = foot_in_base(model, &ik, foot, &solved);
        assert!((reached - target).norm() < 1e-9, "{foot_name}: {angles:?} -> {solved:?} misses by {}", (reached - target).norm());
    }
}

#[test]
fn llama_closed_form_ik_reproduces_forward_kinematics_on_every_leg() {
    let model = llama();
    for foot in ["fl_foot", "fr_foot", "hl_foot", "hr_foot"] {
        check_round_trip(&model, foot, true);
    }
}

#[test]
fn a1_legs_also_use_the_closed_form() {
    let model = a1();
    for foot in ["FR_foot", "RL_foot"] {
        check_round_trip(&model, foot, true);
    }
}

#[test]
fn closed_form_returns_the_posture_it_came_from_when_seeded_nearby() {
    let model = llama();
    let foot = model.frame_id("fl_foot").unwrap();
    let ik = LegIk::for_foot(&model, foot).unwrap();
    let mut data = Data::new(&model);
    let angles = [0.1, 0.6, -1.2];
    let target = foot_in_base(&model, &ik, foot, &angles);
    let solved = ik.solve(&model, &mut data, &target, &[0.0, 0.5, -1.0]).unwrap();
    assert_close("nominal posture", &solved, &angles, 1e-12);
}

#[test]
fn numeric_fallback_agrees_with_the_closed_form_on_llama() {
    let model = llama();
    let foot = model.frame_id("hr_foot").unwrap();
    let numeric = LegIk::numeric(&model, foot).unwrap();
    assert!(!numeric.is_analytic());
    let mut data = Data::new(&model);
    let angles = [-0.2, 0.3, -1.5];
    let target = foot_in_base(&model, &numeric, foot, &angles);
    let solved = numeric.solve(&model, &mut data, &target, &[0.0, 0.5, -1.0]).unwrap();
    assert!((foot_in_base(&model, &numeric, foot, &solved) - target).norm() < 1e-8);
}

#[test]
fn a_target_beyond_the_leg_length_is_reported_unreachable() {
    let model = llama();
    let foot = model.frame_id("fl_foot").unwrap();
    let ik = LegIk::for_foot(&model, foot).unwrap();
    let mut data = Data::new(&model);
    let err = ik.solve(&model, &mut data, &Vector3::new(0.52, 0.275, -1.5), &[0.0, 0.5, -1.0]).unwrap_err();
    assert!(matches!(err, LegIkSolveError::Unreachable { .. }), "{err}");
    assert!(err.to_string().contains("the leg reaches 0.0800 m to 0.7200 m"), "{err}");
}

#[test]
fn a_target_inside_the_lateral_offset_is_reported_unreachable() {
    let model = llama();
    let foot = model.frame_id("fl_foot").unwrap();
    let ik = LegIk::for_foot(&model, foot).unwrap();
    let mut data = Data::new(&model);
    let err = ik.solve(&model, &mut data, &Vector3::new(0.52, 0.2, -0.05), &[0.0; 3]).unwrap_err();
    assert!(err.to_string().contains("closer than the leg's lateral offset 0.1000 m"), "{err}");
}

#[test]
fn a_target_that_needs_the_hip_roll_beyond_its_limit_is_reported_with_the_joint() {
    // Geometrically reachable with the hip rolled 1.0 rad; the limit is 0.61 rad.
    let model = llama();
    let foot = model.frame_id("fl_foot").unwrap();
    let ik = LegIk::for_foot(&model, foot).unwrap();
    let mut data = Data::new(&model);
    let target = foot_in_base(&model, &ik, foot, &[1.0, 0.6, -1.2]);
    let err = ik.solve(&model, &mut data, &target, &[1.0, 0.6, -1.2]).unwrap_err();
    match &err {
        LegIkSolveError::OutsideLimits { joint, angle_rad, .. } => {
            assert_eq!(joint, "fl_hip_roll");
            assert!((angle_rad - 1.0).abs() < 1e-12, "{err}");
        }
        other => panic!("expected a limit error, got {other}"),
    }
}

fn skewed_leg() -> Model {
    // A leg whose axes are not x, y, y: only the numeric solver applies.
    let mut b = ModelBuilder::new("skewed", "base", Inertia::new(10.0, Vector3::zeros(), Matrix3::identity() * 0.1));
    let lim = Some(JointLimits { lower: -2.5, upper: 2.5, effort: 10.0, velocity: 10.0 });
    let link = Inertia::new(1.0, Vector3::new(0.0, 0.0, -0.1), Matrix3::identity() * 0.01);
    let ax = |x: f64, y: f64, z: f64| JointKind::Revolute { axis: Unit::new_normalize(Vector3::new(x, y, z)), bounded: true };
    let j1 = b.add_body(0, "l1", "j1", ax(1.0, 0.2, 0.0), Se3::from_xyz_rpy([0.3, 0.1, 0.0], [0.0, 0.0, 0.0]), link, lim);
    let j2 = b.add_body(j1, "l2", "j2", ax(0.1, 1.0, 0.1), Se3::from_xyz_rpy([0.0, 0.05, 0.0], [0.1, 0.0, 0.0]), link, lim);
    let j3 = b.add_body(j2, "l3", "j3", ax(0.0, 1.0, -0.2), Se3::from_xyz_rpy([0.0, 0.0, -0.3], [0.0, 0.0, 0.0]), link, lim);
    b.add_frame("toe", cairn_robots::model::FrameKind::Operational, j3, Se3::from_xyz_rpy([0.0, 0.0, -0.3], [0.0, 0.0, 0.0]));
    b.build()
}

#[test]
fn numeric_fallback_solves_a_leg_with_skewed_axes() {
    let model = skewed_leg();
    let foot = model.frame_id("toe").unwrap();
    let ik = LegIk::for_foot(&model, foot).unwrap();
    assert!(!ik.is_analytic());
    let mut data = Data::new(&model);
    let mut rng = Rng(5);
    for _ in 0..20 {
        let angles: Vec<f64> = (0..3).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let target = foot_in_base(&model, &ik, foot, &angles);
        let seed: Vec<f64> = angles.iter().map(|a| a + rng.uniform(-0.3, 0.3)).collect();
        let solved = ik.solve(&model, &mut data, &target, &seed).unwrap();
        assert!((foot_in_base(&model, &ik, foot, &solved) - target).norm() < 1e-8, "{angles:?} -> {solved:?}");
    }
    let err = ik.solve(&model, &mut data, &Vector3::new(3.0, 0.0, 0.0), &[0.0; 3]).unwrap_err();
    assert!(matches!(err, LegIkSolveError::Unreachable { .. }), "{err}");
}

#[test]
fn a_frame_on_the_base_has_no_leg() {
    let model = llama();
    let err = LegIk::for_foot(&model, model.frame_id("body").unwrap()).unwrap_err();
    assert_eq!(err.to_string(), "frame `body` is on the floating base: no joint moves it");
}
