//! The whole-body QP on the LLAMA model: the dynamics and tasks its solutions satisfy, the two
//! formulations and the two solvers agreeing, the warm start, the fallback, the recording, the
//! solver cache, and the refusals.

use super::*;
use crate::dense_qp::{BoundState, DenseQpSolveError};
use cairn_robots::centroidal::centroidal_momentum_time_variation;
use cairn_robots::config::{load_robot, Robot};
use cairn_robots::forward_kinematics::forward_kinematics_acceleration;
use cairn_robots::jacobian::{compute_joint_jacobians, frame_classical_acceleration, frame_jacobian};
use cairn_robots::rnea::rnea;
use cairn_robots::{Data, ReferenceFrame};
use nalgebra::{DMatrix, UnitQuaternion};
use std::path::Path;

const G: f64 = 9.81;

fn llama() -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
    load_robot(&path, None).expect("the LLAMA model loads")
}

fn nominal_q(robot: &Robot) -> Vec<f64> {
    cairn_robots::nominal::nominal_q(robot)
}

struct Rig {
    robot: Robot,
    qp: InverseDynamicsQp,
    out: InverseDynamicsQpOutput,
    q: Vec<f64>,
    v: Vec<f64>,
    feet: Vec<FootInput>,
    privileged: Vec<f64>,
    /// The QP's friction coefficient.
    mu: f64,
}

impl Rig {
    fn new(config: InverseDynamicsQpConfig) -> Self {
        let robot = llama();
        let mu = config.friction_coefficient;
        let qp = InverseDynamicsQp::new(&robot.model, &robot.foot_frames, config).unwrap();
        let out = qp.new_output();
        let q = nominal_q(&robot);
        let v = vec![0.0; robot.model.nv];
        let feet = vec![FootInput::in_contact_flat(); robot.foot_frames.len()];
        let privileged = q[7..].to_vec();
        Self { robot, qp, out, q, v, feet, privileged, mu }
    }

    fn weight(&self) -> f64 {
        self.robot.model.total_mass() * G
    }

    fn solve(&mut self, l_dot: Vector3<f64>) -> Result<(), InverseDynamicsQpSolveError> {
        let input = InverseDynamicsQpInput {
            q: &self.q,
            v: &self.v,
            feet: &self.feet,
            linear_momentum_rate_world_n: l_dot,
            body_orientation: BodyOrientationTarget {
                world_R_base: UnitQuaternion::identity(),
                angular_velocity_world: Vector3::zeros(),
                angular_acceleration_world: Vector3::zeros(),
            },
            privileged_joint_positions_rad: &self.privileged,
        };
        self.qp.solve(&self.robot.model, &input, &mut self.out)
    }

    /// `max |M qdd + h - S^T tau - sum J^T f| / max |M qdd + h|` with M qdd + h from RNEA,
    /// J from fresh Jacobians: an independent check of eq 19.
    fn dynamics_residual(&self) -> f64 {
        let model = &self.robot.model;
        let mut data = Data::new(model);
        rnea(model, &mut data, &self.q, &self.v, self.out.qdd.as_slice()).unwrap();
        let lhs = data.tau.clone();
        compute_joint_jacobians(model, &mut data, &self.q).unwrap();
        let mut rhs = DVector::zeros(model.nv);
        for j in 0..model.nv - 6 {
            rhs[6 + j] = self.out.joint_torques_nm[j];
        }
        let mut jac = DMatrix::zeros(6, model.nv);
        for (i, &frame) in self.robot.foot_frames.iter().enumerate() {
            frame_jacobian(model, &data, frame, ReferenceFrame::LocalWorldAligned, &mut jac).unwrap();
            let f = self.out.contact_forces_world_n[i];
            for c in 0..model.nv {
                rhs[c] += jac[(0, c)] * f.x + jac[(1, c)] * f.y + jac[(2, c)] * f.z;
            }
        }
        (&lhs - &rhs).amax() / lhs.amax()
    }

    fn force_sum(&self) -> Vector3<f64> {
        self.out.contact_forces_world_n.iter().sum()
    }

