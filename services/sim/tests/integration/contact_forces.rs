//! Issue 21: ground truth's foot forces are the forces the ground exerts on the feet, world
//! frame. Checked against the robot model (a standing robot's motor torques balance gravity and
//! the reported forces through the foot Jacobians, joint by joint, up to the joints' stiction)
//! and against Coulomb's law (a foot sliding on a low-friction mat feels `mu Fz` against its
//! slip). The vertical sum alone (tests/integration/physics.rs) cannot tell a reversed friction force.

use cairn_robots::config::Robot;
use cairn_robots::jacobian::{compute_joint_jacobians, frame_jacobian};
use cairn_robots::rnea::generalized_gravity;
use cairn_robots::{Data, ReferenceFrame};
use cairn_sim::course::BoxElement;
use cairn_sim::world::Part;
use cairn_sim::{Course, Sim, SimOutput};
use nalgebra::{DMatrix, DVector, Vector3};
use rapier3d_f64::math::Vector;
use rapier3d_f64::utils::OrthonormalBasis;
use shared_types::GroundTruth;

use crate::common;

const LEGS: [&str; 4] = ["fl", "fr", "hl", "hr"];

fn na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// The foot sphere's collider and its centre now, world frame.
fn foot_sphere(sim: &Sim, k: usize) -> Vector3<f64> {
    let c = sim.robot.parts.iter().find(|(_, p)| *p == Part::Foot(k)).expect("every foot has a sphere").0;
    na(sim.world.colliders[c].translation())
}

/// Where foot `k` touches terrain of upward normal `up`: the sphere's point furthest along -up.
fn contact_point(sim: &Sim, k: usize, up: &Vector3<f64>) -> Vector3<f64> {
    foot_sphere(sim, k) - up * sim.config().shapes.foot_radius_m
}

/// The static balance of the model at ground truth's state: the generalised force
/// `S^T tau + sum_k J_k^T w_k - g(q)`, with `tau` the motor torques the simulator applied, `w_k`
/// the reported force on foot k as a wrench at the foot frame (it acts at the contact point),
/// and `g(q)` the model's gravity. Rows 0..6 are the base (force, torque; base frame), then one
/// per joint. At rest it is zero up to joint friction; returns (base rows, joint rows by leg).
fn balance_residual(sim: &Sim, robot: &Robot, gt: &GroundTruth, up: &Vector3<f64>) -> ([f64; 6], [[f64; 3]; 4]) {
    let model = &robot.model;
    let mut data = Data::new(model);
    let mut q = vec![0.0; model.nq];
    q[..3].copy_from_slice(&gt.world_pose_base.position_m);
    q[3..7].copy_from_slice(&gt.world_pose_base.orientation_xyzw);
    let mut v_of_bus = Vec::new();
    for (i, name) in robot.config.bus_joint_order.iter().enumerate() {
        let b = &model.bodies[model.body_of_joint(name).expect("bus joints are model joints")];
        q[b.idx_q] = gt.q_rad[i];
        v_of_bus.push(b.idx_v);
    }
    generalized_gravity(model, &mut data, &q).unwrap();
    let mut r: DVector<f64> = -data.nle.clone();
    for (i, &v) in v_of_bus.iter().enumerate() {
        r[v] += sim.motor_torques()[i];
    }
    compute_joint_jacobians(model, &mut data, &q).unwrap();
    let mut j = DMatrix::zeros(6, model.nv);
    for (k, &frame) in robot.foot_frames.iter().enumerate() {
        frame_jacobian(model, &data, frame, ReferenceFrame::LocalWorldAligned, &mut j).unwrap();
        let f = Vector3::from(gt.foot_force_world_n[k]);
        let arm = contact_point(sim, k, up) - data.world_X_frame[frame].translation;
        let m = arm.cross(&f);
        let w = DVector::from_column_slice(&[f.x, f.y, f.z, m.x, m.y, m.z]);
        r += j.transpose() * w;
    }
    let base = std::array::from_fn(|i| r[i]);
    let legs = std::array::from_fn(|l| std::array::from_fn(|a| r[v_of_bus[3 * l + a]]));
    (base, legs)
}

