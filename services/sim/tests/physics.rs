//! Acceptance 1: the physics core against closed-form answers.

mod common;

use cairn_sim::world::{self, RobotPhysics};
use cairn_sim::{Course, Sim, SimOutput};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;

#[test]
fn a_pendulum_driven_by_a_constant_torque_accelerates_at_tau_over_i() {
    // A 2 kg rod hinged at its end about y, in zero gravity: I = I_com + m d^2 about the hinge.
    let (m, d, i_com, tau) = (2.0, 0.3, 0.01, 1.5);
    let i_hinge = i_com + m * d * d;
    let mut w = PhysicsWorld::new();
    w.gravity = Vector::ZERO;
    w.integration_parameters = world::integration_parameters(&cairn_sim::config::PhysicsConfig::default(), 0.001);
    let root = w.bodies.insert(RigidBodyBuilder::fixed());
    let mprops = MassProperties::new(Vector::new(0.0, 0.0, -d), m, Vector::splat(i_com));
    let link = w.bodies.insert(RigidBodyBuilder::dynamic().additional_mass_properties(mprops).can_sleep(false));
    let align = Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, Vector::Y));
    let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES).local_frame1(align).local_frame2(align).build();
    let h = w.multibody_joints.insert(root, link, joint, true).unwrap();
    w.multibody_joints.get_mut(h).unwrap().0.damping_mut().fill(0.0);
    let steps = 500;
    for _ in 0..steps {
        w.bodies[link].reset_torques(true);
        world::apply_joint_torque(&mut w.bodies, Some(root), link, Vector::Y, tau);
        w.step();
    }
    let (mb, id) = w.multibody_joints.get(h).unwrap();
    let qd = mb.generalized_velocity()[mb.link(id).unwrap().assembly_id()];
    let alpha = qd / (steps as f64 * 0.001);
    let expected = tau / i_hinge;
    assert!((alpha - expected).abs() < 1e-6 * expected.abs().max(1.0), "alpha {alpha} vs tau/I {expected}");
}

#[test]
fn the_robot_held_in_a_crouch_by_joint_pd_stands_for_ten_seconds() {
    let config = common::config();
    let (mut sim, robot, frames) = common::standing(&config);
    let mut out = SimOutput::default();
    let mg = robot.model.total_mass() * config.physics.gravity_m_s2;
    // The PD sag settles in about 4 s (kd is capped at 5 N m s/rad by the MIT range); the 10 s
    // of standing are measured after it. Penetration is watched from the first step.
    let settle = 5000;
    let mut feet_settled = [[0.0; 3]; 4];
    let (mut max_pen, mut max_slip, mut max_force_err): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for step in 1..=settle + 10_000 {
        sim.step(&frames, &mut out);
        let gt = &out.ground_truth;
        assert_eq!(gt.fallen, 0, "fell at step {step}");
        for &(c, part) in &sim.robot.parts {
            if matches!(part, world::Part::Foot(_)) {
                max_pen = max_pen.max(RobotPhysics::penetration(&sim.world, c));
            }
        }
        if step == settle {
            feet_settled = gt.foot_pos_world_m;
        }
        if step > settle {
            for (now, then) in gt.foot_pos_world_m.iter().zip(&feet_settled) {
                max_slip = max_slip.max((now[0] - then[0]).hypot(now[1] - then[1]));
            }
            let fz: f64 = gt.foot_force_world_n.iter().map(|f| f[2]).sum();
            max_force_err = max_force_err.max((fz - mg).abs() / mg);
        }
    }
    println!("penetration {:.4} mm, force error {:.4} %, slip {:.4} mm", max_pen * 1e3, max_force_err * 100.0, max_slip * 1e3);
    assert!(max_pen < 2e-3, "foot penetration {max_pen} m");
    assert!(max_force_err < 0.01, "summed contact force off m g by {max_force_err}");
    assert!(max_slip < 1e-3, "foot slip {max_slip} m");
    assert_eq!(out.ground_truth.body_contact, 0);
}