    fn assert_forces_in_friction_cones(&self) {
        let mu = self.mu;
        for (i, f) in self.out.contact_forces_world_n.iter().enumerate() {
            let tangential = (f.x * f.x + f.y * f.y).sqrt();
            assert!(f.z >= -1e-6, "foot {i} pulls: {f:?}");
            assert!(tangential <= mu * f.z + 1e-6, "foot {i} outside its friction cone: {f:?}");
        }
    }
}

#[test]
fn standing_with_the_weight_requested_carries_exactly_the_weight_without_moving() {
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    let w = rig.weight();
    rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
    assert_eq!(rig.out.status, QpStatus::Solved);
    let sum = rig.force_sum();
    eprintln!(
        "standing: weight {w:.3} N, force sum {sum:?}, error {:.2e} N, iterations {}",
        (sum - Vector3::new(0.0, 0.0, w)).norm(),
        rig.out.iterations
    );
    assert!((sum - Vector3::new(0.0, 0.0, w)).norm() < 1e-3 * w, "forces sum to the weight: {sum:?}");
    rig.assert_forces_in_friction_cones();
    for (i, f) in rig.out.contact_forces_world_n.iter().enumerate() {
        assert!(f.z > 0.1 * w / 4.0, "every foot carries part of the weight: foot {i} {f:?}");
    }
    let base = rig.out.qdd.rows(0, 6).amax();
    // Linear: the momentum task is met to the solver tolerance. Angular: the orientation task
    // is soft (weight 2.5) and trades a little pitch acceleration against the force and
    // acceleration regularisation; a 1000 times stronger weight makes it 1000 times smaller.
    assert!(rig.out.qdd.rows(0, 3).amax() < 1e-4, "base linear acceleration {:?}", rig.out.qdd.rows(0, 3));
    assert!(base < 2e-3, "base acceleration {:?}", rig.out.qdd.rows(0, 6));
    let mut stiff = Rig::new(InverseDynamicsQpConfig { body_orientation_weight: [2500.0; 3], ..Default::default() });
    stiff.solve(Vector3::new(0.0, 0.0, w)).unwrap();
    let stiff_base = stiff.out.qdd.rows(0, 6).amax();
    assert!(stiff_base < 1e-2 * base.max(1e-9) || stiff_base < 1e-5, "soft-task trade-off: {base:e} -> {stiff_base:e}");
    let residual = rig.dynamics_residual();
    eprintln!("standing: dynamics residual {residual:.2e} relative, base acceleration {base:.2e}");
    assert!(residual < 1e-6, "M qdd + h = S^T tau + J^T f: residual {residual:e}");
    assert!(rig.out.base_wrench_residual.amax() < 1e-9 * w);
}

#[test]
fn the_solution_satisfies_the_centroidal_dynamics_of_eq_20_21() {
    // A moving state, so that dA_g v and the Coriolis terms are not zero, and a lateral
    // request, so that the forces are not symmetric.
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    for (k, v) in rig.v.iter_mut().enumerate() {
        *v = 0.3 * ((k as f64) * 1.7).sin();
    }
    let w = rig.weight();
    rig.solve(Vector3::new(0.05 * w, -0.1 * w, w)).unwrap();
    let model = &rig.robot.model;
    let mut data = Data::new(model);
    centroidal_momentum_time_variation(model, &mut data, &rig.q, &rig.v, rig.out.qdd.as_slice()).unwrap();
    let com = data.com;
    compute_joint_jacobians(model, &mut data, &rig.q).unwrap();
    let mut wrench = Vector6::new(0.0, 0.0, -w, 0.0, 0.0, 0.0);
    for (i, &frame) in rig.robot.foot_frames.iter().enumerate() {
        let f = rig.out.contact_forces_world_n[i];
        let arm = data.world_X_frame[frame].translation - com;
        let n = arm.cross(&f);
        wrench += Vector6::new(f.x, f.y, f.z, n.x, n.y, n.z);
    }
    let err = (data.dhg - wrench).amax() / w;
    eprintln!("centroidal: |A_g qdd + dA_g v - (sum Q f + w_g)| / mg = {err:.2e}");
    assert!(err < 1e-9, "eq 20-21: {:?} vs {:?}", data.dhg, wrench);
    assert!(rig.dynamics_residual() < 1e-6);
}