/// Stands the robot on `course` under the motors' PD (kp 500, kd 5 on the nominal stance) for
/// 7 s (after the 90 mm drop onto the slope the PD sway dies out in about 6.5 s), then checks
/// the balance at every step of 1 s more; returns the largest joint residual, N m, and the
/// largest base force residual, N, and prints the residuals of the last step.
fn standing_balance(what: &str, course: &Course, drop_height_m: f64, up: Vector3<f64>) -> (f64, f64) {
    let mut config = common::config();
    config.start.drop_height_m = drop_height_m;
    let (mut sim, robot, frames) = common::standing_on(&config, course);
    let stiction_speed = config.actuators.stiction_speed_rad_s;
    let mut out = SimOutput::default();
    for _ in 0..7000 {
        sim.step(&frames, &mut out);
    }
    let (mut worst, mut worst_base, mut last) = (0.0f64, 0.0f64, ([0.0; 6], [[0.0; 3]; 4]));
    for step in 0..1000 {
        sim.step(&frames, &mut out);
        let gt = &out.ground_truth;
        assert_eq!((gt.fallen, gt.body_contact), (0, 0), "{what}: fell or touched the ground at step {step}");
        let qd = &gt.qd_rad_s[..gt.joint_len as usize];
        // At rest, so each joint's friction is its stiction bound and the dynamics are nil.
        assert!(qd.iter().all(|v| v.abs() < stiction_speed), "{what}: not at rest, qd {qd:?}");
        last = balance_residual(&sim, &robot, gt, &up);
        worst = last.1.iter().flatten().fold(worst, |a, r| a.max(r.abs()));
        worst_base = worst_base.max(Vector3::new(last.0[0], last.0[1], last.0[2]).norm());
    }
    let f = out.ground_truth.foot_force_world_n;
    println!("{what}: foot forces, N: {}", LEGS.iter().zip(&f).map(|(l, f)| format!("{l} [{:.1}, {:.1}, {:.1}]", f[0], f[1], f[2])).collect::<Vec<_>>().join(", "));
    println!(
        "{what}: joint residuals (hip roll, hip pitch, knee), N m: {}; largest over 1 s {worst:.3}",
        LEGS.iter().zip(&last.1).map(|(l, r)| format!("{l} [{:.3}, {:.3}, {:.3}]", r[0], r[1], r[2])).collect::<Vec<_>>().join(", ")
    );
    let b = last.0;
    println!("{what}: base residual, force {:.3} {:.3} {:.3} N, torque {:.3} {:.3} {:.3} N m; largest force over 1 s {worst_base:.3} N", b[0], b[1], b[2], b[3], b[4], b[5]);
    (worst, worst_base)
}

/// Stiction of the robot's joints, N m (one actuator type drives them all).
fn stiction_nm() -> f64 {
    common::llama().config.actuator_types.values().map(|t| t.stiction_nm).fold(0.0, f64::max)
}

#[test]
fn issue_21_a_standing_robots_motor_torques_balance_gravity_and_the_reported_foot_forces() {
    // The joints hold still while the torque they must resist stays under stiction, so what the
    // motors give beyond the load is at most that friction (rapier bounds it by stiction). The
    // 0.02 N m above it covers what else is in the residual: the viscous and reflected-inertia
    // torques of joints creeping at under 1e-4 rad/s (under 1e-3 N m), and the contact point
    // taken on the undented sphere (0.07 mm of penetration times 30 N of friction, 2e-3 N m).
    let band = stiction_nm() + 0.02;
    let weight = common::llama().model.total_mass() * common::config().physics.gravity_m_s2;
    let flat = standing_balance("flat", &Course::flat(0.8), 0.0, Vector3::z());
    // Halfway up slope-trot's 8 deg ramp, facing uphill: friction holds 14 % of the weight. The
    // robot spawns level with its front feet 80 mm above the ground under the base, so it is
    // dropped 90 mm and lands on the slope.
    let mut slope = Course::find("slope-trot").unwrap();
    slope.start.xy_m = [4.0, 0.0];
    let ramp = &slope.ramps[0];
    let a = ramp.angle_deg.to_radians();
    let up = Vector3::new(-a.sin() * ramp.yaw_rad.cos(), -a.sin() * ramp.yaw_rad.sin(), a.cos());
    let slope = standing_balance("8 deg slope", &slope, 0.09, up);
    for (what, (joint, base)) in [("flat", flat), ("slope", slope)] {
        assert!(joint <= band, "{what}: a joint residual of {joint} N m exceeds the stiction band {band} N m");
        // The feet carry the weight, not one newton more or less in any direction.
        assert!(base < 1e-3 * weight, "{what}: the reported forces miss the weight by {base} N");
    }
}

