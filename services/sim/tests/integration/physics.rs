//! Acceptance 1: the physics core against closed-form answers.

use cairn_sim::config::StartConfig;
use cairn_sim::world::{self, RobotPhysics};
use cairn_sim::{Course, PushError, Sim, SimBuildError, SimOutput};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;

use crate::common;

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

#[test]
fn the_robot_spawned_lying_rests_low_and_still_with_its_motors_in_damping() {
    let mut config = common::config();
    config.start = StartConfig::llama_lying();
    let robot = common::llama();
    let mut sim = Sim::new(&config, &robot, &Course::flat(0.8)).unwrap();
    // Its lowest collider point (a knee) is on the ground, not a foot.
    let lowest = sim.robot.lowest_z(&sim.world);
    assert!(lowest.abs() < 1e-12, "lowest point at {lowest} m");
    assert!(sim.robot.lowest_foot_z(&sim.world) > 0.1, "the folded feet are above the knees");
    let z0 = sim.world.bodies[sim.robot.bodies[0]].translation().z;
    let mut out = SimOutput::default();
    // An empty frame slice: the motors never enter motor mode, so they give no torque and the
    // joints have only their friction and damping.
    let mut min_z = f64::INFINITY;
    let (mut at_half, mut q_half) = ([0.0; 3], Vec::new());
    let (mut v_max, mut w_max): (f64, f64) = (0.0, 0.0);
    for step in 1..=1000 {
        sim.step(&[], &mut out);
        let gt = &out.ground_truth;
        min_z = min_z.min(gt.world_pose_base.position_m[2]);
        if step == 500 {
            (at_half, q_half) = (gt.world_pose_base.position_m, sim.joint_state().0);
        }
        if step > 500 {
            v_max = gt.base_linear_velocity_world_m_s.iter().fold(v_max, |a, x| a.max(x.abs()));
            w_max = gt.base_angular_velocity_world_rad_s.iter().fold(w_max, |a, x| a.max(x.abs()));
        }
    }
    let gt = &out.ground_truth;
    let [_, _, z] = gt.world_pose_base.position_m;
    let v = gt.base_linear_velocity_world_m_s;
    let w = gt.base_angular_velocity_world_rad_s;
    let (q, qd) = sim.joint_state();
    let moved = gt.world_pose_base.position_m.iter().zip(&at_half).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    let q_moved = q.iter().zip(&q_half).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    println!(
        "lying: spawned at base z {z0:.4} m, after 1 s {z:.4} m (lowest {min_z:.4} m); over the last 0.5 s the base moved {:.3} mm, the joints at most {q_moved:.4} rad, |v| <= {v_max:.4} m/s, |w| <= {w_max:.4} rad/s; q {:?}",
        moved * 1e3,
        q.iter().map(|x| (x * 1e3).round() / 1e3).collect::<Vec<_>>()
    );
    let finite = gt.world_pose_base.position_m.iter().chain(&gt.world_pose_base.orientation_xyzw).chain(&v).chain(&w).chain(&q).chain(&qd).all(|x| x.is_finite());
    assert!(finite, "non-finite state: {gt:?}");
    assert!(z < 0.3, "base at {z} m: not lying (nominal 0.59 m)");
    // Not sunk: the body box's half height (0.1 m) is the lowest the base can go on the floor.
    assert!(min_z > 0.09, "base sank to {min_z} m");
    // At rest: over the last half second the base moves under 5 mm and the joints under 0.05 rad.
    // Not to the bit: with motors off, the contacts buzz (velocities up to a few cm/s, of tens
    // of micrometres), the robot creeps backwards on its knees by about 4 mm/s (a solver
    // convergence effect: 1.7 mm/s with 4 substeps, 0.4 mm/s with 8), and the folded shins,
    // which no motor holds, slowly tip forward (after about 3 s they land on the feet).
    assert!(moved < 5e-3, "base moved {moved} m in the last 0.5 s");
    assert!(q_moved < 0.05, "joints moved up to {q_moved} rad in the last 0.5 s");
    assert!(v_max < 0.1 && w_max < 0.3, "not at rest: |v| up to {v_max} m/s, |w| up to {w_max} rad/s");
    let [qx, qy, qz, qw] = gt.world_pose_base.orientation_xyzw;
    let up_z = 1.0 - 2.0 * (qx * qx + qy * qy);
    assert!(up_z > 0.95, "lying base tilted: up.z {up_z} (q {:?})", [qx, qy, qz, qw]);
}