#[test]
fn a_lateral_request_within_friction_produces_that_net_force() {
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    let w = rig.weight();
    let wanted = Vector3::new(0.0, 0.3 * w, w);
    rig.solve(wanted).unwrap();
    assert_eq!(rig.out.status, QpStatus::Solved);
    let sum = rig.force_sum();
    eprintln!("lateral: wanted {wanted:?}, got {sum:?}");
    assert!((sum - wanted).norm() < 1e-3 * w, "{sum:?} vs {wanted:?}");
    rig.assert_forces_in_friction_cones();
    assert!(rig.dynamics_residual() < 1e-6);
}

#[test]
fn a_request_beyond_friction_is_solved_saturated_and_reported() {
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    let w = rig.weight();
    // 1.5 g sideways: impossible at any shipped friction; the QP trades it off and says by how much.
    let wanted = Vector3::new(0.0, 1.5 * w, w);
    rig.solve(wanted).unwrap();
    assert!(rig.out.status.is_usable(), "{:?}", rig.out.status);
    let sum = rig.force_sum();
    eprintln!("beyond friction: wanted {wanted:?}, got {sum:?}, error {:?}", rig.out.linear_momentum_error_n);
    assert!(rig.out.qdd.iter().chain(rig.out.joint_torques_nm.iter()).all(|x| x.is_finite()));
    rig.assert_forces_in_friction_cones();
    assert!(sum.y <= rig.mu * sum.z + 1e-6, "net force inside the aggregate cone");
    // The shortfall is reported as it is (the vertical force grows too: the cost trades the
    // weighted errors, y weighing twice z).
    assert!((rig.out.linear_momentum_error_n - (wanted - sum)).norm() < 1e-9 * w);
    assert!(rig.out.linear_momentum_error_n.y > 0.1 * w, "shortfall reported: {:?}", rig.out.linear_momentum_error_n);
    assert!(rig.dynamics_residual() < 1e-6, "the dynamics still hold");
}

#[test]
fn constraints_that_cannot_all_hold_are_reported_and_leave_the_output_as_it_was() {
    // Basis forces capped at 5 N cannot carry 700 N, and a 0.5 m/s^2 base limit forbids
    // falling: primal infeasible.
    let config = InverseDynamicsQpConfig { rho_max_n: 5.0, base_linear_acceleration_limit_m_s2: 0.5, ..Default::default() };
    let mut rig = Rig::new(config);
    let w = rig.weight();
    let err = rig.solve(Vector3::new(0.0, 0.0, w)).unwrap_err();
    eprintln!("infeasible: {err}");
    assert!(matches!(err, InverseDynamicsQpSolveError::NotSolved { status } if !status.is_usable()), "{err:?}");
    assert!(!rig.out.status.is_usable());
    assert!(rig.out.qdd.iter().all(|x| *x == 0.0), "previous (initial) solution kept");
    assert!(rig.out.joint_torques_nm.iter().all(|x| *x == 0.0));
}

