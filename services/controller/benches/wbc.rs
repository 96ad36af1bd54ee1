//! One whole-body QP tick on LLAMA at the nominal stance: rigid-body terms, formulation,
//! clarabel setup and solve, torques (`InverseDynamicsQp::solve`), with four feet in contact and
//! with one foot in swing. Variants: the default (full acceleration as written in eq 27, the
//! clarabel solver kept between ticks and its data overwritten), the reference path of issue 6
//! (the same QP with clarabel set up afresh every tick: `fresh_setup`), the eliminated-base
//! formulation set up afresh, and the dense active-set solver (`dense_active_set`: the same
//! state every solve, so after the first the warm start is the solution's working set).
//!
//! Criterion gives the median with its confidence interval; the median and p99 printed first
//! come from a separate run of 5 000 timed solves per case, interleaved over 10 rounds so that
//! load from other builds on the machine falls on every case alike (`cargo bench -p
//! cairn-controller --bench wbc`).
//!
//! Measured 2026-12-12 on this 2-core machine under other developers' builds (load average 2 to
//! 3), two runs: standing, set up afresh (issue 6's reference path) median 184-263 us, p99
//! 505-627 us; kept setup 157-204 us, p99 281-556 us; eliminated base set up afresh 386-448 us.
//! One foot in swing (9 iterations instead of 5): 269-332, 195-285 and 383-521 us.

use std::path::Path;
use std::time::Instant;

use cairn_controller::inverse_dynamics_qp::{
    BodyOrientationTarget, FootInput, InverseDynamicsQp, InverseDynamicsQpConfig, InverseDynamicsQpInput, QpFormulation, QpSolver,
};
use cairn_robots::config::{load_robot, Robot};
use criterion::{black_box, Criterion};
use nalgebra::{UnitQuaternion, Vector3};

const TIMED_SOLVES: usize = 5_000;
const ROUNDS: usize = 10;
const VARIANTS: [(QpFormulation, QpSolver, bool, &str); 4] = [
    (QpFormulation::FullAcceleration, QpSolver::Clarabel, false, "full_acceleration/fresh_setup"),
    (QpFormulation::FullAcceleration, QpSolver::Clarabel, true, "full_acceleration/kept_setup"),
    (QpFormulation::EliminatedBase, QpSolver::Clarabel, false, "eliminated_base/fresh_setup"),
    (QpFormulation::FullAcceleration, QpSolver::DenseActiveSet, true, "full_acceleration/dense_active_set"),
];

struct Case {
    name: &'static str,
    q: Vec<f64>,
    v: Vec<f64>,
    feet: Vec<FootInput>,
    privileged: Vec<f64>,
    weight_n: f64,
}

fn robot() -> Robot {
    load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml"), None).expect("LLAMA loads")
}

fn cases(robot: &Robot) -> Vec<Case> {
    let model = &robot.model;
    let mut q = model.neutral();
    q[2] = robot.config.nominal_stance.base_height_m;
    for (name, &value) in &robot.config.nominal_stance.joint_positions_rad {
        q[model.bodies[model.body_of_joint(name).expect("stance joint")].idx_q] = value;
    }
    let v = vec![0.0; model.nv];
    let standing = vec![FootInput::in_contact_flat(); robot.foot_frames.len()];
    let mut swing = standing.clone();
    swing[0] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.0, 0.0, 3.0), ..FootInput::in_contact_flat() };
    let privileged = q[7..].to_vec();
    let weight_n = model.total_mass() * 9.81;
    vec![
        Case { name: "standing_four_contacts", q: q.clone(), v: v.clone(), feet: standing, privileged: privileged.clone(), weight_n },
        Case { name: "one_foot_swing", q, v, feet: swing, privileged, weight_n },
    ]
}

fn input(c: &Case) -> InverseDynamicsQpInput<'_> {
    InverseDynamicsQpInput {
        q: &c.q,
        v: &c.v,
        feet: &c.feet,
        linear_momentum_rate_world_n: Vector3::new(0.0, 0.0, c.weight_n),
        body_orientation: BodyOrientationTarget {
            world_R_base: UnitQuaternion::identity(),
            angular_velocity_world: Vector3::zeros(),
            angular_acceleration_world: Vector3::zeros(),
        },
        privileged_joint_positions_rad: &c.privileged,
    }
}

fn config(formulation: QpFormulation, solver: QpSolver, solver_reuse_setup: bool) -> InverseDynamicsQpConfig {
    InverseDynamicsQpConfig { formulation, solver, solver_reuse_setup, ..Default::default() }
}

fn percentiles(robot: &Robot, cases: &[Case]) {
    let mut runs: Vec<(String, InverseDynamicsQp, Vec<f64>)> = Vec::new();
    for c in cases {
        for (f, solver, reuse, fname) in VARIANTS {
            let qp = InverseDynamicsQp::new(&robot.model, &robot.foot_frames, config(f, solver, reuse)).expect("qp");
            runs.push((format!("{}/{}", c.name, fname), qp, Vec::with_capacity(TIMED_SOLVES)));
        }
    }
    let mut iterations = vec![0; runs.len()];
    let mut solvers = vec![QpSolver::Clarabel; runs.len()];
    for _ in 0..ROUNDS {
        for (k, (_, qp, times)) in runs.iter_mut().enumerate() {
            let c = &cases[k / VARIANTS.len()];
            let mut out = qp.new_output();
            let inp = input(c);
            for _ in 0..TIMED_SOLVES / ROUNDS {
                let t = Instant::now();
                qp.solve(&robot.model, &inp, &mut out).expect("solved");
                times.push(t.elapsed().as_secs_f64() * 1e6);
            }
            iterations[k] = out.iterations;
            solvers[k] = out.solver_used;
        }
    }
    for (k, (name, _, times)) in runs.iter_mut().enumerate() {
        times.sort_by(|a, b| a.total_cmp(b));
        let at = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
        println!(
            "wbc {name}: {} solves, median {:.1} us, p99 {:.1} us, max {:.1} us ({} iterations, last by {:?})",
            times.len(),
            at(0.5),
            at(0.99),
            at(1.0),
            iterations[k],
            solvers[k]
        );
    }
}

fn main() {
    let robot = robot();
    let cases = cases(&robot);
    percentiles(&robot, &cases);
    let mut criterion = Criterion::default().configure_from_args();
    for c in &cases {
        for (f, solver, reuse, fname) in VARIANTS {
            let mut qp = InverseDynamicsQp::new(&robot.model, &robot.foot_frames, config(f, solver, reuse)).expect("qp");
            let mut out = qp.new_output();
            let inp = input(c);
            criterion.bench_function(&format!("wbc_qp_setup_and_solve/{}/{}", c.name, fname), |b| {
                b.iter(|| {
                    qp.solve(&robot.model, black_box(&inp), &mut out).expect("solved");
                    black_box(&out.joint_torques_nm);
                })
            });
        }
    }
    criterion.final_summary();
}