#[test]
fn issue_21_a_foot_sliding_on_a_low_friction_mat_feels_mu_fz_against_its_slip() {
    let mu = 0.1;
    let robot = common::llama();
    let mut config = common::config();
    // Where the front left foot stands: a 1 cm mat of friction 0.1 (a wet tile), 0.6 m square,
    // under it only (the front right foot stands 0.25 m beyond its edge). Robot and terrain
    // frictions combine by their minimum, so the foot meets mu = 0.1 there and 0.8 elsewhere.
    let fl = {
        let sim = Sim::new(&config, &robot, &Course::flat(0.8)).unwrap();
        sim.robot.foot_position(&sim.world, 0)
    };
    let mut course = Course::flat(0.8);
    let thick = 0.01;
    course.boxes.push(BoxElement { center_m: [fl.x, fl.y, thick / 2.0], size_m: [0.6, 0.6, thick], rpy_rad: [0.0; 3], friction: mu, randomized: false });
    // The other feet start 2 mm above the floor, the front left 2 mm above the mat.
    config.start.drop_height_m = thick + 0.002;
    let (mut sim, robot, _) = common::standing_on(&config, &course);
    let n = robot.config.bus_joint_order.len();
    let mut q = common::nominal_q(&robot);
    let mut out = SimOutput::default();
    let shin = sim.robot.bodies[sim.robot.feet[0].0];
    let (mut cos_max, mut ratio_min, mut ratio_max, mut samples) = (-1.0f64, f64::INFINITY, 0.0f64, 0);
    let start = sim.robot.foot_position(&sim.world, 0);
    // 2 s standing, then the front left hip roll's set point swings 0.3 rad outward over 1 s:
    // the foot slides out across the mat while the other three stand on the floor.
    for step in 0..3000 {
        if step >= 2000 {
            q[0] = 0.3 * f64::from(step - 2000) / 1000.0;
        }
        sim.step(&common::hold_frames(&robot, &q, 500.0, 5.0, &vec![0.0; n]), &mut out);
        let gt = &out.ground_truth;
        assert_eq!((gt.fallen, gt.body_contact), (0, 0), "fell at step {step}");
        let f = Vector3::from(gt.foot_force_world_n[0]);
        let p = contact_point(&sim, 0, &Vector3::z());
        let v = na(sim.world.bodies[shin].velocity_at_point(Vector::new(p.x, p.y, p.z)));
        let (f_t, v_t) = (Vector3::new(f.x, f.y, 0.0), Vector3::new(v.x, v.y, 0.0));
        // Sliding (1 cm/s and more) under load.
        if v_t.norm() > 0.01 && f.z > 10.0 {
            let cos = f_t.dot(&v_t) / (f_t.norm() * v_t.norm());
            let ratio = f_t.norm() / (mu * f.z);
            cos_max = cos_max.max(cos);
            ratio_min = ratio_min.min(ratio);
            ratio_max = ratio_max.max(ratio);
            samples += 1;
        }
    }
    let moved = sim.robot.foot_position(&sim.world, 0) - start;
    println!(
        "sliding foot: {samples} sliding steps, moved ({:.1}, {:.1}) mm; cosine(friction, slip) at most {cos_max:.4}; |f_t| / (mu Fz) in [{ratio_min:.4}, {ratio_max:.4}]",
        moved.x * 1e3,
        moved.y * 1e3
    );
    assert!(samples > 500, "the foot slid in only {samples} steps");
    assert!(moved.x.abs().max(moved.y.abs()) < 0.3 - 0.025, "the foot left the mat: moved {moved:?} m");
    // Not -1 exactly: rapier caps the impulse that would stop the slip, found through the foot's
    // 2 x 2 effective mass, which on a leg is not isotropic, and the slip velocity read here is
    // one substep old (the issue's MuJoCo check of a sliding foot gave -0.96).
    assert!(cos_max < -0.95, "friction does not oppose the slip: cosine up to {cos_max}");
    // Each substep's friction is capped at mu times its normal impulse, so the step's sum is at
    // most mu Fz; it falls short only as much as the friction turns between the two substeps
    // or a substep sticks, which 2 % bounds.
    assert!(ratio_min > 0.98 && ratio_max < 1.0 + 1e-9, "friction off mu Fz: |f_t| / (mu Fz) in [{ratio_min}, {ratio_max}]");
}

#[test]
fn issue_21_the_friction_basis_the_report_rebuilds_is_the_solvers_own() {
    // `RobotPhysics::contact_force` rebuilds the solver's friction basis from the normal; the
    // solver's own world-space record of its last substep's friction must agree with it.
    let (mut sim, _, frames) = common::standing(&common::config());
    let mut out = SimOutput::default();
    let (mut checked, mut robot_first) = (0, 0);
    for _ in 0..200 {
        sim.step(&frames, &mut out);
    }
    for &(c, _) in &sim.robot.parts {
        for pair in sim.world.narrow_phase.contact_pairs_with(c) {
            robot_first += usize::from(pair.collider1 == c && pair.has_any_active_contact());
            for m in pair.solver_manifolds() {
                let dir1 = -m.data.normal;
                let (t1, t2) = (dir1.orthonormal_vector(), dir1.cross(dir1.orthonormal_vector()));
                for p in m.points.iter().filter(|p| p.data.impulse > 0.0) {
                    let w = p.data.warmstart_tangent_impulse;
                    let rebuilt = t1 * w.x + t2 * w.y;
                    let err = (rebuilt - p.data.warmstart_tangent_world).length();
                    assert!(err <= 1e-12 * (1.0 + rebuilt.length()), "basis differs: {rebuilt:?} vs {:?}", p.data.warmstart_tangent_world);
                    assert!(rebuilt.length() > 0.0, "a loaded standing foot carries friction");
                    checked += 1;
                }
            }
        }
    }
    println!("{checked} loaded contacts; the robot's collider is collider 1 in {robot_first} of their pairs");
    assert!(checked >= 4, "only {checked} loaded contacts");
}