#[test]
fn a_swing_foot_tracks_its_acceleration_and_carries_no_force() {
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    let w = rig.weight();
    // Lift the front-left foot: reference at its current position and velocity, so the
    // wanted acceleration is the feed-forward alone.
    let model = &rig.robot.model;
    let mut data = Data::new(model);
    compute_joint_jacobians(model, &mut data, &rig.q).unwrap();
    let frame = rig.robot.foot_frames[0];
    let wanted = Vector3::new(1.0, -0.5, 3.0);
    rig.feet[0] = FootInput {
        in_contact: false,
        contact_normal_world: Vector3::z(),
        position_world: data.world_X_frame[frame].translation,
        velocity_world: Vector3::zeros(),
        acceleration_world: wanted,
    };
    rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
    assert_eq!(rig.out.status, QpStatus::Solved);
    assert_eq!(rig.out.contact_forces_world_n[0], Vector3::zeros());
    let model = &rig.robot.model;
    forward_kinematics_acceleration(model, &mut data, &rig.q, &rig.v, rig.out.qdd.as_slice()).unwrap();
    let got = frame_classical_acceleration(model, &data, frame, ReferenceFrame::LocalWorldAligned).unwrap().linear;
    eprintln!("swing: wanted {wanted:?}, got {got:?}");
    // Soft task (weight 30) against the regularisation and the privileged task: about 2 %
    // off at the weights.
    assert!((got - wanted).norm() < 0.03 * wanted.norm(), "{got:?} vs {wanted:?}");
    // The stance feet do not accelerate.
    for &f in &rig.robot.foot_frames[1..] {
        let a = frame_classical_acceleration(model, &data, f, ReferenceFrame::LocalWorldAligned).unwrap().linear;
        assert!(a.norm() < 1e-4, "stance foot accelerates: {a:?}");
    }
    assert!((rig.force_sum() - Vector3::new(0.0, 0.0, w)).norm() < 1e-2 * w);
    assert!(rig.dynamics_residual() < 1e-6);
}

#[test]
fn the_orientation_task_turns_an_orientation_error_into_an_angular_acceleration() {
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    let w = rig.weight();
    // The base is yawed by 0.01 rad while the reference is level: the PD asks for
    // kp * (-0.01) = -10 rad/s^2 of yaw acceleration, which the legs can give.
    let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.01);
    rig.q[3] = yaw.i;
    rig.q[4] = yaw.j;
    rig.q[5] = yaw.k;
    rig.q[6] = yaw.w;
    rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
    let yaw_acc = rig.out.qdd[5];
    eprintln!("orientation: yaw acceleration {yaw_acc} rad/s^2");
    assert!(yaw_acc < -5.0 && yaw_acc > -10.5, "{yaw_acc}");
    assert!(rig.dynamics_residual() < 1e-6);
}

#[test]
fn the_full_acceleration_formulation_agrees_with_the_eliminated_one() {
    // Same QP, two sets of variables: the solutions agree to the solver tolerance, and both
    // reproduce the dynamics to rounding (the full one through the final base recompute).
    for swing in [false, true] {
        let mut rigs = [QpFormulation::EliminatedBase, QpFormulation::FullAcceleration]
            .map(|formulation| Rig::new(InverseDynamicsQpConfig { formulation, solver: QpSolver::Clarabel, ..Default::default() }));
        for rig in rigs.iter_mut() {
            for (k, v) in rig.v.iter_mut().enumerate() {
                *v = 0.2 * ((k as f64) * 0.9).cos();
            }
            if swing {
                rig.feet[3] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.0, 0.5, 2.0), ..FootInput::in_contact_flat() };
            }
            let w = rig.weight();
            rig.solve(Vector3::new(0.1 * w, 0.05 * w, w)).unwrap();
            assert!(rig.dynamics_residual() < 1e-6, "{:?}", rig.qp.config().formulation);
        }
        let [a, b] = &rigs;
        let w = a.weight();
        for f in 0..4 {
            let d = (a.out.contact_forces_world_n[f] - b.out.contact_forces_world_n[f]).norm();
            assert!(d < 1e-3 * w, "swing {swing}: foot {f} forces differ by {d} N");
        }
        let dq = (&a.out.qdd - &b.out.qdd).amax();
        let dtau = (&a.out.joint_torques_nm - &b.out.joint_torques_nm).amax();
        eprintln!("formulations (swing {swing}): max |dqdd| {dq:.2e}, max |dtau| {dtau:.2e} N m, iterations {} vs {}", a.out.iterations, b.out.iterations);
        assert!(dq < 1e-2 && dtau < 1e-1, "qdd {dq}, tau {dtau}");
    }
}