fn box_slide_on_incline(angle_deg: f64, mu: f64) -> f64 {
    let mut course = Course::flat(mu);
    course.ground = None;
    course.ramps.push(cairn_sim::course::Ramp {
        bottom_center_m: [0.0, 0.0, 0.0],
        length_m: 4.0,
        width_m: 2.0,
        angle_deg,
        yaw_rad: 0.0,
        friction: mu,
        randomized: false,
    });
    let mut w = PhysicsWorld::new();
    w.gravity = Vector::new(0.0, 0.0, -9.81);
    w.integration_parameters = world::integration_parameters(&cairn_sim::config::PhysicsConfig::default(), 0.001);
    world::add_terrain(&mut w, &course).unwrap();
    let a = angle_deg.to_radians();
    let rot = Rotation::from_rotation_y(-a);
    let half = Vector::new(0.1, 0.1, 0.05);
    // Resting on the slope, halfway up.
    let on_slope = Vector::new(2.0, 0.0, 0.0);
    let centre = rot * (on_slope + Vector::new(0.0, 0.0, half.z));
    let b = world::add_free_box(&mut w, Pose::from_parts(centre, rot), half, 5.0, 1.0);
    for _ in 0..300 {
        w.step();
    }
    let settled = w.bodies[b].translation();
    for _ in 0..1000 {
        w.step();
    }
    (w.bodies[b].translation() - settled).length()
}

#[test]
fn a_box_on_an_incline_slides_only_when_tan_angle_exceeds_mu() {
    let mu = 0.5; // atan(0.5) = 26.6 deg
    let stays = box_slide_on_incline(22.0, mu);
    let slides = box_slide_on_incline(31.0, mu);
    println!("moved {stays} m at 22 deg, {slides} m at 31 deg");
    assert!(stays < 1e-3, "box crept {stays} m below the friction angle");
    // Above it: a = g (sin a - mu cos a) = 0.97 m/s^2, 0.48 m in 1 s from rest at least.
    assert!(slides > 0.3, "box moved only {slides} m above the friction angle");
}

#[test]
fn stiction_holds_a_joint_against_a_torque_below_the_stiction_level() {
    let mut config = common::config();
    config.physics.gravity_m_s2 = 0.0;
    let robot = common::llama();
    let stiction = robot.config.actuator_types.values().next().unwrap().stiction_nm;
    let mut course = Course::flat(0.8);
    course.ground = None;
    let moved = |torque: f64| {
        let mut sim = Sim::new(&config, &robot, &course).unwrap();
        let mut out = SimOutput::default();
        sim.step(&common::enter_frames(&robot), &mut out);
        let n = robot.config.bus_joint_order.len();
        let mut ff = vec![0.0; n];
        ff[2] = torque; // fl_knee
        let frames = common::hold_frames(&robot, &vec![0.0; n], 0.0, 0.0, &ff);
        let q0 = sim.joint_state().0[2];
        for _ in 0..1000 {
            sim.step(&frames, &mut out);
        }
        (sim.joint_state().0[2] - q0).abs()
    };
    let held = moved(0.8 * stiction);
    let broke = moved(1.5 * stiction);
    println!("knee moved {held} rad at 0.8 stiction, {broke} rad at 1.5 stiction");
    // Held: less than one encoder count (2 pi / (16384 * 9) = 4.3e-5 rad) in 1 s; rapier's
    // dry-friction constraint is solved iteratively, so the joint is not frozen to the bit.
    assert!(held < 4.3e-5, "joint moved {held} rad under a torque below stiction");
    assert!(broke > 1e-2, "joint moved only {broke} rad above stiction");
}

#[test]
fn the_fall_detector_fires_when_the_robot_collapses_with_its_motors_off() {
    let config = common::config();
    let robot = common::llama();
    let mut sim = Sim::new(&config, &robot, &Course::flat(0.8)).unwrap();
    let mut out = SimOutput::default();
    // Never entered motor mode: no torque, the legs fold and the body lands on the floor.
    sim.step(&[], &mut out);
    assert_eq!((out.ground_truth.fallen, out.ground_truth.body_contact), (0, 0), "standing at the start");
    let mut fell_at = None;
    for step in 2..=3000 {
        sim.step(&[], &mut out);
        if out.ground_truth.fallen != 0 && fell_at.is_none() {
            fell_at = Some(step);
        }
    }
    assert!(fell_at.is_some(), "no fall detected; base at {:?}", out.ground_truth.world_pose_base.position_m);
    assert_eq!(out.ground_truth.fallen, 1, "the fall stays latched");
    assert_eq!(out.ground_truth.body_contact, 1, "the collapsed robot touches the floor with more than its feet");
}