#[test]
fn a_start_posture_is_checked_against_the_robot_and_the_drop_height_lifts_the_robot() {
    let robot = common::llama();
    let course = Course::flat(0.8);
    let mut config = common::config();
    config.start.joint_positions_rad.insert("fl_elbow".into(), 0.3);
    let err = Sim::new(&config, &robot, &course).err().expect("an unknown joint is refused");
    assert!(matches!(err, SimBuildError::UnknownStartJoint { .. }), "{err}");
    assert!(err.to_string().contains("start.joint_positions_rad.fl_elbow"), "{err}");
    let mut config = common::config();
    config.start.joint_positions_rad.insert("hr_knee".into(), 0.5);
    let err = Sim::new(&config, &robot, &course).err().expect("a knee beyond its limit is refused");
    assert!(matches!(err, SimBuildError::StartOutOfLimits { .. }), "{err}");
    assert!(err.to_string().contains("start.joint_positions_rad.hr_knee"), "{err}");
    // The default start: the nominal stance with its lowest foot point on the ground, which is
    // also the robot's lowest point.
    let sim = Sim::new(&common::config(), &robot, &course).unwrap();
    assert_eq!(sim.robot.lowest_z(&sim.world), sim.robot.lowest_foot_z(&sim.world));
    assert!(sim.robot.lowest_z(&sim.world).abs() < 1e-12);
    // A drop height puts the lowest point that far up; listed joints take their angles.
    let mut config = common::config();
    config.start.drop_height_m = 0.2;
    config.start.joint_positions_rad.insert("fl_knee".into(), -1.5);
    let sim = Sim::new(&config, &robot, &course).unwrap();
    assert!((sim.robot.lowest_z(&sim.world) - 0.2).abs() < 1e-12, "lowest at {}", sim.robot.lowest_z(&sim.world));
    let (q, _) = sim.joint_state();
    assert!((q[2] + 1.5).abs() < 1e-12 && (q[5] + 1.2).abs() < 1e-12, "q {q:?}");
}

/// Total linear momentum of the robot, kg m/s, from the multibody's generalised velocity (each
/// link's body Jacobian maps it to the velocity of the link's centre of mass). Not from the rigid
/// bodies' `linvel`: rapier writes a multibody's velocities back to its link bodies only between
/// substeps, so after a step they are one substep (here 0.5 ms) old.
fn momentum(sim: &Sim) -> [f64; 3] {
    let mb = sim.robot.multibody(&sim.world);
    let v = mb.generalized_velocity();
    let mut p = [0.0; 3];
    for link in mb.links() {
        let jv = mb.body_jacobian(link.link_id()) * v;
        let m = sim.world.bodies[link.rigid_body_handle()].mass();
        for (k, pk) in p.iter_mut().enumerate() {
            *pk += m * jv[k];
        }
    }
    p
}