#[test]
fn reusing_the_solver_setup_gives_the_solutions_of_a_fresh_setup_every_tick() {
    // A walk-like sequence: moving state, a foot lifting and landing. With reuse the kept
    // solver only gets new values; the solutions must be those of a fresh setup.
    let mut fresh = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::Clarabel, solver_reuse_setup: false, ..Default::default() });
    let mut kept = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::Clarabel, ..Default::default() });
    let w = fresh.weight();
    let mut reused_ticks = 0;
    for tick in 0..12 {
        for rig in [&mut fresh, &mut kept] {
            for (k, v) in rig.v.iter_mut().enumerate() {
                *v = 0.1 * ((k + tick) as f64 * 0.7).sin();
            }
            rig.feet[1].in_contact = !(4..8).contains(&tick);
            rig.feet[1].acceleration_world = Vector3::new(0.0, 0.0, 1.0);
            rig.solve(Vector3::new(0.02 * w * (tick as f64).cos(), 0.0, w)).unwrap();
        }
        assert!(fresh.out.fresh_setup);
        if !kept.out.fresh_setup {
            reused_ticks += 1;
        }
        let dq = (&fresh.out.qdd - &kept.out.qdd).amax();
        let dtau = (&fresh.out.joint_torques_nm - &kept.out.joint_torques_nm).amax();
        assert!(dq < 1e-9 && dtau < 1e-8, "tick {tick}: qdd differs by {dq}, tau by {dtau}");
    }
    // Ticks 0 and 4 meet a pattern for the first time (start, lift-off); at the touchdown of
    // tick 8 the four-foot solver of tick 0 is still kept. The rest reuse.
    assert_eq!(reused_ticks, 10);
}

#[test]
fn at_a_straight_leg_singularity_the_privileged_task_bends_the_swing_knee_back() {
    // Front-left leg straight (hip pitch and knee at 0) and in swing, its reference where it
    // is: the swing task leaves the bend-the-knee direction free (singular), so only the
    // privileged task of eqs 25-26 moves it, towards the nominal knee of -1.2 rad.
    let knee_v = |rig: &Rig| {
        let m = &rig.robot.model;
        m.bodies[m.body_of_joint("fl_knee").unwrap()].idx_v
    };
    let mut knee_qdd = [0.0; 2];
    for (k, weight) in [5.0, 0.0].into_iter().enumerate() {
        let mut rig = Rig::new(InverseDynamicsQpConfig { privileged_weight: weight, ..Default::default() });
        for joint in ["fl_hip_pitch", "fl_knee"] {
            let m = &rig.robot.model;
            let iq = m.bodies[m.body_of_joint(joint).unwrap()].idx_q;
            rig.q[iq] = 0.0;
        }
        let model = &rig.robot.model;
        let mut data = Data::new(model);
        compute_joint_jacobians(model, &mut data, &rig.q).unwrap();
        let frame = rig.robot.foot_frames[0];
        rig.feet[0] = FootInput {
            in_contact: false,
            contact_normal_world: Vector3::z(),
            position_world: data.world_X_frame[frame].translation,
            velocity_world: Vector3::zeros(),
            acceleration_world: Vector3::zeros(),
        };
        let w = rig.weight();
        rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        knee_qdd[k] = rig.out.qdd[knee_v(&rig)];
        let model = &rig.robot.model;
        forward_kinematics_acceleration(model, &mut data, &rig.q, &rig.v, rig.out.qdd.as_slice()).unwrap();
        let a = frame_classical_acceleration(model, &data, frame, ReferenceFrame::LocalWorldAligned).unwrap().linear;
        assert!(a.norm() < 0.5, "the swing task still holds the foot (first order): {a:?}");
    }
    eprintln!("singular leg: knee acceleration {:.3} rad/s^2 with the privileged task, {:.3} without", knee_qdd[0], knee_qdd[1]);
    assert!(knee_qdd[0] < -1.0, "bends towards the nominal knee: {}", knee_qdd[0]);
    assert!(knee_qdd[1].abs() < 0.1 * knee_qdd[0].abs(), "nothing else bends it: {}", knee_qdd[1]);
}

#[test]
fn bad_inputs_are_refused_before_the_solver_runs() {
    let mut rig = Rig::new(InverseDynamicsQpConfig::default());
    rig.q[8] = f64::NAN;
    assert!(matches!(rig.solve(Vector3::zeros()), Err(InverseDynamicsQpSolveError::NotFinite { argument: "q" })));
    rig.q = nominal_q(&rig.robot);
    rig.feet[2].contact_normal_world = Vector3::zeros();
    assert!(matches!(rig.solve(Vector3::zeros()), Err(InverseDynamicsQpSolveError::BadContactNormal { foot: 2 })));
    rig.feet.pop();
    assert!(matches!(rig.solve(Vector3::zeros()), Err(InverseDynamicsQpSolveError::WrongLength { argument: "feet", .. })));
    assert_eq!(rig.out.status, QpStatus::Unsolved);
}

/// A rig with `solver`, clarabel tight (1e-12, iterative refinement) so that its solutions
/// are the reference: at 1e-9 its interior point still holds basis magnitudes that the
/// optimum has at their bound about 1e-2 N off it (tests/tests/lockstep/qp_solvers_agree.rs). The
/// dense solver may take 50 iterations: from a cold start with eight basis magnitudes on
/// their bound (the swing case below) it takes 21, one more than the default allows.
fn rig_with(solver: QpSolver) -> Rig {
    Rig::new(InverseDynamicsQpConfig { solver, solver_tolerance: 1e-12, solver_iterative_refinement: true, dense_solver_max_iterations: 50, ..Default::default() })
}

#[test]
fn the_dense_solver_gives_clarabels_solution_with_and_without_active_bounds() {
    // Standing, a lateral request, a swing foot, and a request beyond friction (which puts
    // basis magnitudes on their lower bound), on a moving state.
    for case in 0..4 {
        let mut rigs = [QpSolver::Clarabel, QpSolver::DenseActiveSet].map(rig_with);
        for rig in rigs.iter_mut() {
            for (k, v) in rig.v.iter_mut().enumerate() {
                *v = 0.2 * ((k as f64) * 1.3).sin();
            }
            if case == 2 {
                rig.feet[1] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.5, 0.0, 2.0), ..FootInput::in_contact_flat() };
            }
            let w = rig.weight();
            let lateral = [0.0, 0.3, 0.0, 1.5][case] * w;
            rig.solve(Vector3::new(0.0, lateral, w)).unwrap();
        }
        let [clarabel, dense] = &rigs;
        assert_eq!(clarabel.out.solver_used, QpSolver::Clarabel);
        assert_eq!(dense.out.solver_used, QpSolver::DenseActiveSet, "case {case}: {:?}", dense.out.dense_error);
        assert_eq!(dense.out.status, QpStatus::Solved);
        let w = dense.weight();
        let df = (0..4).map(|f| (clarabel.out.contact_forces_world_n[f] - dense.out.contact_forces_world_n[f]).norm()).fold(0.0, f64::max);
        let dtau = (&clarabel.out.joint_torques_nm - &dense.out.joint_torques_nm).amax();
        let dqdd = (&clarabel.out.qdd - &dense.out.qdd).amax();
        // An active bound holds its magnitude at the bound exactly.
        let rho_min = InverseDynamicsQpConfig::default().rho_min_n;
        let on_bound = dense.out.rho_n.iter().filter(|r| **r == rho_min).count();
        eprintln!(
            "case {case}: dense {} iterations, clarabel {}; force difference {df:.1e} N, torque {dtau:.1e} N m, qdd {dqdd:.1e}; {on_bound} basis magnitudes on their lower bound",
            dense.out.iterations, clarabel.out.iterations
        );
        assert!(df < 1e-6 * w && dtau < 1e-4 && dqdd < 1e-5, "case {case}: forces {df}, torques {dtau}, qdd {dqdd}");
        assert!(dense.dynamics_residual() < 1e-6);
        if case == 3 {
            assert!(on_bound > 0, "beyond friction some basis magnitudes sit on their bound");
        }
    }
}