#[test]
fn a_push_on_the_base_changes_the_robots_momentum_by_its_impulse() {
    // In the air (1 m up, 0.1 m of free fall in the test's 0.15 s) with the motors off: nothing
    // but gravity and the push act, so the horizontal momentum changes by the impulse exactly.
    let mut config = common::config();
    config.start.drop_height_m = 1.0;
    let robot = common::llama();
    let mass = robot.model.total_mass();
    let (force_n, duration_s) = (720.0, 0.1);
    let run = |push: Option<([f64; 3], f64)>| {
        let mut sim = Sim::new(&config, &robot, &Course::flat(0.8)).unwrap();
        let mut out = SimOutput::default();
        if let Some((f, d)) = push {
            sim.push_base(f, d).unwrap();
        }
        let mut base_vy = Vec::new();
        let mut p = Vec::new();
        for _ in 0..150 {
            sim.step(&[], &mut out);
            base_vy.push(out.ground_truth.base_linear_velocity_world_m_s[1]);
            p.push(momentum(&sim));
            assert_eq!(out.ground_truth.body_contact, 0, "touched the ground");
        }
        (base_vy, p, out.ground_truth)
    };
    let (vy0, p0, _) = run(None);
    let (vy1, p1, gt1) = run(Some(([0.0, force_n, 0.0], duration_s)));
    let dv = vy1[99] - vy0[99];
    let dp = p1[99][1] - p0[99][1];
    let impulse = force_n * duration_s;
    println!(
        "push {force_n} N for {duration_s} s on {mass:.1} kg: base vy {:.4} m/s (unpushed {:.4}) after 0.1 s, impulse/mass {:.4} m/s; momentum y {dp:.4} kg m/s (impulse {impulse})",
        vy1[99],
        vy0[99],
        impulse / mass
    );
    assert!(dv > 0.5, "base vy moved only {dv} m/s in the push direction");
    assert!((dp - impulse).abs() < 1e-4 * impulse, "momentum change {dp} vs impulse {impulse}");
    // The push lasts exactly its 100 physics steps: 0.99 of the impulse after 99, and the
    // momentum stays put after the 100th (up to the integrator's drift while the legs swing).
    assert!((p1[98][1] - 0.99 * impulse).abs() < 1e-4 * impulse, "momentum {} after 99 steps", p1[98][1]);
    assert!((p1[149][1] - p1[99][1]).abs() < 1e-4 * impulse, "momentum changed after the push: {} -> {}", p1[99][1], p1[149][1]);
    // Only y was pushed: x and z momentum are those of the unpushed run (up to that drift).
    assert!((p1[149][0] - p0[149][0]).abs() < 1e-4 * impulse && (p1[149][2] - p0[149][2]).abs() < 1e-4 * impulse, "{:?} vs {:?}", p1[149], p0[149]);
    // A push of a fraction of a step: the last step gets that fraction of the force.
    let (_, p2, _) = run(Some(([0.0, force_n, 0.0], 0.1005)));
    assert!((p2[100][1] - force_n * 0.1005).abs() < 1e-4 * impulse, "momentum {} for a 0.1005 s push", p2[100][1]);
    // Same pushes, same run, to the bit.
    let (vy3, p3, gt3) = run(Some(([0.0, force_n, 0.0], duration_s)));
    assert_eq!(bytemuck::bytes_of(&gt1), bytemuck::bytes_of(&gt3));
    assert_eq!((vy1, p1), (vy3, p3));
}

#[test]
fn a_push_with_a_bad_force_or_duration_is_refused() {
    let robot = common::llama();
    let mut sim = Sim::new(&common::config(), &robot, &Course::flat(0.8)).unwrap();
    let msg = sim.push_base([f64::NAN, 0.0, 0.0], 0.1).unwrap_err().to_string();
    assert!(msg.contains("force") && msg.contains("NaN"), "{msg}");
    assert!(matches!(sim.push_base([0.0, f64::INFINITY, 0.0], 0.1), Err(PushError::NonFiniteForce(_))));
    assert_eq!(sim.push_base([1.0, 0.0, 0.0], -0.1), Err(PushError::BadDuration(-0.1)));
    assert!(matches!(sim.push_base([1.0, 0.0, 0.0], f64::NAN), Err(PushError::BadDuration(_))));
    assert_eq!(sim.push_base([1.0, 0.0, 0.0], f64::INFINITY), Err(PushError::BadDuration(f64::INFINITY)));
    let msg = sim.push_base([1.0, 0.0, 0.0], -2.0).unwrap_err().to_string();
    assert!(msg.contains("duration") && msg.contains("-2"), "{msg}");
    assert_eq!(sim.push_base([1.0, 0.0, 0.0], 0.0), Ok(()));
}