#[test]
fn a_dense_solver_failure_falls_back_to_clarabel_for_the_tick_and_is_counted() {
    // One iteration cannot find the saturated working set of a request beyond friction.
    let mut rig = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::DenseActiveSet, dense_solver_max_iterations: 1, ..Default::default() });
    let w = rig.weight();
    rig.solve(Vector3::new(0.0, 1.5 * w, w)).unwrap();
    assert_eq!(rig.out.solver_used, QpSolver::Clarabel);
    assert!(matches!(rig.out.dense_error, Some(DenseQpSolveError::MaxIterations { iterations: 1 })), "{:?}", rig.out.dense_error);
    assert!(rig.out.status.is_usable());
    assert_eq!(rig.qp.dense_fallbacks(), 1);
    // Standing needs no bound: one iteration does, and nothing more is counted.
    rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
    assert_eq!((rig.out.solver_used, rig.out.iterations, rig.out.dense_error), (QpSolver::DenseActiveSet, 1, None));
    assert_eq!(rig.qp.dense_fallbacks(), 1);
}

#[test]
fn the_next_tick_starts_from_the_last_working_set_with_the_force_bounds_kept_by_foot() {
    // Beyond friction some basis magnitudes sit at 0. Repeated, the request is solved from
    // the right working set at once. Lifting foot 0 moves the other feet's rho slots down
    // by one; their bounds move with them.
    let mut rig = rig_with(QpSolver::DenseActiveSet);
    let w = rig.weight();
    let beyond = Vector3::new(0.0, 1.5 * w, w);
    rig.solve(beyond).unwrap();
    let cold = rig.out.iterations;
    rig.solve(beyond).unwrap();
    let again = rig.out.iterations;
    let four_feet = rig.qp.last_problem().expect("formulated").warm_start;
    rig.feet[0] = FootInput { in_contact: false, ..FootInput::in_contact_flat() };
    rig.solve(beyond).unwrap();
    let three_feet = rig.qp.last_problem().expect("formulated").warm_start;
    eprintln!("warm start: {cold} iterations cold, {again} repeated; four feet {four_feet:?}");
    assert!(cold > 1 && again == 1, "cold {cold}, repeated {again}");
    let nv = rig.robot.model.nv;
    let nb = rig.qp.config().basis_vectors_per_contact;
    assert!(four_feet[nv..].iter().any(|s| *s != BoundState::Free), "some force bounds active");
    assert_eq!(three_feet.len(), nv + 3 * nb);
    assert_eq!(three_feet[..nv], four_feet[..nv]);
    assert_eq!(three_feet[nv..], four_feet[nv + nb..]);
}

#[test]
fn the_recorded_problem_solved_by_clarabel_reproduces_the_ticks_solution() {
    let mut rig = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::Clarabel, solver_reuse_setup: false, ..Default::default() });
    assert!(rig.qp.last_problem().is_none(), "nothing formulated yet");
    let w = rig.weight();
    rig.feet[2] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.0, 0.0, 1.0), ..FootInput::in_contact_flat() };
    rig.solve(Vector3::new(0.1 * w, 0.0, w)).unwrap();
    let problem = rig.qp.last_problem().expect("formulated");
    let c = rig.qp.config();
    let mut clarabel = ClarabelSolvers::new(c.solver_tolerance, c.solver_max_iterations, c.solver_iterative_refinement, false);
    let x = clarabel.solve_recorded(&problem).unwrap().x;
    let nv = rig.robot.model.nv;
    let nb = c.basis_vectors_per_contact;
    // Joints as solved; rho of the feet in contact (0, 1, 3) in their slots.
    assert_eq!(&x[6..nv], &rig.out.qdd.as_slice()[6..]);
    for (slot, foot) in [0, 1, 3].into_iter().enumerate() {
        assert_eq!(&x[nv + slot * nb..nv + (slot + 1) * nb], &rig.out.rho_n[foot * nb..(foot + 1) * nb]);
    }
    let mut eliminated = Rig::new(InverseDynamicsQpConfig { formulation: QpFormulation::EliminatedBase, solver: QpSolver::Clarabel, ..Default::default() });
    eliminated.solve(Vector3::new(0.0, 0.0, w)).unwrap();
    assert!(eliminated.qp.last_problem().is_none(), "general inequalities: no box-and-equality copy");
}

#[test]
fn the_config_reads_from_toml_with_documented_defaults_and_refuses_unknown_keys() {
    let c: InverseDynamicsQpConfig = toml::from_str("friction_coefficient = 0.5\nformulation = \"full_acceleration\"").unwrap();
    assert_eq!(c.formulation, QpFormulation::FullAcceleration);
    assert_eq!(c.friction_coefficient, 0.5);
    assert_eq!(c.linear_momentum_weight, [5.0, 5.0, 2.5]);
    assert_eq!(c.sole_position_kp, [10000.0, 10000.0, 5000.0]);
    assert!(toml::from_str::<InverseDynamicsQpConfig>("friction = 0.5").is_err());
    let robot = llama();
    let bad = InverseDynamicsQpConfig { basis_vectors_per_contact: 2, ..Default::default() };
    assert!(matches!(
        InverseDynamicsQp::new(&robot.model, &robot.foot_frames, bad),
        Err(InverseDynamicsQpCreateError::BadConfig { key: "basis_vectors_per_contact", .. })
    ));
    assert!(matches!(
        InverseDynamicsQp::new(&robot.model, &[usize::MAX], InverseDynamicsQpConfig::default()),
        Err(InverseDynamicsQpCreateError::UnknownFootFrame { .. })
    ));
    let c: InverseDynamicsQpConfig = toml::from_str("solver = \"dense_active_set\"\nformulation = \"eliminated_base\"").unwrap();
    assert_eq!(c.solver, QpSolver::DenseActiveSet);
    assert!(matches!(InverseDynamicsQp::new(&robot.model, &robot.foot_frames, c), Err(InverseDynamicsQpCreateError::BadConfig { key: "solver", .. })));
    assert!(toml::from_str::<InverseDynamicsQpConfig>("solver = \"osqp\"").is_err());
    let bad = InverseDynamicsQpConfig { dense_solver_max_iterations: 0, ..Default::default() };
    assert!(matches!(
        InverseDynamicsQp::new(&robot.model, &robot.foot_frames, bad),
        Err(InverseDynamicsQpCreateError::BadConfig { key: "dense_solver_max_iterations", .. })
    ));
}

#[test]
fn a_joint_nearing_its_position_limit_may_only_accelerate_as_much_as_lets_it_stop_there() {
    let cfg = InverseDynamicsQpConfig::default();
    let limits = [[-0.87, 1.22]];
    let bounds_with = |cfg: &InverseDynamicsQpConfig, q: f64, qd: f64| constraints::joint_acceleration_bounds(cfg, &constraints::JointState { q: &[q], qd: &[qd], limits_rad: &limits }, 0);
    let bounds = |q: f64, qd: f64| bounds_with(&cfg, q, qd);
    let lim = cfg.joint_acceleration_limit_rad_s2;
    assert_eq!(bounds(0.2, 0.0), (-lim, lim), "a joint at rest a radian from both stops: the plain limit");
    // The fast trot's knee: 10 rad/s towards a stop 0.33 rad away is under the braking speed.
    let (_, upper) = bounds(1.22 - 0.33, 10.0);
    assert!(upper > 0.0, "far enough to stop in: not braked ({upper})");
    let (_, upper) = bounds(1.18, 3.0);
    let braking_speed = (2.0 * cfg.joint_limit_braking_rad_s2 * (0.04 - cfg.joint_limit_margin_rad)).sqrt();
    assert!((upper - (braking_speed - 3.0) / cfg.joint_limit_time_constant_s).abs() < 1e-9 && upper < 0.0, "3 rad/s, 4 cm short of the stop: must brake ({upper})");
    let (lower, upper) = bounds(1.25, 0.0);
    assert!(upper == 0.0 && lower <= upper, "past the limit, at rest: may not move further out ({lower}, {upper})");
    assert!(bounds(1.25, -1.0).1 > 0.0, "past the limit, on the way back: not held there");
    let off = InverseDynamicsQpConfig { joint_limit_braking_rad_s2: 0.0, ..cfg.clone() };
    assert_eq!(bounds_with(&off, 1.25, 5.0), (-lim, lim), "a braking deceleration of 0 switches the position limits off");
}
